"""Every predictor on the Table 4.2 trial (thesis ch. V's future work): estimator x motion
x horizon x look, beside the Cramer-Rao bound for white centre noise.

Every estimator sees the same trials: a trial's seed derives from (seed, row name,
trial index) alone, so the first trials of each cell are the same trials as Table 4.2's,
and differences between rows are the estimators'.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..estimation.bounds import crlb_circular, crlb_linear
from ..experiment import Context, Experiment, Input, Outcome
from ..lazy import lazy_module
from ..settings import SettingsError, load_settings
from .intercept import ESTIMATORS, MOTIONS, BranchTask, LookSettings, branch_trial, in_view_start_box_cm, look_tasks
from .kalman import measurement_sigma_px

pd = lazy_module("pandas", __name__, "pd")


@dataclass(frozen=True)
class CompareSettings:
    """experiments/compare-estimators.toml; the trial's other settings are intercept.toml's."""

    estimators: tuple[str, ...]
    motions: tuple[str, ...]
    horizons_s: tuple[float, ...]
    looks: tuple[tuple[int, float], ...]   # (images, wait between snaps in s)
    trials: int
    look: LookSettings | None = None

    def __post_init__(self):
        if any(e not in ESTIMATORS for e in self.estimators):
            raise SettingsError(f"estimators must be some of {', '.join(ESTIMATORS)}")
        if any(m not in MOTIONS for m in self.motions):
            raise SettingsError(f"motions must be some of {', '.join(MOTIONS)}")
        if self.trials < 1:
            raise SettingsError(f"trials must be at least 1, not {self.trials}")


def short_term_sigma_px(allan: pd.DataFrame, tau_s: float, zoom: int) -> float:
    """The static run's Allan deviation at averaging time ``tau_s`` (log-log interpolation,
    mean over Table 4.1's runs and axes: the cross-hairs centres, as the estimator sees
    them), in full-frame px: the frame-to-frame part of the scatter."""
    if "series" in allan.columns:
        allan = allan[allan.series == "table"]
    a = allan.groupby("tau_s").allan_dev_px.mean()
    tau = float(np.clip(tau_s, a.index.min(), a.index.max()))
    return float(zoom * np.exp(np.interp(np.log(tau), np.log(a.index.to_numpy()), np.log(a.to_numpy()))))


def estimator_table(trials: pd.DataFrame, spec, sigma: float, allan: pd.DataFrame) -> pd.DataFrame:
    """Mean and RMS error magnitude per (estimator, motion, horizon, look), with the
    Cramer-Rao RMS bound for white centre noise of ``sigma`` and of the short-term sigma."""
    r_px = float(spec.targets.circle_radius_cm) * float(spec.camera.px_per_cm_full)
    w = 2 * np.pi * float(spec.targets.circle_rpm) / 60.0
    lines = []
    keys = ["estimator", "motion_name", "horizon", "images", "interval_s"]
    for (est, motion, T, images, interval), g in trials.groupby(keys, sort=False):
        ok = g[g.status == "ok"]
        spacing = float(((g.t3_s - g.t1_s) / max(images - 1, 1)).median())
        t_img = np.arange(images) * spacing - (images - 1) * spacing
        sigma_short = short_term_sigma_px(allan, spacing, int(spec.camera.zoom))
        crlb = (lambda s_px: crlb_circular(t_img, T, s_px, r_px, w)) if motion == "circular" else \
            (lambda s_px: crlb_linear(t_img, T, s_px))
        bound, bound_short = crlb(sigma), crlb(sigma_short)
        rms = float(np.sqrt(np.mean(ok.err ** 2))) if len(ok) else np.nan
        lines.append({"estimator": est, "motion": motion, "horizon": T, "images": int(images), "interval": interval,
                      "trials": len(g), "mean_err": float(ok.err.mean()) if len(ok) else np.nan, "rms_err": rms,
                      "bound": bound, "efficiency": rms / bound, "ok": len(ok), "lost": int((g.status == "lost").sum()),
                      "look_s": round(spacing * (images - 1), 4), "sigma_short_px": sigma_short,
                      "bound_short": bound_short, "efficiency_short": rms / bound_short})
    return pd.DataFrame(lines)


class CompareEstimators(Experiment):
    name = "compare-estimators"
    title = "Beyond the thesis: predictors compared (full-frame px, |error| per trial)"
    help = ("Every predictor on the Table 4.2 trial: estimator x motion x horizon, with the thesis's three images "
            "and a 2 s look, beside the Cramer-Rao bound (estimators.csv).")
    settings_class = CompareSettings
    settings_name = "compare-estimators"
    calibration = True
    count = "trials"
    count_help = "Trials per cell (default 16)."
    quick = {"trials": 1}
    plots = ("estimators.png",)
    inputs = (Input("--static", "static-imaging", ("summary.csv", "allan.csv"),
                    "Folder of a `p5 static-imaging` run (sigma for the bound)."),)
    units = ("full-frame px; err = |object centre minus laser spot| per trial; bound: Cramer-Rao RMS bound for white "
             "centre noise of measurement_sigma_px (Table 4.1's scatter); bound_short: the same for sigma_short_px, "
             "the static run's Allan deviation at the image spacing (the scatter's fast part; the slow part is "
             "common to a look)")
    why_label = "Why it matters"

    def default_settings(self, path=None, spec=None):
        return replace(super().default_settings(path, spec), look=load_settings(
            LookSettings, "intercept", fixed=spec.settings_for("intercept") if spec is not None else None))

    def tasks(self, ctx: Context):
        """One task per look (images, interval) x motion x horizon x trial, carrying every
        estimator that takes that look (the thesis's only the three images): the look is
        simulated and rendered once and each estimator's trial branches from it."""
        s = ctx.settings
        tasks = []
        for images, interval in s.looks:
            ests = tuple(e for e in s.estimators if not (e.startswith("thesis") and int(images) != 3))
            if not ests:
                continue
            look = replace(s.look, estimator=ests[0], images=int(images), interval_s=float(interval))
            # a longer look starts nearer home where the field would not hold it from the full box (the
            # thesis's three images keep the Table 4.2 box, so their trials are the interception's)
            look = replace(look, start_box_cm=min(look.start_box_cm, in_view_start_box_cm(ctx.spec, look)))
            tasks += [BranchTask(t, ests) for t in look_tasks(ctx.spec, ctx.calibration, look, ctx.seed, s.motions,
                                                               s.horizons_s, s.trials)]
        return tasks

    trial = staticmethod(branch_trial)

    def summarise(self, ctx, records):
        s = ctx.settings
        static = ctx.input("static-imaging")
        sigma = measurement_sigma_px(pd.read_csv(static / "summary.csv"), int(ctx.spec.camera.zoom))
        # the rows in estimator, look, motion, horizon, trial order
        looks = {(int(i), float(dt)): k for k, (i, dt) in enumerate(s.looks)}
        order = {"estimator": {e: k for k, e in enumerate(s.estimators)},
                 "motion": {m: k for k, m in enumerate(s.motions)}, "horizon": {h: k for k, h in enumerate(s.horizons_s)}}
        flat = [r for group in records for r in group]
        flat.sort(key=lambda r: (order["estimator"][r["estimator"]], looks[(r["images"], r["interval_s"])],
                                 order["motion"][f"{r['motion']}-{r['axis']}" if r["axis"] else r["motion"]],
                                 order["horizon"][r["horizon"]], r["trial"]))
        trials = pd.DataFrame(flat)
        trials["motion_name"] = [f"{m}-{a}" if a else m for m, a in zip(trials.motion, trials.axis.fillna(""))]
        trials["err"] = np.hypot(trials.err_x, trials.err_y)
        table = estimator_table(trials, ctx.spec, sigma, pd.read_csv(static / "allan.csv"))
        summary = table.assign(row=[f"{r.estimator} {r.motion} T={r.horizon:g} n={r.images}"
                                    for r in table.itertuples()])
        return Outcome(trials.drop(columns=["motion_name"]), summary, float(trials.sim_s.sum()),
                       files={"estimators.csv": table}, manifest={"measurement_sigma_px": sigma})

    def plot(self, ctx, outcome, out: Path) -> None:
        from ..plots import pyplot, save

        table = outcome.files["estimators.csv"]
        looks = table[["images", "look_s"]].drop_duplicates().sort_values("images")
        motions = list(dict.fromkeys(table.motion))
        fig, axes = pyplot().subplots(len(looks), len(motions), figsize=(4.5 * len(motions), 3.8 * len(looks)),
                                      squeeze=False, sharey="col")
        for i, lk in enumerate(looks.itertuples()):
            for j, motion in enumerate(motions):
                ax = axes[i][j]
                g = table[(table.images == lk.images) & (table.motion == motion)]
                for est, h in g.groupby("estimator", sort=False):
                    ax.semilogy(h.horizon, h.mean_err, marker="o", label=est)
                b = g.groupby("horizon").bound.first()
                ax.semilogy(b.index, b.values, "k--", label="Cramer-Rao bound (RMS)")
                ax.set(title=f"{motion}, {lk.images} images over {lk.look_s:.2f} s", xlabel="T (s)",
                       ylabel="mean |error| (full-frame px)")
                ax.legend(fontsize=7)
        save(fig, out / "estimators.png")


EXPERIMENT = CompareEstimators()
