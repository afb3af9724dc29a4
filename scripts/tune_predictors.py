"""The fixed training set the selector's level and the IMM's settings were chosen on
(intercept.toml): synthetic lines and circles of the plant's own speeds, radius and rate,
each look's errors drawn from a look-noise run's measured errors of moving looks
(``p5 look-noise``; gross images and all, as trials meet them), a fixed seed; the
predictors told the moments of the looks without a gross image and gated as
compare-estimators runs them.  Prints, per look, horizon and motion, the RMS prediction error of the fixed
models, the selector and the IMM, beside the best fixed model; with ``--grid``, the IMM's
ratio to it at each setting of its grid (3- and 8-image looks) or the selector's at each
threshold (8-image looks).  compare-estimators' trials, never seen here, are the judge.

    .venv/bin/python scripts/tune_predictors.py [LOOK_NOISE_DIR] [--looks N] [--seed S] [--grid imm|select|both]
"""

from __future__ import annotations

import argparse
import itertools
import math
from pathlib import Path

import numpy as np
import pandas as pd

from p5cli.estimation.predictors import make_predictor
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


def evaluate(trials: pd.DataFrame, cov: pd.DataFrame, images: int, T: float, names, looks: int, seed: int = 0,
             **kwargs) -> dict:
    """RMS |predicted - true| per motion and predictor over ``looks`` synthetic looks."""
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
    out = {}
    for motion in MOTIONS:
        sq = {n: [] for n in names}
        for _ in range(looks):
            b, phase, sign = rng.integers(len(ex)), rng.uniform(0, 2 * math.pi), rng.choice([-1.0, 1.0])
            z = track(motion, t, v, r, w, phase, sign) + np.column_stack([ex[b], ey[b]])
            truth = track(motion, [T], v, r, w, phase, sign)[0]
            for n in names:
                xy, _ = make_predictor(n, 0.9, 0.25, noise=S, **kwargs).fit(t, z).predict(T)
                sq[n].append(float(np.sum((xy - truth) ** 2)))
        out[motion] = {n: math.sqrt(np.mean(v)) for n, v in sq.items()}
    return out


#: The IMM settings the grid ranges over, each judged by its worst ratio to the best fixed
#: model over the motions at 3 and 8 images, T = 3 and 9 s: the manoeuvre's acceleration,
#: the line's and the turn's priors (the manoeuvre's the rest), the line's and the turn's
#: acceleration, the turn rate's prior.
GRID = {"manoeuvre_std": (5.0, 10.0, 20.0), "start": ((0.8, 0.1), (0.85, 0.05), (0.88, 0.02)), "accel_std": (0.5, 1.0),
        "turn_prior_std": (0.1, 0.15)}
#: The selector's likelihood-ratio thresholds the sweep ranges over.
RATIOS = (6.0, 10.0, 14.0, 20.0, 25.0, 30.0, 40.0, 50.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", nargs="?", default="results/look-noise", help="a p5 look-noise run")
    ap.add_argument("--looks", type=int, default=200, help="synthetic looks per motion (default 200)")
    ap.add_argument("--seed", type=int, default=5, help="the training set's seed (default 5)")
    ap.add_argument("--grid", choices=("imm", "select", "both"), help="also the IMM's grid of settings, the "
                    "selector's thresholds, or both")
    args = ap.parse_args()
    trials = pd.read_csv(Path(args.folder) / "trials.csv")
    shapes = trials[["images", "interval_s"]].drop_duplicates().itertuples(index=False)
    look = load_settings(LookSettings, "intercept")
    cov = covariance_table(trials, [(int(i), float(dt)) for i, dt in shapes], look.gross_px)
    imm = imm_settings(look)
    fixed = {}
    for images, T in ((3, 3.0), (3, 9.0), (8, 3.0), (8, 9.0)):
        names = ["cv", "ca", "circle", "imm"] + (["select"] if images >= 5 else [])
        res = evaluate(trials, cov, images, T, names, args.looks, args.seed, select=look.select_ratio,
                       gate=look.gate_chi2, imm=imm)
        fixed[(images, T)] = {m: min(d[n] for n in ("cv", "ca", "circle")) for m, d in res.items()}
        for motion, d in res.items():
            best = fixed[(images, T)][motion]
            print(f"{images} images T={T:g} {motion:<9} " + " ".join(f"{n} {d[n]:6.1f}" for n in names)
                  + f"  (imm / best fixed {d['imm'] / best:.2f}"
                  + (f", select / best fixed {d['select'] / best:.2f})" if "select" in d else ")"))
    if not args.grid:
        return
    cells = [(3, 3.0), (3, 9.0), (8, 3.0), (8, 9.0)]

    def ratios(name, **kwargs) -> list[float]:
        out = []
        for images, T in cells if name == "imm" else cells[2:]:
            d = evaluate(trials, cov, images, T, [name], args.looks, args.seed, gate=look.gate_chi2, **kwargs)
            out += [d[m][name] / fixed[(images, T)][m] for m in MOTIONS]
        return out

    print("/ best fixed at 3 (imm only) then 8 images, T = 3 then 9 s, each: " + ", ".join(MOTIONS))
    for values in itertools.product(*GRID.values()) if args.grid in ("imm", "both") else ():
        setting = dict(zip(GRID, values))
        start_cv, start_turn = setting.pop("start")
        setting.update(start_cv=start_cv, start_turn=start_turn)
        r = ratios("imm", imm=dict(imm, **setting))
        print("imm " + " ".join(f"{k} {v:g}" for k, v in setting.items()) + f": worst {max(r):.2f} ("
              + " ".join(f"{v:.2f}" for v in r) + ")", flush=True)
    for ratio in RATIOS if args.grid in ("select", "both") else ():
        r = ratios("select", select=ratio)
        print(f"select ratio {ratio:g}: worst {max(r):.2f} (" + " ".join(f"{v:.2f}" for v in r) + ")", flush=True)


if __name__ == "__main__":
    main()
