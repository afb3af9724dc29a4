"""The grasp's settings (experiments/grasp.toml, each key's reason there) and one attempt's
task: what ``Grasp`` and ``GraspSweep`` share."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ...plant import PlantSpec
from ...settings import SettingsError, flag
from ..servo import LAWS
from .conditions import TARGETS

__all__ = ["GraspSettings", "GraspTask"]


@dataclass(frozen=True)
class GraspSettings:
    """experiments/grasp.toml (each key's reason is there), and the targets to run."""

    trials: int
    start_offset_cm: float
    speed_range: tuple[float, float]
    circle_radius_cm: tuple[float, float]
    circle_centre_cm: float
    light_range: tuple[float, float]
    diameter_range_cm: tuple[float, float]
    mass_range_kg: tuple[float, float]
    friction_range: tuple[float, float]
    command_weight: float
    delay: int
    max_speed_cm_s: float
    max_approach_cm_s: float
    align_tol_cm: float
    settle_frames: int
    align_timeout_s: float
    ssd_half: int
    ssd_search: int
    ssd_max_residual: float
    features: int
    min_features: int
    min_confidence: float
    min_separation_px: float
    reselect_coarse: int
    reselect_fine: int
    border_px: int
    fine_window: float
    depth_p0: float
    depth_s: float
    depth_noise: float
    grip_depth_cm: float
    depth_tol_cm: float
    reach_timeout_s: float
    floor_margin_cm: float
    close_timeout_s: float
    squeeze_s: float
    lift_cm: float
    lift_speed_cm_s: float
    lifted_cm: float
    hold_s: float
    min_area_px: int
    reach_weight: float
    fine_fill: float
    max_missing_frames: int
    speed_bins: tuple[float, ...] = (0.5, 1.5, 2.5, 4.0)
    law: str = flag("paper", name="--law", choices=LAWS,
                    help="paper: eq 4.13 alone; feedforward: with the target's estimated motion fed forward "
                         "(default: experiments/grasp.toml's)")
    target_q: float = 10.0
    target_r: float = 0.01
    bar_sides_cm: tuple[float, float] = (4.0, 2.0)
    elongated_ratio: float = 1.4
    roll_gain: float = 2.0
    max_roll_rad_s: float = 1.0
    roll_tol_rad: float = 0.08
    askew_cm: float = 0.5
    sweep_speeds: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0)
    sweep_trials: int = 20
    targets: tuple[str, ...] = flag(TARGETS, name="--target", multiple=True, choices=TARGETS,
                                    help="Target(s), repeatable (default: all four; bar: a still 4 x 2 cm bar the "
                                         "hand must roll onto; the speed sweep runs the moving ones)")

    def __post_init__(self):
        if not self.targets or any(t not in TARGETS for t in self.targets):
            raise SettingsError(f"targets must be some of {', '.join(TARGETS)}", "--target")
        if self.trials < 1:
            raise SettingsError(f"trials must be at least 1, not {self.trials}", "--trials")
        if not self.sweep_speeds or any(not 0.05 <= float(v) <= 16.0 for v in self.sweep_speeds):
            raise SettingsError("sweep_speeds must be speed factors from 0.05 to 16")
        if self.sweep_trials < 1:
            raise SettingsError(f"sweep_trials must be at least 1, not {self.sweep_trials}")
        if self.law not in LAWS:
            raise SettingsError(f"law must be one of {', '.join(LAWS)}, not {self.law!r}", "--law")
        if self.min_features > self.features:
            raise SettingsError("min_features cannot exceed features")
        for name, lo, hi in (("speed_range", 0.05, 10.0), ("circle_radius_cm", 1.0, 15.0), ("light_range", 0.1, 2.0),
                             ("diameter_range_cm", 1.0, 5.0), ("mass_range_kg", 0.001, 1.0),
                             ("friction_range", 0.05, 2.0)):
            r = tuple(getattr(self, name))
            if len(r) != 2 or not lo <= r[0] <= r[1] <= hi:
                raise SettingsError(f"{name} must be [low, high] with {lo:g} <= low <= high <= {hi:g}, not {list(r)}")


@dataclass(frozen=True)
class GraspTask:
    spec: PlantSpec
    seed: int
    trial: int
    target: str
    keep_trace: bool
    settings: GraspSettings
    speed: float | None = None  # the speed sweep's: this speed factor instead of a drawn one ...
    law: str | None = None      # ... and this law instead of the settings'
    recorder: Any = field(default=None, compare=False, repr=False)  # p5 record's, filming the attempt's plant
