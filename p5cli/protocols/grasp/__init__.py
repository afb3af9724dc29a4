"""Grasping a static or moving object by visual servoing (the second source's experiment):
success rate, time to grasp and failures by class per target motion.

The attempt itself, phase by phase, is ``attempt.py``; the hand is ``[gripper]`` in
plant.toml and the phases' settings are experiments/grasp.toml.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import click
import numpy as np
import pandas as pd

from ...experiment import Context, Experiment, Outcome, replace
from ...plant import PlantSpec
from ...seeding import derive_seed
from ...settings import SettingsError
from .attempt import PHASES, TARGETS, GraspAttempt, draw_target, find_blob, grasp_attempt

__all__ = ["EXPERIMENT", "GraspSettings", "GraspTask", "GraspAttempt", "PHASES", "TARGETS", "draw_target",
           "find_blob", "grasp_attempt"]


@dataclass(frozen=True)
class GraspSettings:
    """experiments/grasp.toml (each key's reason is there), and the targets to run."""

    trials: int
    start_box_cm: float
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
    targets: tuple[str, ...] = TARGETS

    def __post_init__(self):
        if not self.targets or any(t not in TARGETS for t in self.targets):
            raise SettingsError(f"targets must be some of {', '.join(TARGETS)}", "--target")
        if self.trials < 1:
            raise SettingsError(f"trials must be at least 1, not {self.trials}", "--trials")
        if self.min_features > self.features:
            raise SettingsError("min_features cannot exceed features")


@dataclass(frozen=True)
class GraspTask:
    spec: PlantSpec
    seed: int
    trial: int
    target: str
    keep_trace: bool
    settings: GraspSettings


#: summary.csv's first columns, then the spread of the times and the failures by class.
SUMMARY_COLUMNS = ["target", "trials", "successes", "success_rate", "mean_time_s"]
TRIAL_COLUMNS = ["trial", "seed", "target", "status", "time_s", "phase_reached", "frames", "sim_s"]


def summarise_attempts(trials: pd.DataFrame, targets) -> pd.DataFrame:
    """Per target: successes over the attempts no injected fault touched, the mean time
    to grasp of the successes and its spread, the failures by class."""
    lines = []
    for tg in targets:
        g = trials[trials.target == tg]
        ok = g[g.status == "ok"]
        faulted = g.status.str.startswith("fault:")
        fails = g[(g.status != "ok") & ~faulted].status.value_counts().sort_index()
        clean = len(g) - int(faulted.sum())  # attempts an injected fault touched count in neither the rate nor the time
        lines.append({"target": tg, "trials": len(g), "successes": len(ok),
                      "success_rate": len(ok) / clean if clean else np.nan,
                      "mean_time_s": float(ok.time_s.mean()) if len(ok) else np.nan,
                      "std_time_s": float(ok.time_s.std(ddof=1)) if len(ok) > 1 else np.nan,
                      "failures": "; ".join(f"{k} {v}" for k, v in fails.items()),
                      **({"faulted": int(faulted.sum())} if faulted.any() else {})})
    return pd.DataFrame(lines)


class Grasp(Experiment):
    name = "grasp"
    title = "Beyond the thesis: grasping static and moving objects by visual servoing"
    help = ("Grasp a static or moving object by visual servoing: align, coarse reach, fine features, fine reach, "
            "grasp, withdraw (the second source's Fig. 2); success rate, time to grasp and failures by class per "
            "target.")
    settings_class = GraspSettings
    settings_name = "grasp"
    count = "trials"
    count_help = "Attempts per target (default: experiments/grasp.toml's 100)."
    quick = {"trials": 2}
    plots = ("grasp.png",)
    units = "s (sim time from the attempt's start to both fingers on the object)"
    why_label = "Why it matters"

    def options(self):
        return [click.option("--target", "targets", type=click.Choice(list(TARGETS)), multiple=True,
                             help="Target motion(s), repeatable (default: all three).")]

    def configure(self, settings, opts):
        settings = super().configure(settings, opts)
        return replace(settings, {"targets": tuple(opts["targets"])}, "--target") if opts.get("targets") else settings

    def tasks(self, ctx: Context):
        s = ctx.settings
        return [GraspTask(ctx.spec, derive_seed(ctx.seed, self.name, tg, i), i, tg, i == 0, s)
                for tg in s.targets for i in range(s.trials)]

    trial = staticmethod(grasp_attempt)

    def summarise(self, ctx, records):
        trials = pd.DataFrame([{k: r[k] for k in TRIAL_COLUMNS} for r in records], columns=TRIAL_COLUMNS)
        trace = pd.DataFrame([{"target": r["target"], "trial": r["trial"], **row} for r in records
                              for row in r["trace"]])
        return Outcome(trials, summarise_attempts(trials, ctx.settings.targets), float(trials.sim_s.sum()),
                       files={"trace.csv": trace},
                       manifest={"trials_per_target": ctx.settings.trials})

    def plot(self, ctx, outcome, out: Path) -> None:
        from ...plots import pyplot, save

        spec, s = ctx.spec, ctx.settings
        trace, trials = outcome.files["trace.csv"], outcome.trials
        fig, axes = pyplot().subplots(1, 3, figsize=(15, 4))
        for tg, g in trace.groupby("target", sort=False):
            axes[0].plot(g.t_s, g.z_true_cm, lw=0.9, label=f"{tg} true")
            axes[0].plot(g.t_s, g.z_est_cm, lw=0.9, ls="--", label=f"{tg} estimated")
            axes[1].semilogy(g.t_s, g.err_px.clip(lower=1e-2), lw=0.8, label=tg)
        axes[0].axhline(spec.gripper.finger_length_cm - spec.mount.drop_cm - s.grip_depth_cm, color="k",
                        lw=0.6, ls=":")
        axes[0].set(xlabel="t (s)", ylabel="depth of the object's top (cm)",
                    title="first attempt: approach (goal dotted)")
        axes[1].set(xlabel="t (s)", ylabel="|centroid - axis| (full-frame px)", title="first attempt: centring")
        ok = trials[trials.status == "ok"]
        for tg, g in ok.groupby("target", sort=False):
            axes[2].hist(g.time_s, bins=20, alpha=0.6, label=tg)
        axes[2].set(xlabel="time to grasp (s)", ylabel="attempts", title="successful attempts")
        for ax in axes:
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
        save(fig, out / "grasp.png")

    def echo(self, summary: pd.DataFrame) -> list[str]:
        return [f"  {r.target:>9}: {r.successes}/{r.trials} grasped ({r.success_rate:.0%}), mean time "
                f"{r.mean_time_s:.2f} s" + (f"; failures: {r.failures}" if isinstance(r.failures, str) and r.failures
                                            else "") for r in summary.itertuples()]

    def report_body(self, folder: Path, root: Path) -> str:
        from ...report import table

        return table(pd.read_csv(folder / "summary.csv"))

    def why(self, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv")
        t = pd.read_csv(folder / "trials.csv")
        fails = t[(t.status != "ok") & ~t.status.str.startswith("fault:")]
        seen = ", ".join(f"{k} {v}" for k, v in fails.status.value_counts().items()) or "none"
        return (f"The second source's phases on the grasp world: align on the centroid, reach on SSD features with "
                f"the depth estimated on line from the outline's expansion and the encoders' approach, fine features "
                f"once the object fills the frame, close on contact, lift and hold for a second. Success "
                f"{', '.join(f'{r.target} {r.success_rate:.0%}' for r in s.itertuples())}; mean times "
                f"{', '.join(f'{r.mean_time_s:.2f}' for r in s.itertuples())} s (sd "
                f"{', '.join(f'{r.std_time_s:.2g}' for r in s.itertuples())}); failures seen: {seen}. A moving "
                f"object is grasped because the law keeps centring it while the fingers close; the look-then-move "
                f"of Table 4.2 would have to predict its place seconds ahead.")


EXPERIMENT = Grasp()
