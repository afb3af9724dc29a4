"""Diagnostic: Table 4.1's scatter and the still disk's burst events from the slow held-pose
processes alone: the tachometer's offset, the mount's vibration and the vidicon's impulses
off, the encoders' wander and the mount's drift over a grid of their standard deviations.

Each point runs Table 4.1's position 1, runs A and B, ``--measurements`` measurements at
``--interval`` s (the thesis's length: the identified interval), then 20 bursts a run, on
``--seeds`` seeds, and prints the cross-hairs sigmas (the thesis's 0.936 / 0.580) and the
share of bursts with an INTEGER event per axis (the thesis's Table 4.2 implies about 1%).
Whether any slow process alone reaches Table 4.1's scatter, and at what events.

    .venv/bin/python scripts/slow_scatter.py [--plant NAME|FILE] [--seeds 2] [--measurements 1000] [--interval 0.4748]
"""

from __future__ import annotations

import argparse
import itertools
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from p5cli.plant import load_spec
from p5cli.protocols.static_imaging import StaticTask, static_run, thesis_position_px

WANDER_RAD = (0.0005, 0.001, 0.002)
DRIFT_RAD = (0.0, 0.001, 0.002)


def point(args) -> tuple:
    plant, wander, drift, seed, n, interval = args
    spec = load_spec(plant).with_overrides({
        "disturbance": {"tach_bias_std_rad_s": 0.0, "vibration_accel_std_rad_s2": 0.0, "hold_wander_std_rad": wander,
                        "mount_drift_std_rad": drift},
        "camera": {"impulse_prob": 0.0}})
    sx, sy, ev = [], [], []
    for run in "AB":
        task = StaticTask(spec, "1" + run, 1, run, 1000 * seed + ord(run), thesis_position_px(1), n, interval, 2.0,
                          False, ("crosshairs",), bursts=20, burst_interval_s=0.25)
        r = static_run(task)
        sx.append(np.nanstd([m["x"] for m in r["rows"]], ddof=1))
        sy.append(np.nanstd([m["y"] for m in r["rows"]], ddof=1))
        ev += [(b["d2i_x"] != 0, b["d2i_y"] != 0) for b in r["bursts"]]
    ev = np.array(ev)
    return wander, drift, np.mean(sx), np.mean(sy), ev[:, 0].mean(), ev[:, 1].mean()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", default=None, help="a plant NAME or FILE (default: the identified plant)")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--measurements", type=int, default=1000)
    ap.add_argument("--interval", type=float, default=0.4748, help="s between measurements")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    grid = [(args.plant, w, d, s, args.measurements, args.interval)
            for w, d, s in itertools.product(WANDER_RAD, DRIFT_RAD, range(args.seeds))]
    with ProcessPoolExecutor(args.workers) as ex:
        res = list(ex.map(point, grid))
    print(f"wander mrad  drift mrad  std_x  std_y  events x  events y   (means over {args.seeds} seeds, "
          f"{40 * args.seeds} bursts)")
    for w, d in itertools.product(WANDER_RAD, DRIFT_RAD):
        m = np.array([r[2:] for r in res if r[0] == w and r[1] == d]).mean(axis=0)
        print(f"{w * 1e3:10.1f} {d * 1e3:11.1f} {m[0]:6.3f} {m[1]:6.3f} {m[2]:9.3f} {m[3]:9.3f}")


if __name__ == "__main__":
    main()
