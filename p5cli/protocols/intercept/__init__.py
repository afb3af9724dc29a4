"""Look-then-move interception: Table 4.2 (thesis ch. IV p. 72-75, the listing's MAIN loop).

One trial: the arm at home; the disk moving; ``images`` snaps ``interval_s`` apart (the
program snaps, waits, snaps: the field sync makes the real spacing 17/60 s); the
calculation (centres, estimate, calibration, kinematics; its wall time measured around
the real code); the sim clock advanced by the calculation's latency; the catch-up guard;
the move; a wait until ``horizon`` s after the last image; a last snap; the error =
object centre minus the laser spot's calibrated pixel, full-frame centred px.
``timing`` runs the same trial up to the move; ``compare-estimators`` and ``p5 sweep``
run it with other settings.

The package: ``settings`` (the look settings), ``look`` (how a look fits the plant),
``trial`` (one trial and a row's chain), ``table`` (Table 4.2's summary and plot); this
module holds the CLI options and the two experiments, and re-exports the rest."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path


from ...experiment import Context, Experiment, Outcome
from ...lazy import lazy_module
from ...names import Table42Row
from .look import (check_change_threshold, check_in_view, circular_displacement_px, field_room_cm, largest_change_px,
                   in_view_start_box_cm, linear_displacement_px, look_duration_s, look_of, row_name, snap_spacing_s)
from .settings import (AXES, check_estimator, check_horizons, check_images, check_interval, check_latency, ESTIMATORS,
                       horizon_error, IMAGES_RANGE, LookSettings, LOOPS, MAX_HORIZON_S, MAX_INTERVAL_S,
                       imm_settings, MAX_LATENCY_S, MOTIONS, ORACLE, intercept_look)
from .table import plot_table_42, summarise_table, SUMMARY_COLUMNS
from .trial import (_intercept, _loop, branch_trial, BranchTask, calculate, centre_px, draw_motion,
                    intercept_trial, listing_path, look_and_move, look_differences, look_images, look_task,
                    look_tasks, LookTask, row_chain, row_or_trial, row_tasks, RowTask, truth_calculation)

pd = lazy_module("pandas", __name__, "pd")


# ----------------------------------------------------------------- the experiments
class Intercept(Experiment):
    """Table 4.2 for some motions: trials.csv, summary.csv, comparison.csv, table-4.2.png."""

    settings_class = LookSettings
    settings_name = "intercept"
    table = "4.2"
    calibration = True
    count = "trials"
    count_help = "Trials per row (default 100, the thesis's)."
    ran_column = "ok"
    quick = {"trials": 10}
    studied = True
    filmable = True
    plots = ("table-4.2.png",)
    units = "full-frame px (X = 2x - 256, Y = 2y - 240); err = object centre minus laser spot"

    def __init__(self, name: str, motions: tuple[str, ...], title: str, help: str, axis_option: bool,
                 films: tuple[str, ...] = (), quick_films: tuple[str, ...] = ()):
        self.name, self.motions, self.title, self.help = name, motions, title, help
        self.flags_off = () if axis_option else ("motions",)  # --axis only where there are linear blocks
        self.films, self.quick_films = films, quick_films

    def default_settings(self, path=None, spec=None):
        return replace(super().default_settings(path, spec), motions=self.motions)

    def thesis_rows(self, rows):
        """Table 4.2's rows of this experiment's motions (linear or circular)."""
        kinds = {Table42Row.kind(m) for m in self.motions}
        return rows[[Table42Row.parse(r).motion in kinds for r in rows.row]]

    def study_settings(self, settings, counts):
        return replace(settings, trials=counts["intercept_trials"])

    def rows(self, settings) -> int:
        """How many Table 4.2 rows ``settings`` run (motion x horizon)."""
        return len(settings.motions) * len(settings.horizons_s)

    def tasks(self, ctx: Context):
        return row_tasks(look_tasks(ctx.spec, ctx.calibration, ctx.settings, ctx.seed), ctx.settings.loops)

    trial = staticmethod(row_or_trial)

    def summarise(self, ctx: Context, records: list) -> Outcome:
        trials = pd.DataFrame([r for rec in records for r in (rec if isinstance(rec, list) else [rec])])
        return Outcome(trials, summarise_table(trials), float(trials.sim_s.sum()),
                       manifest={"summary_columns": SUMMARY_COLUMNS})

    def plot(self, ctx, outcome, out: Path) -> None:
        plot_table_42(outcome.summary, out / "table-4.2.png")

    def headline(self, comparison):
        return comparison[comparison.quantity.str.startswith("mean_err")]

    def echo(self, summary) -> list[str]:
        """A line for each row with trials outside the statistics, saying why, or late
        ones inside them."""
        lines = []
        for r in summary.itertuples():
            # a count column only some rows give (faults, late) is NaN on the others: none there
            why = {k: int(v) if (v := getattr(r, k, 0)) == v else 0 for k in ("lost", "unreachable", "faults")}
            late = int(v) if (v := getattr(r, "late", 0)) == v else 0
            if any(why.values()) or late:
                parts = [f"{n} {k}" for k, n in why.items() if n]
                if late:
                    parts.append(f"{late} of the measured late (the calculation and the move outlast "
                                 f"T = {r.horizon:g} s; in the statistics)")
                lines.append(f"  {r.row}: {r.ok} of {r.trials} trials measured; {', '.join(parts)}")
        return lines


LINEAR = Intercept("intercept-linear", AXES["both"],
                   "Table 4.2: overall system error, linear motion (full-frame px, mean |error|)",
                   "Table 4.2, linear motion: three images, predict T ahead, move, error at T (full-frame px).",
                   axis_option=True, films=("linear x T=5", "linear y T=5"), quick_films=("linear x T=5",))


CIRCULAR = Intercept("intercept-circular", ("circular",),
                     "Table 4.2: overall system error, circular motion (full-frame px, mean |error|)",
                     "Table 4.2, circular motion (the plant's circle, [targets]: the thesis's 4 in at 1.5 rpm, "
                     "measured to two figures): the same look-then-move trials.",
                     axis_option=False, films=("circular T=5",))

#: The package's names (the submodules' re-exported for the callers of the old module).
__all__ = [
    "check_change_threshold", "check_in_view", "circular_displacement_px", "field_room_cm", "in_view_start_box_cm",
    "largest_change_px",
    "linear_displacement_px", "look_duration_s", "look_of", "row_name", "snap_spacing_s", "check_estimator",
    "check_horizons", "imm_settings", "intercept_look",
    "check_images", "check_interval", "check_latency", "ESTIMATORS", "horizon_error", "IMAGES_RANGE",
    "LookSettings", "LOOPS", "MAX_HORIZON_S", "MAX_INTERVAL_S", "MAX_LATENCY_S", "MOTIONS", "plot_table_42",
    "summarise_table", "SUMMARY_COLUMNS", "_intercept", "_loop", "branch_trial", "BranchTask", "calculate",
    "centre_px", "draw_motion", "intercept_trial", "listing_path", "look_and_move", "look_differences",
    "look_images", "look_task", "look_tasks", "LookTask", "ORACLE", "row_chain", "row_or_trial", "row_tasks", "RowTask",
    "truth_calculation", "AXES", "Intercept", "LINEAR", "CIRCULAR"
]
