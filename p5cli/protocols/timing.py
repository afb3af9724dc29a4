"""Timing (thesis ch. IV p. 72): the calculation's wall time and the robot moves' sim time.

Every Table 4.2 trial is a look and a move of exactly the kind the thesis timed: three
frames, the calculation (centres, estimate, calibration, IK) timed with
``time.perf_counter`` around the real code, then the move, whose duration is the plant's
sim time from command to the count tolerance.  The interception runs record both
(``calc_wall_s``, ``move_s`` in their trials.csv), so this experiment reads them rather
than simulating the same looks and moves again: run i is the trial number i // 12 of the
row with motion ``motions[i % 3]`` and horizon ``horizons_s[(i // 3) % 4]`` (the
interleaving a run of its own would use), from ``p5 intercept-linear`` and ``p5
intercept-circular``.  The calculation times are the wall clock of the run that made
those folders, on the machine and the worker count it had.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path


from ..experiment import Context, Experiment, Input, Outcome
from ..lazy import lazy_module
from ..reference import thesis_value
from ..runner import UsageError
from ..settings import SettingsError
from .intercept import CIRCULAR, LINEAR, MOTIONS

pd = lazy_module("pandas", __name__, "pd")

ROW = "1000 runs"  # the thesis's row name, whatever the run count (n is a column)
#: Where each motion's trials are: the experiment that makes them, and the row's motion/axis.
SOURCES = {"linear-x": ("intercept-linear", "linear", "x"), "linear-y": ("intercept-linear", "linear", "y"),
           "circular": ("intercept-circular", "circular", None)}
#: The trial's columns this experiment keeps, under its own names.
COLUMNS = {"status": "status", "calc_wall_s": "calculation_time_s", "move_s": "robot_move_time_s",
           "settled": "settled", "hold": "hold", "target_x_cm": "target_x_cm", "target_y_cm": "target_y_cm"}


@dataclass(frozen=True)
class TimingSettings:
    """experiments/timing.toml."""

    runs: int
    motions: tuple[str, ...]
    horizons_s: tuple[float, ...]

    def __post_init__(self):
        if self.runs < 1:
            raise SettingsError(f"runs must be at least 1, not {self.runs}")
        if not self.motions or any(m not in MOTIONS for m in self.motions):
            raise SettingsError(f"motions must be some of {', '.join(MOTIONS)}")
        if not self.horizons_s:
            raise SettingsError("horizons_s must name at least one horizon")


def _rows_by_cell(ctx: Context) -> dict:
    """The interception trials of each (motion, horizon), in trial order."""
    s, cells, frames = ctx.settings, {}, {}
    for motion in s.motions:
        source, kind, axis = SOURCES[motion]
        if source not in frames:
            frames[source] = pd.read_csv(ctx.input(source) / "trials.csv")
        t = frames[source]
        t = t[t.motion == kind] if axis is None else t[(t.motion == kind) & (t.axis == axis)]
        for h in s.horizons_s:
            cells[motion, float(h)] = (source, t[t.horizon == h].sort_values("trial").to_dict("records"))
    return cells


def _plan(ctx: Context) -> list[tuple]:
    """(run, motion, horizon, the k-th trial of that cell) for every run."""
    s = ctx.settings
    m, h = s.motions, s.horizons_s
    return [(i, m[i % len(m)], float(h[(i // len(m)) % len(h)]), i // (len(m) * len(h))) for i in range(s.runs)]


def timing_row(task: dict) -> dict:
    """One run: the interception trial's timing, under this experiment's column names."""
    return task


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
    title = "Timing (calculation: wall s on the machine of the interception run; move: sim s)"
    help = ("Timing: wall time of the calculation (three frames to joint angles) and sim time of the robot moves, "
            "read from the Table 4.2 trials of `p5 intercept-linear` and `p5 intercept-circular` (each is a look "
            "and a move of the kind the thesis timed).")
    settings_class = TimingSettings
    settings_name = "timing"
    table = "timing"
    count = "runs"
    count_help = "Runs (default 1000, the thesis's); at most what the interception folders hold."
    ran_column = "runs"
    quick = {"runs": 60}
    studied = True

    def study_settings(self, settings, counts):
        """Every interception trial of a study's point: its Table 4.2 rows times their count."""
        rows = sum(e.rows(e.default_settings()) for e in (LINEAR, CIRCULAR))
        return replace(settings, runs=rows * counts["intercept_trials"])

    def study_statistics(self, comparison, every_row=False):
        """The move time: the calculation's wall time measures the machine, not the plant."""
        return comparison[~comparison.quantity.str.startswith("calculation_time")]
    plots = ("timing.png",)
    simulates = False  # each run is an interception trial's own timing: no plant is built here
    inputs = (Input("--linear", "intercept-linear", ("trials.csv",), "Folder of a `p5 intercept-linear` run "
                    "(the linear motions' looks and moves)."),
              Input("--circular", "intercept-circular", ("trials.csv",), "Folder of a `p5 intercept-circular` run "
                    "(the circular motion's looks and moves)."))
    units = "calculation_time: wall s on the machine of the interception run; robot_move_time: sim s"

    def check(self, ctx: Context) -> None:
        cells = _rows_by_cell(ctx)
        for _, motion, h, k in _plan(ctx):
            source, rows = cells[motion, h]
            if not rows:
                raise UsageError(f"{ctx.input(source)} holds no trials of {motion} at T={h:g} s; timing reads every "
                                 "motion at every horizon of its settings",
                                 next(i.option for i in self.inputs if i.experiment == source))
            if k >= len(rows):
                n = ctx.settings.runs
                fit = min(len(r) for _, r in cells.values()) * len(cells)
                raise UsageError(f"{n} timing runs need {k + 1} trials of {motion} at T={h:g} s, but "
                                 f"{ctx.input(source)} holds {len(rows)}; allowed: 1..{fit} runs with these "
                                 "folders (or run the interception commands with more --trials)", "--trials")

    def tasks(self, ctx: Context):
        cells = _rows_by_cell(ctx)
        out = []
        for i, motion, h, k in _plan(ctx):
            source, rows = cells[motion, h]
            r = rows[k]
            out.append({"run": i, "seed": int(r["seed"]), "motion": motion, "horizon": h, "source": source,
                        "source_row": r["row"], "source_trial": int(r["trial"]),
                        **{new: r[old] for old, new in COLUMNS.items()}})
        return out

    trial = staticmethod(timing_row)

    def summarise(self, ctx, records):
        trials = pd.DataFrame(records)
        trials["settled"] = trials.settled.astype(bool)
        trials["hold"] = trials.hold.astype(bool)
        return Outcome(trials, summarise_runs(trials), 0.0)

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


EXPERIMENT = Timing()
