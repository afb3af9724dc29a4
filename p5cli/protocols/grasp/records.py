"""What a grasp attempt hands on, as a type: its record, whose first fields are the grasp's
trials.csv columns in order (the servoing paper's grasping sequence, its phases and
outcome; docs/experiments.md describes each column)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields

__all__ = ["GraspRecord", "TRIAL_COLUMNS"]


@dataclass(frozen=True)
class GraspRecord:
    """One attempt: where it ran (trial, seed, target), how it ended (``status``: "ok" or the
    failure's class), the time to both fingers on the object (sim s, NaN unless ok), the
    furthest phase, the frames the loop saw, the plant's sim clock at the end, the fingers'
    final gap, the conditions drawn for it (``conditions.CONDITIONS``, NaN where the target
    does not use one), then the law it ran and its frame-by-frame trace (kept for the
    first attempt and failures; not trials.csv columns)."""

    trial: int
    seed: int
    target: str
    status: str
    time_s: float
    phase_reached: str
    frames: int
    sim_s: float
    grip_cm: float
    start_dx_cm: float
    start_dy_cm: float
    speed: float
    direction_deg: float
    circle_radius_cm: float
    circle_dx_cm: float
    circle_dy_cm: float
    phase_deg: float
    light: float
    diameter_cm: float
    mass_kg: float
    friction: float
    yaw_deg: float
    law: str = ""
    trace: list = field(default_factory=list)


#: trials.csv's columns, in order: every field but the law and the trace.
TRIAL_COLUMNS = [f.name for f in fields(GraspRecord) if f.name not in ("law", "trace")]
