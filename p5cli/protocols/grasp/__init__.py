"""Grasping a static or moving object by visual servoing (the second source's experiment):
success rate, time to grasp and failures by class per target motion.

The attempt itself, phase by phase, is ``attempt.py``; the hand is ``[gripper]`` in
plant.toml and the phases' settings are experiments/grasp.toml.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import math

import click
import numpy as np
import pandas as pd

from ...experiment import Context, Experiment, Outcome, replace
from ...plant import PlantSpec
from ...seeding import derive_seed
from ...settings import SettingsError
from ..servo import LAWS
from .attempt import PHASES, GraspAttempt, failed, grasp_attempt
from .conditions import CONDITIONS, TARGETS, draw_conditions, draw_target

__all__ = ["EXPERIMENT", "CONDITIONS", "GraspSettings", "GraspTask", "GraspAttempt", "PHASES", "TARGETS",
           "draw_conditions", "draw_target", "grasp_attempt", "wilson"]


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
    law: str = "paper"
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
    sweep: bool = False
    targets: tuple[str, ...] = TARGETS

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


#: The speed sweep's targets (the still puck has no speed).
SWEEP_TARGETS = ("linear", "circular")


def summarise_sweep(trials: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The speed sweep: summary (per target, law and speed: the success rate with its
    Wilson 95% interval and the failures by class) and limits (per target and law: the
    speed factor where the rate falls through 50%, interpolated between the ladder's
    speeds; NaN when it never does, with the top speed's rate)."""
    lines = [{"law": law, "speed": float(v), **_line(tg, "speed", f"{float(v):g}", g)}
             for (tg, law, v), g in trials.groupby(["target", "law", "speed"], sort=False)]
    summary = pd.DataFrame(lines)
    summary = summary[["target", "law", "speed"] + [c for c in summary.columns
                                                    if c not in ("target", "law", "speed", "condition", "bin")]]
    limits = []
    for (tg, law), g in summary.groupby(["target", "law"], sort=False):
        g = g.sort_values("speed")
        v, r = g.speed.to_numpy(), g.success_rate.to_numpy()
        half = math.nan
        below = np.nonzero(r < 0.5)[0]
        if len(below):
            i = int(below[0])
            half = float(v[0]) if i == 0 else float(v[i - 1] + (r[i - 1] - 0.5) / (r[i - 1] - r[i]) * (v[i] - v[i - 1]))
        worst = g.iloc[int(below[0]) if len(below) else -1]
        limits.append({"target": tg, "law": law, "speed_at_50pct": half, "top_speed": float(v[-1]),
                       "rate_at_top": float(r[-1]), "failures_there": worst.failures})
    return summary, pd.DataFrame(limits)


TRIAL_COLUMNS = ["trial", "seed", "target", "status", "time_s", "phase_reached", "frames", "sim_s", "grip_cm",
                 *CONDITIONS]
#: The conditions summary.csv bins the success rate by (three equal bins over each's range).
BINNED = {"speed": "speed_range", "diameter_cm": "diameter_range_cm", "mass_kg": "mass_range_kg",
          "friction": "friction_range", "light": "light_range", "circle_radius_cm": "circle_radius_cm",
          "start_offset_cm": None}


