"""The fixed training set the selector's level and the IMM's settings were chosen on
(intercept.toml): synthetic lines and circles of the plant's own speeds, radius and rate,
each look's errors drawn from a look-noise run's measured errors of moving looks
(``p5 look-noise``; gross images and all, as trials meet them), a fixed seed; the
predictors told the moments of the looks without a gross image and gated as
compare-estimators runs them.  Prints, per look, horizon and motion, the RMS prediction error of the fixed
models, the selector and the IMM, beside the best fixed model; with ``--grid``, the IMM's
ratio to it at each setting of its grid (3- and 8-image looks) or the selector's at each
threshold (8-image looks).  compare-estimators' trials, never seen here, are the judge.
1000 looks a motion by default: a bent look is rare, and at 200 (``--looks 200``, the set
the committed settings were chosen on) the ratios moved by up to 0.1 between draws.

    .venv/bin/python scripts/tune_predictors.py [LOOK_NOISE_DIR] [--moments DIR] [--looks N] [--seed S]
        [--grid imm|select|both] [--jobs J]

A larger pool of errors than the reference's 288 looks of a kind: a look-noise run of its
own seed (``p5 look-noise --trials 960 --seed 7 --out POOL``), told the reference's moments
(``scripts/tune_predictors.py POOL --moments results/look-noise --looks 3000``).
"""

from __future__ import annotations

import argparse
import itertools
import math
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd

from p5cli.estimation.predictors import CIRCLE_MISFIT, make_predictor
from p5cli.plant import load_spec
from p5cli.protocols.intercept import imm_settings, LookSettings
from p5cli.protocols.look_noise import covariance_table, look_errors, noise_matrices
from p5cli.settings import load_settings

MOTIONS = ("linear-x", "linear-y", "circular")


def track(motion: str, t, v: float, r: float, w: float, phase: float, sign: float) -> np.ndarray:
    """Full-frame px of a line through 0 at ``v`` px/s or a circle of radius ``r``, rate ``w``."""
    t = np.asarray(t, dtype=float)
    if motion == "linear-x":
        return np.column_stack([sign * v * t, 0 * t])
    if motion == "linear-y":
        return np.column_stack([0 * t, sign * v * t])
    return np.column_stack([r * np.cos(phase + w * t), r * np.sin(phase + w * t)])


def evaluate(trials: pd.DataFrame, cov: pd.DataFrame, images: int, horizons, names, looks: int, seed: int = 0,
             **kwargs) -> dict:
    """RMS |predicted - true| per horizon, motion and predictor over ``looks`` synthetic
    looks (one fit of each look serves every horizon): {T: {motion: {name: px}}}, and under
    "misfit" {motion: (the worst circle chi-square over its misfit limit, the looks whose
    circle the selector's misfit test refused, {T: (the refused looks' RMS miss of the
    selector, of the circle fit)})}: what the refusals cost or saved, where "circle" is
    among ``names``."""
    spec = load_spec()
    v = spec.targets.linear_speed_px_s
    r = spec.targets.circle_radius_cm * spec.camera.px_per_cm_full
    w = 2 * math.pi * spec.targets.circle_rpm / 60
    ex, ey = look_errors(trials, images, 0.25, "fractional")
    g = trials[trials.images == images]
    first = g[(g.motion == g.motion.iloc[0]) & (g.burst == g.burst.min())]
    t = first.sort_values("image").t_s.to_numpy()
    S = noise_matrices(cov, images, 0.25, "fractional")
    rng = np.random.default_rng(seed)
    out = {T: {} for T in horizons}
    out["misfit"] = {}
    for motion in MOTIONS:
        sq = {T: {n: [] for n in names} for T in horizons}
        worst, refused, refusals = 0.0, 0, {T: [] for T in horizons}
        for _ in range(looks):
            b, phase, sign = rng.integers(len(ex)), rng.uniform(0, 2 * math.pi), rng.choice([-1.0, 1.0])
            z = track(motion, t, v, r, w, phase, sign) + np.column_stack([ex[b], ey[b]])
            truth = dict(zip(horizons, track(motion, horizons, v, r, w, phase, sign)))
            refusal = False
            for n in names:
                fitted = make_predictor(n, 0.9, 0.25, noise=S, **kwargs).fit(t, z)
                if n == "select":
                    sel = getattr(fitted, "inner", fitted)  # the Selector behind its gate
                    if not math.isnan(sel.circle_chi2):
                        worst = max(worst, sel.circle_chi2 / sel.misfit_limit)
                    refusal = sel.choice == CIRCLE_MISFIT
                    refused += refusal
                for T in horizons:
                    xy, _ = fitted.predict(T)
                    sq[T][n].append(float(np.sum((xy - truth[T]) ** 2)))
            if refusal and "circle" in names:
                for T in horizons:
                    refusals[T].append((sq[T]["select"][-1], sq[T]["circle"][-1]))
        for T in horizons:
            out[T][motion] = {n: math.sqrt(np.mean(e)) for n, e in sq[T].items()}
        cost = {T: tuple(math.sqrt(np.mean(c)) for c in zip(*refusals[T])) for T in horizons if refusals[T]}
        out["misfit"][motion] = (worst, refused, cost)
    return out


