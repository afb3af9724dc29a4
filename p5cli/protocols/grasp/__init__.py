"""Grasping a static or moving object by visual servoing (the second source's experiment):
success rate, time to grasp and failures by class per target motion (``Grasp``), and the
success rate against the target's speed for both laws (``GraspSweep``, ``sweep.py``).

The attempt itself, phase by phase, is ``attempt.py``; the hand is ``[gripper]`` in
plant.toml and the phases' settings are experiments/grasp.toml (``settings.py``); the
tables are ``summary.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...experiment import Context, Experiment, Outcome
from ...lazy import lazy_module
from ...seeding import derive_seed
from .attempt import PHASES, GraspAttempt, failed, grasp_attempt
from .conditions import CONDITIONS, TARGETS, draw_conditions, draw_target
from .settings import GraspSettings, GraspTask
from .summary import TRIAL_COLUMNS, summarise_attempts, summarise_sweep, wilson, wilson_bars
from .sweep import GraspSweep

pd = lazy_module("pandas", __name__, "pd")

__all__ = ["EXPERIMENT", "SWEEP", "CONDITIONS", "GraspSettings", "GraspTask", "GraspAttempt", "PHASES", "TARGETS",
           "draw_conditions", "draw_target", "grasp_attempt", "summarise_sweep", "wilson"]


class Grasp(Experiment):
    name = "grasp"
    title = "Beyond the thesis: grasping static and moving objects by visual servoing"
    help = ("Grasp a static or moving object by visual servoing: align, coarse reach, fine features, fine reach, "
            "grasp, withdraw (the second source's Fig. 2); success rate, time to grasp and failures by class per "
            "target.")
    settings_class = GraspSettings
    settings_name = "grasp"
    count = "trials"
    count_help = "Attempts per target (default: experiments/grasp.toml's 75, 300 over the four targets)."
    quick = {"trials": 2}
    filmable = True
    films = ("static", "linear", "circular", "bar")
    quick_films = ("linear",)
    plots = ("grasp.png",)

    def film_key(self, task):
        """A grasp attempt's row is its target."""
        return task.target, int(task.trial)
    units = "s (sim time from the attempt's start to both fingers on the object)"
    why_label = "Why it matters"

    def tasks(self, ctx: Context):
        s = ctx.settings
        return [GraspTask(ctx.spec, derive_seed(ctx.seed, self.name, tg, i), i, tg, i == 0, s)
                for tg in s.targets for i in range(s.trials)]

    trial = staticmethod(grasp_attempt)

    def summarise(self, ctx, records):
        trials = pd.DataFrame([{k: r[k] for k in TRIAL_COLUMNS} for r in records], columns=TRIAL_COLUMNS)
        # the first attempt of each target, and its first failure (an attempt that ended
        # other than ok or by an injected fault)
        kept = {}
        for r in sorted(records, key=lambda r: (r["target"], r["trial"])):
            for role, wanted in (("first", r["trial"] == 0), ("first failure", failed(r["status"]))):
                if wanted and r["trace"] and (r["target"], role) not in kept:
                    kept[(r["target"], role)] = r
        trace = pd.DataFrame([{"target": r["target"], "trial": r["trial"], "kept_as": role, **row}
                              for (_, role), r in kept.items() for row in r["trace"]])
        return Outcome(trials, summarise_attempts(trials, ctx.settings.targets, ctx.settings),
                       float(trials.sim_s.sum()),
                       files={"trace.csv": trace},
                       manifest={"trials_per_target": ctx.settings.trials})

    def plot(self, ctx, outcome, out: Path) -> None:
        from ...plots import pyplot, save

        spec, s = ctx.spec, ctx.settings
        trace, trials, summary = outcome.files["trace.csv"], outcome.trials, outcome.summary
        fig, axes = pyplot().subplots(1, 4, figsize=(20, 4))
        if len(trace):
            for (tg, role, trial), g in trace.groupby(["target", "kept_as", "trial"], sort=False):
                ls = "-" if role == "first" else ":"
                name = f"{tg}" if role == "first" else f"{tg} #{trial} failed"
                axes[0].plot(g.t_s, g.z_true_cm, lw=0.9, ls=ls, label=f"{name} true")
                axes[0].plot(g.t_s, g.z_est_cm, lw=0.9, ls="--" if role == "first" else "-.", label=f"{name} est.")
                axes[1].semilogy(g.t_s, g.err_px.clip(lower=1e-2), lw=0.8, ls=ls, label=name)
        axes[0].axhline(spec.gripper.finger_length_cm - spec.mount.drop_cm - s.grip_depth_cm, color="k",
                        lw=0.6, ls=":")
        axes[0].set(xlabel="t (s)", ylabel="depth of the object's top (cm)",
                    title="first attempt and first failure: approach (goal dotted)")
        axes[1].set(xlabel="t (s)", ylabel="|centroid - axis| (full-frame px)",
                    title="first attempt (solid) and first failure (dotted): centring")
        sp = summary[summary.condition == "speed"]
        for tg, g in sp.groupby("target", sort=False):
            mid = [np.mean([float(x) for x in b.split("-")]) for b in g["bin"]]
            axes[2].errorbar(mid, g.success_rate, yerr=wilson_bars(g), fmt="o-", capsize=3, label=tg)
        axes[2].set(xlabel="target speed (x the thesis's), bin centre", ylabel="success rate (Wilson 95%)",
                    title="success against speed", ylim=(0.0, 1.05))
        if len(sp) and (sp.success_rate == 1.0).all():  # a flat line at the ceiling: say what it does tell
            axes[2].text(0.5, 0.35, f"every bin 100%: {int(sp.trials.sum())} attempts;\nthe lowest 95% bound "
                         f"{sp.ci_low.min():.0%}", transform=axes[2].transAxes, ha="center", fontsize=9)
        ok = trials[trials.status == "ok"]
        for tg, g in ok.groupby("target", sort=False):
            axes[3].hist(g.time_s, bins=20, alpha=0.6, label=tg)
        axes[3].set(xlabel="time to grasp (s)", ylabel="attempts", title="successful attempts")
        for ax in axes:
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=8)
        save(fig, out / "grasp.png")

    def echo(self, summary: pd.DataFrame) -> list[str]:
        return [f"  {r.target:>9}: {r.successes}/{r.trials} grasped, {r.success_rate:.0%} (95% interval "
                f"{r.ci_low:.0%} to {r.ci_high:.0%}), mean time {r.mean_time_s:.2f} s"
                + (f"; failures: {r.failures}" if isinstance(r.failures, str) and r.failures else "")
                for r in summary[summary.condition == "all"].itertuples()]


EXPERIMENT = Grasp()

SWEEP = GraspSweep()
