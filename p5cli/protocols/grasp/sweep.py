"""Grasp success against the target's speed, for both laws (beyond the second source):
the same drawn attempts of the moving targets at each speed of experiments/grasp.toml's
``sweep_speeds``, ``sweep_trials`` each, and the speed where the rate falls through 50%.

Not part of a plain ``p5 reproduce`` (``reproduced = False``: ``--with-grasp-sweep`` adds
it): at the settings file's ladder it costs about as much as the rest of the reproduction.
"""

from __future__ import annotations

from pathlib import Path


from ...experiment import Context, Experiment, Outcome
from ...lazy import lazy_module
from ...runner import UsageError
from ...seeding import derive_seed
from ..servo import LAWS
from .attempt import failed, grasp_attempt
from .settings import GraspSettings, GraspTask
from .summary import TRIAL_COLUMNS, summarise_sweep, wilson_bars

pd = lazy_module("pandas", __name__, "pd")

__all__ = ["GraspSweep", "SWEEP_TARGETS"]

#: The speed sweep's targets (the still puck has no speed).
SWEEP_TARGETS = ("linear", "circular")


class GraspSweep(Experiment):
    name = "grasp-sweep"
    title = "Beyond the second source: grasp success against the target's speed"
    help = ("Grasp success against target speed: the moving targets at experiments/grasp.toml's sweep_speeds, "
            "sweep_trials attempts each (the same drawn attempts at every speed), for both laws; the speed where "
            "success falls below 50%.")
    settings_class = GraspSettings
    settings_name = "grasp"
    count = "sweep_trials"
    count_help = "Attempts per target, law and speed (default: experiments/grasp.toml's sweep_trials, 20)."
    reproduced = False
    plots = ("sweep.png",)
    units = "success rate (attempts no injected fault touched)"
    why_label = "Why it matters"
    #: The experiment whose attempts these are: their seeds derive from its name, so a
    #: sweep attempt draws the conditions the grasp's own attempt of that seed would.
    draws_as = "grasp"

    flags_off = ("law",)  # it runs both laws

    def check(self, ctx: Context) -> None:
        """The sweep runs the moving targets: a still one has no speed."""
        still = [t for t in ctx.settings.targets if t not in SWEEP_TARGETS]
        if still and len(still) == len(ctx.settings.targets):
            raise UsageError(f"the speed sweep runs the moving targets ({', '.join(SWEEP_TARGETS)}), not "
                             f"{', '.join(still)}", "--target")

    def tasks(self, ctx: Context):
        """The same attempts (seeds, so conditions) at every speed and for both laws."""
        s = ctx.settings
        return [GraspTask(ctx.spec, derive_seed(ctx.seed, self.draws_as, "sweep", tg, i), i, tg, False, s,
                          float(v), law)
                for tg in s.targets if tg in SWEEP_TARGETS for law in LAWS for v in s.sweep_speeds
                for i in range(s.sweep_trials)]

    trial = staticmethod(grasp_attempt)

    def summarise(self, ctx, records):
        trials = pd.DataFrame([{"law": r["law"], **{k: r[k] for k in TRIAL_COLUMNS}} for r in records],
                              columns=["law", *TRIAL_COLUMNS])
        summary, limits = summarise_sweep(trials)
        # every frame of the first failure of each target and law (the slowest speed that failed)
        kept = {}
        for r in sorted(records, key=lambda r: (r["target"], r["law"], r["speed"], r["trial"])):
            if failed(r["status"]) and r["trace"] and (r["target"], r["law"]) not in kept:
                kept[(r["target"], r["law"])] = r
        trace = pd.DataFrame([{"target": r["target"], "law": r["law"], "speed": r["speed"], "trial": r["trial"],
                               "status": r["status"], **row} for r in kept.values() for row in r["trace"]])
        return Outcome(trials, summary, float(trials.sim_s.sum()),
                       files={"limits.csv": limits, "trace.csv": trace},
                       manifest={"sweep_speeds": list(ctx.settings.sweep_speeds),
                                 "sweep_trials": ctx.settings.sweep_trials})

    def plot(self, ctx, outcome, out: Path) -> None:
        from ...plots import pyplot, save

        s = ctx.settings
        fig, (ax, ax2) = pyplot().subplots(1, 2, figsize=(14, 4.2))
        trace = outcome.files["trace.csv"]
        if len(trace):
            for (tg, law, v, trial, status), g in trace.groupby(["target", "law", "speed", "trial", "status"],
                                                                sort=False):
                ax2.semilogy(g.t_s, g.err_px.clip(lower=1e-2), lw=0.8, label=f"{tg} {law} {v:g}x #{trial}: {status}")
        ax2.set(xlabel="t (s)", ylabel="|centroid - axis| (full-frame px)",
                title="the first failure of each target and law: centring")
        if ax2.get_legend_handles_labels()[0]:
            ax2.legend(fontsize=7)
        for (tg, law), g in outcome.summary.groupby(["target", "law"], sort=False):
            ax.errorbar(g.speed, g.success_rate, yerr=wilson_bars(g), fmt="o-" if law == "feedforward" else "s:",
                        capsize=3, label=f"{tg} {law}")
        ax.axhline(0.5, color="k", lw=0.6, ls="--")
        ax.set(xlabel="target speed (x the thesis's)", ylabel="success rate (Wilson 95%)", ylim=(0.0, 1.05),
               title=f"grasp success against speed ({s.sweep_trials} attempts per point)")
        ax.legend(fontsize=7)
        save(fig, out / "sweep.png")

    def echo(self, summary: pd.DataFrame) -> list[str]:
        return [f"  {tg:>9} {law:>11}: " + ", ".join(f"{r.speed:g}x {r.success_rate:.0%}" for r in g.itertuples())
                for (tg, law), g in summary.groupby(["target", "law"], sort=False)]