#: The IMM settings the grid ranges over, each judged by its worst ratio to the best fixed
#: model over the motions at 3 and 8 images, T = 3 and 9 s: the manoeuvre's acceleration,
#: the line's and the turn's priors (the manoeuvre's the rest), the line's and the turn's
#: acceleration, the turn rate's prior.
GRID = {"manoeuvre_std": (5.0, 10.0, 20.0), "start": ((0.8, 0.1), (0.85, 0.05), (0.88, 0.02)), "accel_std": (0.5, 1.0),
        "turn_prior_std": (0.1, 0.15)}
#: The selector's likelihood-ratio thresholds the sweep ranges over.
RATIOS = (6.0, 10.0, 14.0, 20.0, 25.0, 30.0, 40.0, 50.0)


#: The training set's looks (3 and 8 images) and horizons, s.
CELLS = ((3, (3.0, 9.0)), (8, (3.0, 9.0)))


def _ratios(job) -> list[float]:
    """One setting's ratios to the best fixed model, cell by cell (a worker's job)."""
    name, kwargs, trials, cov, looks, seed, gate, fixed = job
    out = []
    for images, horizons in CELLS if name == "imm" else CELLS[1:]:
        d = evaluate(trials, cov, images, horizons, [name], looks, seed, gate=gate, **kwargs)
        out += [d[T][m][name] / fixed[(images, T)][m] for T in horizons for m in MOTIONS]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default="results/look-noise", help="a p5 look-noise run")
    ap.add_argument("--moments", help="the look-noise run whose moments the predictors are told (default: the "
                    "folder's own; compare-estimators tells them the reference's, results/look-noise)")
    ap.add_argument("--looks", type=int, default=1000, help="synthetic looks per motion (default 1000)")
    ap.add_argument("--seed", type=int, default=5, help="the training set's seed (default 5)")
    ap.add_argument("--grid", choices=("imm", "select", "both"), help="also the IMM's grid of settings, the "
                    "selector's thresholds, or both")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="processes for the grid (default: the "
                    "machine's cores)")
    args = ap.parse_args()
    trials = pd.read_csv(Path(args.folder) / "trials.csv")
    told = pd.read_csv(Path(args.moments) / "trials.csv") if args.moments else trials
    shapes = told[["images", "interval_s"]].drop_duplicates().itertuples(index=False)
    look = load_settings(LookSettings, "intercept")
    cov = covariance_table(told, [(int(i), float(dt)) for i, dt in shapes], look.gross_px)
    imm = imm_settings(look)
    fixed = {}
    for images, horizons in CELLS:
        names = ["cv", "ca", "circle", "imm"] + (["select"] if images >= 5 else [])
        res = evaluate(trials, cov, images, horizons, names, args.looks, args.seed, select=look.select_ratio,
                       gate=look.gate_chi2, imm=imm)
        for T in horizons:
            fixed[(images, T)] = {m: min(d[n] for n in ("cv", "ca", "circle")) for m, d in res[T].items()}
            for motion, d in res[T].items():
                best = fixed[(images, T)][motion]
                print(f"{images} images T={T:g} {motion:<9} " + " ".join(f"{n} {d[n]:6.1f}" for n in names)
                      + f"  (imm / best fixed {d['imm'] / best:.2f}"
                      + (f", select / best fixed {d['select'] / best:.2f})" if "select" in d else ")"), flush=True)
        if "select" in names:
            print(f"{images} images, the selector's circle test: " + "; ".join(
                f"{m} worst misfit / limit {w:.2f}, refused {k}" + "".join(
                    f" (T={T:g}: RMS miss there {a:.0f}, the circle fit's {b:.0f})" for T, (a, b) in c.items())
                for m, (w, k, c) in res["misfit"].items()), flush=True)
    if not args.grid:
        return
    settings = []
    for values in itertools.product(*GRID.values()) if args.grid in ("imm", "both") else ():
        setting = dict(zip(GRID, values))
        start_cv, start_turn = setting.pop("start")
        setting.update(start_cv=start_cv, start_turn=start_turn)
        settings.append(("imm", {"imm": dict(imm, **setting)}, " ".join(f"{k} {v:g}" for k, v in setting.items())))
    for ratio in RATIOS if args.grid in ("select", "both") else ():
        settings.append(("select", {"select": ratio}, f"ratio {ratio:g}"))
    jobs = [(name, kwargs, trials, cov, args.looks, args.seed, look.gate_chi2, fixed) for name, kwargs, _ in settings]
    print("/ best fixed at 3 (imm only) then 8 images, each T = 3 then 9 s, each: " + ", ".join(MOTIONS))
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for (name, _, label), r in zip(settings, pool.map(_ratios, jobs)):
            print(f"{name} {label}: worst {max(r):.2f} (" + " ".join(f"{v:.2f}" for v in r) + ")", flush=True)


if __name__ == "__main__":
    main()
