"""Every predictor on the Table 4.2 trial (thesis ch. V's future work): estimator x motion
x horizon x look, beside the bound of what any predictor of the models considered can do
under the noise the plant makes.

Every estimator sees the same trials: a trial's seed derives from (seed, row name,
trial index) alone, so the first trials of each cell are the same trials as Table 4.2's,
and differences between rows are the estimators'.  The estimator ``truth`` sends the arm
to where the object truly is at T: its error is what no predictor removes (the arm's
positioning, the final snap's own centre, the calibration's laser pixel).

The bound (``p5cli.estimation.bounds``): per cell, the smallest over the model families
(constant velocity, constant acceleration, uniform circle) of the best linear unbiased
prediction's mean square error under the noise the plant makes.  ``bound_pred`` bounds the
prediction's own error |pred - true| (full-frame px, every look with a prediction, so no
trial whose final snap lost the disk drops out of it; a cell's predictions are scored on
``prediction_factor`` times its trials' looks, the first ``trials`` moving the arm and the
rest looks alone from trial ``looks_from`` on, ``ratio_table`` holding the selector and
the IMM to the best fixed model); its moments are the look's in ``p5 look-noise`` (the
per-image errors against the calibrated pixel of the disk's true place, INTEGER centres
for the thesis's estimator and fractional for the others, over many moving looks of the
same plant and none of these trials), so that the bound's weights are not fitted to the
errors they are scored on.  ``bound_pred_own`` is the same bound from the cell's own
looks, which is low by its sample's chance.  ``bound`` bounds the table's final error
(kriging: the arm's and the final snap's own error, less what the look shares of it),
whose RMS is over the trials the final snap measured; it needs the final error's moments
joint with the look's, so they are the cell's own: each record's look errors and the truth
branch's final error of the same trial.  A circle is in the bound only where the look
identifies its rate (standard error under half the rate): three images do not, and there a
predictor that mixes a line and a circle may beat every single family (``bound_note``).
The selector and the IMM are told the same moments as ``bound_pred`` (the moving looks' of
``p5 look-noise``, pooled over the motions).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..estimation.bounds import crlb_circular, crlb_linear, FAMILIES, oracle_bound, prediction_only, rate_identified
from ..estimation.gate import gross_images, MIN_IMAGES
from ..estimation.gls import rms_interval, second_moments
from ..experiment import Context, Experiment, Input, Outcome
from ..lazy import lazy_module
from ..runner import UsageError
from ..seeding import derive_seed
from ..settings import SettingsError
from .intercept import (ESTIMATORS, MOTIONS, ORACLE, BranchTask, LookSettings, branch_trial, intercept_look, look_of,
                        look_tasks)
from .intercept.trial import LOOK_ONLY
from .kalman import measurement_sigma_px
from .look_noise import noise_looks, noise_matrices

pd = lazy_module("pandas", __name__, "pd")


@dataclass(frozen=True)
class CompareSettings:
    """experiments/compare-estimators.toml; the trial's other settings are intercept.toml's."""

    estimators: tuple[str, ...]
    motions: tuple[str, ...]
    horizons_s: tuple[float, ...]
    looks: tuple[tuple[int, float], ...]   # (images, wait between snaps in s)
    trials: int
    prediction_factor: int = 1     # per cell, trials x this many looks score the predictions
    looks_from: int | None = None  # the looks alone's first trial index (at least right after the moving trials)
    look: LookSettings | None = None

    def __post_init__(self):
        if any(e not in ESTIMATORS for e in self.estimators):
            raise SettingsError(f"estimators must be some of {', '.join(ESTIMATORS)}")
        if any(m not in MOTIONS for m in self.motions):
            raise SettingsError(f"motions must be some of {', '.join(MOTIONS)}")
        if self.trials < 1:
            raise SettingsError(f"trials must be at least 1, not {self.trials}")
        if self.prediction_factor < 1:
            raise SettingsError(f"prediction_factor must be a whole number of at least 1, not {self.prediction_factor}")
        if self.looks_from is not None and self.looks_from < 0:
            raise SettingsError(f"looks_from must be a trial index (0 or more), not {self.looks_from}")

    @property
    def scored(self) -> int:
        """Trials per cell whose predictions are scored: the first ``trials`` move the arm,
        the rest are looks alone (``intercept.trial.look_only_trial``)."""
        return self.trials * self.prediction_factor

    @property
    def indices(self) -> list[int]:
        """The scored trials' indices in a cell: the moving trials 0 .. trials - 1, then the
        looks alone from ``looks_from`` on, or right after the moving trials when there is
        no ``looks_from`` or they reach it (a look alone is never a moving trial)."""
        start = max(self.trials, self.looks_from or 0)
        return list(range(self.trials)) + list(range(start, start + self.scored - self.trials))


def centre_kind(estimator: str) -> str:
    """The centres an estimator takes: the listing's INTEGER ones (the thesis's estimator
    as it ran), else the fractional ones."""
    return "integer" if estimator == "thesis" else "fractional"


def _image_times(g: pd.DataFrame, images: int) -> np.ndarray:
    """The look's image times relative to the last image, s (the trials' own spacing)."""
    spacing = float(((g.t3_s - g.t1_s) / max(images - 1, 1)).median())
    return np.arange(images) * spacing - (images - 1) * spacing


def look_moments(truth: pd.DataFrame, kind: str, gross_px: float) -> tuple[tuple, tuple, int, dict]:
    """The noise of a cell's looks from its truth trials (every estimator of a trial saw the
    same look), over the trials with every image found and the final snap measured: per
    axis (S, k, s_ff) with S = E[e e^T] of the look images' errors (``kind`` centres, the
    records' ``look_err*``), k = E[e e_f] and s_ff = E[e_f^2] with e_f the truth branch's
    final error (px, px^2), over those trials whose look holds no gross image
    (``gate.gross_images`` beyond ``gross_px``; none in a look shorter than the gate's
    ``MIN_IMAGES``, where no predictor could tell one), and how many those are; and how many
    trials lose which images as gross (tuple of indices -> count; ``()`` the whole look)."""
    suffix = "_int" if kind == "integer" else ""
    ok = truth[truth.status == "ok"]
    e = {a: np.array([np.array(v.split(), dtype=float) for v in ok[f"look_err{suffix}_{a}"]]) for a in "xy"}
    ef = {a: ok[f"err_{a}"].to_numpy(dtype=float) for a in "xy"}
    if not len(ok):
        return (np.zeros((0, 0)), np.zeros(0), 0.0), (np.zeros((0, 0)), np.zeros(0), 0.0), 0, {}
    keep = np.all(np.isfinite(e["x"]) & np.isfinite(e["y"]), axis=1) & np.isfinite(ef["x"]) & np.isfinite(ef["y"])
    gross = gross_images(e["x"][keep], e["y"][keep], gross_px, MIN_IMAGES)
    patterns: dict = {}
    for row in gross:
        out = tuple(int(i) for i in np.flatnonzero(row))
        patterns[out] = patterns.get(out, 0) + 1
    clean = ~gross.any(axis=1)
    noise = []
    for a in "xy":
        ea, fa = e[a][keep][clean], ef[a][keep][clean]
        noise.append((second_moments(ea), second_moments(ea, fa), float(second_moments(fa[:, None])[0, 0])))
    return noise[0], noise[1], int(clean.sum()), patterns


def estimator_table(trials: pd.DataFrame, spec, sigma: float, gross_px: float, cov=None) -> pd.DataFrame:
    """Per (estimator, motion, horizon, look): the final error's mean and RMS over the
    measured trials (the looks alone, status ``LOOK_ONLY``, moved no arm), the prediction's
    own RMS error over every look with a prediction,
    their bounds (``bound_pred``, ``bound``: the module's docstring), the efficiencies
    (RMS / bound) with their 95% intervals (chi-square on the trials' count), and the
    white-noise Cramer-Rao bound of Table 4.1's sigma beside them (``bound_white``).

    ``bound_pred``'s moments are ``cov``'s (covariance.csv of ``p5 look-noise``: many looks
    of the same plant, none of these trials), with the cell's own share of gross images
    left out by the oracle; ``bound_pred_own`` is the same bound from the cell's own looks,
    whose weights are fitted to the very errors they are scored on (so it is low by the
    sample's chance, more so the more images a look has).  ``bound`` needs the final
    error's moments joint with the look's, which only the cell's truth trials have."""
    r_px = float(spec.targets.circle_radius_cm) * float(spec.camera.px_per_cm_full)
    w = 2 * np.pi * float(spec.targets.circle_rpm) / 60.0
    keys = ["estimator", "motion_name", "horizon", "images", "interval_s"]
    lines, bounds = [], {}
    for (est, motion, T, images, interval), scored in trials.groupby(keys, sort=False):
        g = scored[scored.status != LOOK_ONLY]  # the trials that moved the arm
        ok = g[g.status == "ok"]
        t_img = _image_times(g, int(images))
        kind = centre_kind(est)
        key = (motion, T, int(images), float(interval), kind)
        if key not in bounds:
            cell = trials[(trials.estimator == ORACLE) & (trials.motion_name == motion) & (trials.horizon == T)
                          & (trials.images == images) & (trials.interval_s == interval)]
            nx, ny, n_moments, patterns = look_moments(cell, kind, gross_px)
            own = n_moments > int(images)  # the moments of a look need more trials than images
            if cov is not None:
                Sx, Sy = noise_matrices(cov, int(images), float(interval), kind)
                looks = noise_looks(cov, int(images), float(interval), kind)
            else:
                Sx, Sy, looks = (nx[0], ny[0], n_moments) if own else (None, None, 0)
            circle = Sx is not None and (motion != "circular" or rate_identified(t_img, Sx, Sy, r_px, w))
            fams = FAMILIES if circle else tuple(f for f in FAMILIES if f != "circle")
            patterns = patterns or {(): 1}
            pred = oracle_bound(motion, t_img, T, prediction_only(Sx), prediction_only(Sy), patterns, r_px, w,
                                fams) if Sx is not None else None
            pred_own = oracle_bound(motion, t_img, T, prediction_only(nx[0]), prediction_only(ny[0]), patterns,
                                    r_px, w, fams) if own else None
            final = oracle_bound(motion, t_img, T, nx, ny, patterns, r_px, w, fams) if own else None
            bounds[key] = (pred, pred_own, final, circle, looks, n_moments,
                           sum(n for out, n in patterns.items() if out) if own else 0)
        bp, bp_own, bf, circle, looks, n_moments, n_gross = bounds[key]
        pred = np.hypot(scored.pred_x - scored.true_x, scored.pred_y - scored.true_y).dropna()
        pred_rms = float(np.sqrt(np.mean(pred ** 2))) if len(pred) else math.nan
        rms = float(np.sqrt(np.mean(ok.err ** 2))) if len(ok) else math.nan
        bound_pred = math.sqrt(bp["mse"]) if bp else math.nan
        bound_pred_own = math.sqrt(bp_own["mse"]) if bp_own else math.nan
        bound = math.sqrt(max(bf["mse"], 0.0)) if bf else math.nan
        if est == ORACLE:
            bound_pred, bound_pred_own, bound = 0.0, 0.0, rms  # what no predictor removes: the truth's own error
        white = crlb_circular(t_img, T, sigma, r_px, w) if motion == "circular" else crlb_linear(t_img, T, sigma)
        censored = len(ok) < len(g)
        eff = rms / bound if not censored and bound > 0 else math.nan
        eff_lo, eff_hi = (v / bound for v in rms_interval(rms, len(ok))) if eff == eff else (math.nan,) * 2
        peff = pred_rms / bound_pred if bound_pred > 0 else math.nan
        p_lo, p_hi = (v / bound_pred for v in rms_interval(pred_rms, len(pred))) if peff == peff else (math.nan,) * 2
        note = "" if circle else "the look does not identify a circle's rate: no single family bounds a mixed predictor"
        lines.append({"estimator": est, "motion": motion, "horizon": T, "images": int(images), "interval": interval,
                      "trials": len(g), "mean_err": float(ok.err.mean()) if len(ok) else math.nan, "rms_err": rms,
                      "bound": bound, "efficiency": eff, "efficiency_low": eff_lo, "efficiency_high": eff_hi,
                      "pred_rms": pred_rms, "pred_trials": len(pred), "bound_pred": bound_pred,
                      "pred_efficiency": peff,
                      "pred_efficiency_low": p_lo, "pred_efficiency_high": p_hi,
                      "bound_family": (bp or {}).get("family", "") if est != ORACLE else "",
                      "bound_bias2": bp["bias2"] if bp else math.nan, "bound_note": note, "moments_from": n_moments,
                      "gross_looks": n_gross,
                      "ok": len(ok), "lost": int((g.status == "lost").sum()),
                      "unreachable": int((g.status == "unreachable").sum()),
                      "look_s": round(float(-t_img[0]), 4), "centres": kind, "bound_white": white,
                      "bound_pred_own": bound_pred_own, "bound_looks": looks,
                      "bound_family_final": bf["family"] if bf and est != ORACLE else ""})
    return pd.DataFrame(lines)


#: The fixed models a selector or the IMM chooses among (their best is what they are held to).
FIXED = ("cv", "ca", "circle")

#: Bootstrap resamples behind ``ratio_table``'s intervals.
RESAMPLES = 2000


def ratio_table(trials: pd.DataFrame, seed: int, names=("select", "imm"), level: float = 0.95) -> pd.DataFrame:
    """Each of ``names`` against the best fixed model (``FIXED``, the lowest ``pred_rms`` of
    the cell) per cell, and per motion over its cells (``horizon`` and ``images`` empty):
    ``ratio`` = its RMS |pred - true| / that model's over the looks where both predicted,
    and per motion sqrt(mean over the cells of the squared ratios) (every error in units of
    its cell's best fixed RMS, so that a 9 s cell does not drown a 3 s one).  ``ratio_low``,
    ``ratio_high``: the ``level`` interval of a paired bootstrap over the looks (the same
    looks drawn for both, each cell drawn on its own; ``RESAMPLES`` draws from ``seed``):
    a cell's ratio can be decided by its one or two bent looks.  Per cell, its worst look:
    ``worst_trial`` (the largest excess of its squared miss over the model's),
    ``worst_share`` (that look's part of the cell's summed excess: above 1 when the other
    looks together miss by less than the model's) and ``worst_correction`` (a hold
    correction began during it, ``look_correction``)."""
    t = trials.assign(miss=np.hypot(trials.pred_x - trials.true_x, trials.pred_y - trials.true_y))
    rng = np.random.default_rng(derive_seed(seed, "ratio-table"))
    lines, draws = [], {}
    for (motion, T, images), g in t.groupby(["motion_name", "horizon", "images"], sort=False):
        p = g.pivot_table(index="trial", columns="estimator", values="miss", aggfunc="first")
        held = g.groupby("trial").look_correction.first() if "look_correction" in g else None
        best = min((f for f in FIXED if f in p), key=lambda f: float(np.sqrt(np.nanmean(p[f] ** 2))))
        for name in (n for n in names if n in p):
            both = p[[name, best]].dropna() ** 2
            pair = both.to_numpy()
            if not len(pair):
                continue
            idx = rng.integers(len(pair), size=(RESAMPLES, len(pair)))
            boot = pair[idx].mean(axis=1)
            r2, r2_boot = pair[:, 0].mean() / pair[:, 1].mean(), boot[:, 0] / boot[:, 1]
            draws.setdefault((name, motion), []).append((r2, r2_boot, len(pair)))
            excess = both[name] - both[best]
            k = excess.idxmax()
            worst = {"worst_trial": int(k), "worst_share": float(excess[k] / excess.sum()) if excess.sum() > 0
                     else math.nan, "worst_correction": bool(held[k]) if held is not None else math.nan}
            lines.append(_ratio_line(name, motion, T, int(images), best, len(pair), 1, r2, r2_boot, level) | worst)
    for (name, motion), cells in draws.items():
        r2 = float(np.mean([c[0] for c in cells]))
        r2_boot = np.mean([c[1] for c in cells], axis=0)
        looks = sum(c[2] for c in cells)
        lines.append(_ratio_line(name, motion, math.nan, 0, "each cell's", looks, len(cells), r2, r2_boot, level))
    return pd.DataFrame(lines)


def _ratio_line(name, motion, T, images, best, looks, cells, r2, r2_boot, level) -> dict:
    lo, hi = np.quantile(np.sqrt(r2_boot), [(1 - level) / 2, (1 + level) / 2])
    return {"predictor": name, "motion": motion, "horizon": T, "images": images, "best_fixed": best,
            "looks": looks, "cells": cells, "ratio": math.sqrt(r2), "ratio_low": float(lo), "ratio_high": float(hi)}


class CompareEstimators(Experiment):
    name = "compare-estimators"
    title = "Beyond the thesis: predictors compared (full-frame px, |error| per trial)"
    help = ("Every predictor on the Table 4.2 trial: estimator x motion x horizon, with the thesis's three images "
            "and a 2 s look, beside the bound of what a predictor can do under the look's measured noise "
            "(estimators.csv).")
    settings_class = CompareSettings
    settings_name = "compare-estimators"
    calibration = True
    count = "trials"
    count_help = ("Trials per cell that move the arm (default 32); the predictions are scored on prediction_factor "
                  "(4) times as many looks.")
    quick = {"trials": 1, "prediction_factor": 1}  # a quick trial is the reference's trial of its index
    plots = ("estimators.png",)
    inputs = (Input("--static", "static-imaging", ("summary.csv",),
                    "Folder of a `p5 static-imaging` run (Table 4.1's sigma, for the white-noise bound beside)."),
              Input("--look-noise", "look-noise", ("covariance.csv",),
                    "Folder of a `p5 look-noise` run (the noise inside each look: the bound's, the selector's and "
                    "the IMM's)."))
    units = ("full-frame px; err = |object centre minus laser spot| in the final snap, over the trials it measured; "
             "pred = |predicted minus true px| (the calibrated pixel of the object's true place at T), over every "
             "look with a prediction (the moving trials' and the looks alone, pred_trials); bound_pred: the best model family's generalised least-squares RMS under the "
             "look's measured noise (p5 look-noise's moments, bound_looks of them; bound_pred_own: from the cell's "
             "own looks); bound: the final error's kriging bound from the cell's own looks and truth trials (the "
             "arm's and the final snap's own error, less what the look shares of it); efficiency = RMS / bound with "
             "its 95% interval (NaN where a final snap lost the disk: that RMS leaves the largest errors out); "
             "bound_white: the Cramer-Rao bound for white noise of Table 4.1's sigma, the bound used before the "
             "look's noise was measured")
    why_label = "Why it matters"

    def default_settings(self, path=None, spec=None):
        return replace(super().default_settings(path, spec), look=intercept_look(spec))

    def check(self, ctx: Context) -> None:
        """The look-noise run holds every look of these settings (else a usage error naming them)."""
        cov = pd.read_csv(ctx.input("look-noise") / "covariance.csv")
        for images, interval in ctx.settings.looks:
            try:
                noise_matrices(cov, int(images), float(interval), "fractional")
            except KeyError as exc:
                raise UsageError(f"{ctx.input('look-noise')}: {exc.args[0]}; run p5 look-noise with these looks",
                                 "--look-noise") from None

    def tasks(self, ctx: Context):
        """One task per look (images, interval) x motion x horizon x trial, carrying every
        estimator that takes that look (the thesis's only the three images): the look is
        simulated and rendered once and each estimator's trial branches from it; the
        selector and the IMM are given the look's measured noise (fractional centres).
        Trials past the first ``trials`` (``CompareSettings.indices``) are looks alone: each
        estimator predicts from the look and the arm stays at home."""
        s = ctx.settings
        cov = pd.read_csv(ctx.input("look-noise") / "covariance.csv")
        tasks = []
        for images, interval in s.looks:
            ests = tuple(e for e in s.estimators if not (e.startswith("thesis") and int(images) != 3))
            if not ests:
                continue
            noise = tuple(tuple(map(tuple, S.tolist()))
                          for S in noise_matrices(cov, int(images), float(interval), "fractional"))
            look = look_of(s.look, ctx.spec, images, interval, estimator=ests[0], noise_px2=noise)
            tasks += [BranchTask(t, ests, move=t.trial < s.trials)
                      for t in look_tasks(ctx.spec, ctx.calibration, look, ctx.seed, s.motions, s.horizons_s, s.indices)]
        return tasks

    trial = staticmethod(branch_trial)

    def summarise(self, ctx, records):
        s = ctx.settings
        sigma = measurement_sigma_px(pd.read_csv(ctx.input("static-imaging") / "summary.csv"),
                                     int(ctx.spec.camera.zoom))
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
        table = estimator_table(trials, ctx.spec, sigma, ctx.settings.look.gross_px,
                                pd.read_csv(ctx.input("look-noise") / "covariance.csv"))
        summary = table.assign(row=[f"{r.estimator} {r.motion} T={r.horizon:g} n={r.images}"
                                    for r in table.itertuples()])
        return Outcome(trials.drop(columns=["motion_name"]), summary, float(trials.sim_s.sum()),
                       files={"estimators.csv": table, "ratios.csv": ratio_table(trials, ctx.seed)},
                       manifest={"measurement_sigma_px": sigma})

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
                for est, h in g[g.estimator != ORACLE].groupby("estimator", sort=False):
                    ax.semilogy(h.horizon, h.pred_rms, marker="o", label=est)
                b = g[g.centres == "fractional"].groupby("horizon").bound_pred.first()
                ax.semilogy(b.index, b.values, "k--", label="bound (the look's measured noise)")
                ax.set(title=f"{motion}, {lk.images} images over {lk.look_s:.2f} s", xlabel="T (s)",
                       ylabel="RMS |predicted - true| (full-frame px)")
                ax.legend(fontsize=7)
        save(fig, out / "estimators.png")


EXPERIMENT = CompareEstimators()