def wilson(k: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """The Wilson score interval of a success rate k / n (95% for the default z); (nan, nan)
    for n = 0.  Unlike the normal approximation it stays inside [0, 1] and is honest at
    k = n: 100 of 100 gives [0.963, 1]."""
    if n <= 0:
        return (math.nan, math.nan)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


def _wilson_bars(g: pd.DataFrame) -> list:
    """matplotlib's yerr for summary rows: each rate's distance to its interval's ends."""
    return [(g.success_rate - g.ci_low).clip(lower=0), (g.ci_high - g.success_rate).clip(lower=0)]


def _line(tg: str, condition: str, bin_: str, g: pd.DataFrame) -> dict:
    ok = g[g.status == "ok"]
    faulted = g.status.str.startswith("fault:")
    fails = g[(g.status != "ok") & ~faulted].status.value_counts().sort_index()
    clean = len(g) - int(faulted.sum())  # attempts an injected fault touched count in neither the rate nor the time
    lo, hi = wilson(len(ok), clean)
    return {"target": tg, "condition": condition, "bin": bin_, "trials": len(g), "successes": len(ok),
            "success_rate": len(ok) / clean if clean else np.nan, "ci_low": lo, "ci_high": hi,
            "mean_time_s": float(ok.time_s.mean()) if len(ok) else np.nan,
            "std_time_s": float(ok.time_s.std(ddof=1)) if len(ok) > 1 else np.nan,
            "failures": "; ".join(f"{k} {v}" for k, v in fails.items()),
            **({"faulted": int(faulted.sum())} if faulted.any() else {})}


def summarise_attempts(trials: pd.DataFrame, targets, settings=None) -> pd.DataFrame:
    """Per target (condition "all"), then per target and condition bin: successes over the
    attempts no injected fault touched with the rate's Wilson 95% interval, the mean time
    to grasp of the successes and its spread, the failures by class."""
    lines = []
    for tg in targets:
        g = trials[trials.target == tg]
        lines.append(_line(tg, "all", "", g))
        if settings is None:
            continue
        for cond, key in BINNED.items():
            if cond == "speed":
                edges = np.asarray(settings.speed_bins, dtype=float)
                values = g[cond]
            elif cond == "start_offset_cm":
                values = np.hypot(g.start_dx_cm, g.start_dy_cm)
                lo, hi = 0.0, float(settings.start_offset_cm) * math.sqrt(2.0)
            else:
                values = g[cond]
                lo, hi = (float(v) for v in getattr(settings, key))
            if cond != "speed":
                if not hi > lo:
                    continue
                edges = np.linspace(lo, hi, 4)
            if values.isna().all():
                continue
            nb = len(edges) - 1
            idx = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, nb - 1)
            for b in range(nb):
                sel = g[(idx == b) & values.notna()]
                if len(sel):
                    lines.append(_line(tg, cond, f"{edges[b]:.3g}-{edges[b + 1]:.3g}", sel))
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
    count_help = "Attempts per target (default: experiments/grasp.toml's 75, 300 over the four targets)."
    quick = {"trials": 2}
    filmable = True
    films = ("static", "linear", "circular", "bar")
    quick_films = ("linear",)
    plots = ("grasp.png", "sweep.png")

    def film_key(self, task):
        """A grasp attempt's row is its target."""
        return task.target, int(task.trial)
    units = "s (sim time from the attempt's start to both fingers on the object)"
    why_label = "Why it matters"

    def options(self):
        return [click.option("--target", "targets", type=click.Choice(list(TARGETS)), multiple=True,
                             help="Target(s), repeatable (default: all four; bar: a still 4 x 2 cm bar the hand "
                                  "must roll onto)."),
                click.option("--law", type=click.Choice(list(LAWS)), default=None,
                             help="paper: eq 4.13 alone; feedforward: with the target's estimated motion "
                                  "fed forward (default: experiments/grasp.toml's)."),
                click.option("--speed-sweep", is_flag=True,
                             help="Instead: success against target speed (experiments/grasp.toml's sweep_speeds, "
                                  "sweep_trials attempts each) for both laws on the moving targets, and the speed "
                                  "where it falls below 50% (default folder results/grasp-sweep).")]

    def configure(self, settings, opts):
        settings = super().configure(settings, opts)
        changes = {}
        if opts.get("targets"):
            changes["targets"] = tuple(opts["targets"])
        if opts.get("law"):
            changes["law"] = opts["law"]
        if opts.get("speed_sweep"):
            changes["sweep"] = True
        return replace(settings, changes, "--target") if changes else settings

    def tasks(self, ctx: Context):
        s = ctx.settings
        if s.sweep:  # the same attempts (seeds, so conditions) at every speed and for both laws
            return [GraspTask(ctx.spec, derive_seed(ctx.seed, self.name, "sweep", tg, i), i, tg, False, s,
                              float(v), law)
                    for tg in s.targets if tg in SWEEP_TARGETS for law in LAWS for v in s.sweep_speeds
                    for i in range(s.sweep_trials)]
        return [GraspTask(ctx.spec, derive_seed(ctx.seed, self.name, tg, i), i, tg, i == 0, s)
                for tg in s.targets for i in range(s.trials)]

    trial = staticmethod(grasp_attempt)

    def summarise(self, ctx, records):
        if ctx.settings.sweep:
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
        if s.sweep:
            fig, (ax, ax2) = pyplot().subplots(1, 2, figsize=(14, 4.2))
            trace = outcome.files["trace.csv"]
            if len(trace):
                for (tg, law, v, trial, status), g in trace.groupby(["target", "law", "speed", "trial", "status"],
                                                                    sort=False):
                    ax2.semilogy(g.t_s, g.err_px.clip(lower=1e-2), lw=0.8,
                                 label=f"{tg} {law} {v:g}x #{trial}: {status}")
            ax2.set(xlabel="t (s)", ylabel="|centroid - axis| (full-frame px)",
                    title="the first failure of each target and law: centring")
            if ax2.get_legend_handles_labels()[0]:
                ax2.legend(fontsize=6)
            for (tg, law), g in outcome.summary.groupby(["target", "law"], sort=False):
                ax.errorbar(g.speed, g.success_rate, yerr=_wilson_bars(g),
                            fmt="o-" if law == "feedforward" else "s:", capsize=3, label=f"{tg} {law}")
            ax.axhline(0.5, color="k", lw=0.6, ls="--")
            ax.set(xlabel="target speed (x the thesis's)", ylabel="success rate (Wilson 95%)", ylim=(0.0, 1.05),
                   title=f"grasp success against speed ({s.sweep_trials} attempts per point)")
            ax.legend(fontsize=7)
            save(fig, out / "sweep.png")
            return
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
            axes[2].errorbar(mid, g.success_rate, yerr=_wilson_bars(g), fmt="o-", capsize=3, label=tg)
        axes[2].set(xlabel="target speed (x the thesis's), bin centre", ylabel="success rate (Wilson 95%)",
                    title="success against speed", ylim=(0.0, 1.05))
        ok = trials[trials.status == "ok"]
        for tg, g in ok.groupby("target", sort=False):
            axes[3].hist(g.time_s, bins=20, alpha=0.6, label=tg)
        axes[3].set(xlabel="time to grasp (s)", ylabel="attempts", title="successful attempts")
        for ax in axes:
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=6)
        save(fig, out / "grasp.png")

    def echo(self, summary: pd.DataFrame) -> list[str]:
        if "law" in summary.columns:  # the speed sweep
            return [f"  {tg:>9} {law:>11}: " + ", ".join(f"{r.speed:g}x {r.success_rate:.0%}" for r in g.itertuples())
                    for (tg, law), g in summary.groupby(["target", "law"], sort=False)]
        return [f"  {r.target:>9}: {r.successes}/{r.trials} grasped ({r.success_rate:.0%}, 95% "
                f"{r.ci_low:.0%}-{r.ci_high:.0%}), mean time {r.mean_time_s:.2f} s"
                + (f"; failures: {r.failures}" if isinstance(r.failures, str) and r.failures else "")
                for r in summary[summary.condition == "all"].itertuples()]

    @staticmethod
    def _sweep_why(root: Path) -> str:
        f = root / "grasp-sweep" / "limits.csv"
        if not f.exists():
            return ""
        lim = pd.read_csv(f, keep_default_na=False, na_values=[""])
        parts = []
        for r in lim.itertuples():
            where = (f"falls below 50% at {r.speed_at_50pct:.2g}x" if r.speed_at_50pct == r.speed_at_50pct
                     else f"stays above 50% to {r.top_speed:g}x ({r.rate_at_top:.0%} there)")
            parts.append(f"{r.target} with the {r.law} law {where}"
                         + (f" (failures there: {r.failures_there})" if isinstance(r.failures_there, str)
                            and r.failures_there else ""))
        return " In the speed sweep, success " + "; ".join(parts) + "."


EXPERIMENT = Grasp()
