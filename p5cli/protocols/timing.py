"""Timing (thesis ch. IV p. 72): the calculation's wall time and the robot moves' sim time.

Run i is an interception trial up to the end of the move (``intercept.look_and_move``)
with motion ``motions[i % 3]`` and horizon ``horizons_s[(i // 3) % 4]``: the calculation
(three frames to joint angles: centres, estimate, calibration, IK) is timed with
``time.perf_counter`` around the real code; the move's duration is the plant's sim time
from command to the count tolerance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

from ..experiment import Context, Experiment, Outcome
from ..plant import Plant
from ..reference import thesis_value
from ..seeding import derive_seed
from ..settings import SettingsError, load_settings
from .intercept import MOTIONS, LookSettings, LookTask, look_and_move, look_task

ROW = "1000 runs"  # the thesis's row name, whatever the run count (n is a column)


@dataclass(frozen=True)
class TimingSettings:
    """experiments/timing.toml; the trial's own settings are intercept.toml's (``look``)."""

    runs: int
    motions: tuple[str, ...]
    horizons_s: tuple[float, ...]
    look: LookSettings | None = None

    def __post_init__(self):
        if self.runs < 1:
            raise SettingsError(f"runs must be at least 1, not {self.runs}")
        if not self.motions or any(m not in MOTIONS for m in self.motions):
            raise SettingsError(f"motions must be some of {', '.join(MOTIONS)}")


def timing_run(task: LookTask) -> dict:
    with Plant(seed=task.seed, spec=task.spec) as plant:
        rec = look_and_move(task, plant, np.random.default_rng([task.seed, 1]))
        sim_s = plant.now
    return {"run": task.trial, "seed": task.seed, "motion": task.motion, "horizon": task.horizon_s,
            "status": rec["status"], "calculation_time_s": rec["calc_wall_s"], "robot_move_time_s": rec["move_s"],
            "settled": rec["settled"], "hold": rec["hold"], "target_x_cm": rec["target_x_cm"],
            "target_y_cm": rec["target_y_cm"], "sim_s": sim_s}


def summarise_runs(trials: pd.DataFrame) -> pd.DataFrame:
    """Mean calculation time (every run that got to the calculation) and mean move time
    (runs that moved: not lost, not held by the catch-up guard), s, with spread."""
    calc = trials.calculation_time_s.dropna()
    moved = trials[(trials.status == "ok") & ~trials.hold.astype(bool)].robot_move_time_s
    return pd.DataFrame([{
        "row": ROW, "runs": len(trials), "moves": len(moved),
        "calculation_time": float(calc.mean()) if len(calc) else math.nan,
        "calculation_time_median": float(calc.median()) if len(calc) else math.nan,
        "calculation_time_max": float(calc.max()) if len(calc) else math.nan,
        "robot_move_time": float(moved.mean()) if len(moved) else math.nan,
        "robot_move_time_std": float(moved.std(ddof=1)) if len(moved) > 1 else math.nan,
        "robot_move_time_min": float(moved.min()) if len(moved) else math.nan,
        "robot_move_time_max": float(moved.max()) if len(moved) else math.nan,
        "moves_not_settled": int((~trials.loc[moved.index, "settled"].astype(bool)).sum()),
    }])


class Timing(Experiment):
    name = "timing"
    title = "Timing (calculation: wall s on this machine; move: sim s)"
    help = ("Timing: wall time of the calculation (three frames to joint angles) on this machine, sim time of the "
            "robot moves.")
    settings_class = TimingSettings
    settings_name = "timing"
    table = "timing"
    calibration = True
    count = "runs"
    count_help = "Runs (default 1000, the thesis's)."
    quick = {"runs": 60}
    plots = ("timing.png",)
    units = "calculation_time: wall s on this machine; robot_move_time: sim s"

    def default_settings(self, path=None):
        return replace(super().default_settings(path), look=load_settings(LookSettings, "intercept"))

    def tasks(self, ctx: Context):
        s = ctx.settings
        m, h = s.motions, s.horizons_s
        return [look_task(ctx.spec, ctx.calibration, s.look, i, derive_seed(ctx.seed, "timing", i), m[i % len(m)],
                          h[(i // len(m)) % len(h)]) for i in range(s.runs)]

    trial = staticmethod(timing_run)

    def summarise(self, ctx, records):
        trials = pd.DataFrame(records)
        return Outcome(trials, summarise_runs(trials), float(trials.sim_s.sum()))

    def plot(self, ctx, outcome, out: Path) -> None:
        from ..plots import pyplot, save

        trials = outcome.trials
        fig, axes = pyplot().subplots(1, 2, figsize=(10, 4))
        axes[0].hist(trials.calculation_time_s.dropna() * 1e3, bins=40)
        axes[0].set(xlabel="calculation wall time (ms)", ylabel="runs", title="three frames to joint angles")
        moved = trials[(trials.status == "ok") & ~trials.hold.astype(bool)]
        axes[1].hist(moved.robot_move_time_s, bins=40)
        thesis_move = thesis_value(self.table, ROW, "robot_move_time")
        axes[1].axvline(thesis_move, color="r", lw=1, label=f"thesis mean {thesis_move:g} s")
        axes[1].set(xlabel="robot move time (sim s)", title="home to the intercept point")
        axes[1].legend()
        save(fig, out / "timing.png")

    def why(self, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv").iloc[0]
        calc, move = thesis_value(self.table, ROW, "calculation_time"), thesis_value(self.table, ROW, "robot_move_time")
        return (f"The calculation is this machine's Python ({s.calculation_time * 1e3:.1f} ms on average) against the "
                f"PDP-11/60's Fortran ({calc:g} s); the interception runs advance the sim clock by the thesis's "
                f"measured time instead, so the machine's speed never enters Table 4.2. The moves take "
                f"{s.robot_move_time:.3g} s on average ({s.robot_move_time / move:.2g} times the thesis's {move:g} s; "
                f"{int(s.moves_not_settled)} of {int(s.moves)} did not settle inside the move timeout), set by the "
                f"drive's speed and its slow-down zone (plant.toml's [controller]).")


EXPERIMENT = Timing()
