"""Is the physics step small enough?  The same seeded trials at plant.toml's dt_s and at
half of it, paired trial by trial.

    .venv/bin/python scripts/step_convergence.py [--trials N] [--workers W] [--plant FILE]

The disturbances are drawn per CAMAC tick and the camera noise per frame, so a trial of
one seed meets the same noise at either step; what differs is the integration alone.
Printed per quantity: how many pairs are equal, the median and the largest paired
difference, and the spread of the quantity over trials.  A step is small enough when the
paired differences are a small part of that spread (the trials' distribution unchanged),
though a discrete outcome (an integer centre, a frame count) may flip in a few pairs.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np
import pandas as pd

from p5cli.calibration import load_calibration
from p5cli.experiment import Context
from p5cli.plant import load_spec
from p5cli.protocols import EXPERIMENTS
from p5cli.protocols import intercept as icp
from p5cli.runner import run_tasks


def _halved(spec):
    return spec.with_overrides({"physics": {"dt_s": float(spec.physics.dt_s) / 2}})


def _intercept(spec, cal, trials: int, workers: int) -> pd.DataFrame:
    look = replace(icp.LINEAR.default_settings(), motions=("linear-y", "circular"), horizons_s=(3.0, 9.0),
                   trials=trials)
    return pd.DataFrame(run_tasks(icp.intercept_trial, icp.look_tasks(spec, cal, look, 0), workers=workers))


def _grasp(spec, trials: int, workers: int) -> pd.DataFrame:
    exp = EXPERIMENTS["grasp"]
    s = replace(exp.default_settings(), trials=trials)
    recs = run_tasks(exp.trial, exp.tasks(Context(spec, 0, s, None, {})), workers=workers)
    return pd.DataFrame([{k: v for k, v in r.items() if k != "trace"} for r in recs])


def _compare(name: str, a: pd.DataFrame, b: pd.DataFrame, keys: list[str], cols: list[str]) -> None:
    m = a.merge(b, on=keys, suffixes=("", "_half"))
    print(f"{name}: {len(m)} pairs")
    for c in cols:
        x, y = m[c].astype(float), m[f"{c}_half"].astype(float)
        d = (y - x).abs().dropna()
        print(f"  {c:<12} equal {int((d < 1e-9).sum()):4d}/{len(d):<4d} median |diff| {d.median():8.4g}  "
              f"max {d.max():8.4g}  spread (sd over trials) {x.std():8.4g}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=12, help="trials per row (intercept) and per target (grasp)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--plant", default=None, help="plant file (default: the package's plant.toml)")
    args = ap.parse_args()
    spec = load_spec(args.plant)
    cal = load_calibration(None)
    print(f"dt_s = {spec.physics.dt_s:.6g} s against {spec.physics.dt_s / 2:.6g} s")
    a, b = (_intercept(s, cal, args.trials, args.workers) for s in (spec, _halved(spec)))
    _compare("Table 4.2 trials (linear y, circular; T = 3, 9 s)", a, b, ["row", "trial"],
             ["err_x", "err_y", "move_s"])
    a, b = (_grasp(s, args.trials, args.workers) for s in (spec, _halved(spec)))
    _compare("grasp attempts", a, b, ["target", "trial"], ["time_s", "frames"])
    print("  grasped:", int((a.status == "ok").sum()), "of", len(a), "at dt_s;", int((b.status == "ok").sum()),
          "at dt_s / 2")


if __name__ == "__main__":
    main()
