"""Diagnostic: what makes a still disk's INTEGER centre change inside a three-image burst
at a held pose (snap, wait 0.25 s, snap, wait, snap: the interception's look, with nothing
moving but the held arm), the plant as it is and with its parts switched off one at a
time: the held-pose disturbances, the vidicon's impulses.

Each case runs ``--plants`` plants (seeds 100, 101, ...) with the disk at Table 4.1's
positions in turn, ``--bursts`` bursts each after the drives settle (2 s), and prints the
share of bursts whose INTEGER cross-hairs centre has a non-zero second difference per axis
(what the thesis's estimator multiplies by T/dT; Table 4.2's inactive axis implies about
one in a hundred).

    .venv/bin/python scripts/still_bursts.py [--plant NAME|FILE] [--plants 6] [--bursts 30]
"""

from __future__ import annotations

import argparse

import numpy as np

from p5cli.plant import Plant, Static, load_spec
from p5cli.protocols.static_imaging import measure_bursts, object_xy_for_pixel, thesis_position_px

OFF = {"tach_bias_std_rad_s": 0.0, "mount_drift_std_rad": 0.0, "vibration_accel_std_rad_s2": 0.0,
       "hold_wander_std_rad": 0.0}


def events(spec, plants: int, bursts: int) -> np.ndarray:
    """(bursts, 2) booleans: each burst's INTEGER second difference non-zero in x, y."""
    out = []
    for s in range(plants):
        with Plant(seed=100 + s, spec=spec) as p:
            p.laser_on = False
            p.step(2.0)
            p.place_object(Static(*object_xy_for_pixel(p, thesis_position_px(1 + s % 5))))
            out += [(b["d2i_x"] != 0, b["d2i_y"] != 0) for b in measure_bursts(p, bursts, 0.25)]
    return np.array(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", default=None, help="a plant NAME or FILE (default: the identified plant)")
    ap.add_argument("--plants", type=int, default=6, help="seeded plants per case")
    ap.add_argument("--bursts", type=int, default=30, help="bursts per plant")
    args = ap.parse_args()
    base = load_spec(args.plant)
    cases = {"plant as it is": {}, "every disturbance off": {"disturbance": OFF},
             "impulses off": {"camera": {"impulse_prob": 0.0}},
             "every disturbance and the impulses off": {"disturbance": OFF, "camera": {"impulse_prob": 0.0}}}
    for k in OFF:
        cases[f"{k} off"] = {"disturbance": {k: 0.0}}
    for name, ov in cases.items():
        ev = events(base.with_overrides(ov) if ov else base, args.plants, args.bursts)
        print(f"{name:<42} bursts {len(ev):4d}  events x {ev[:, 0].mean():.3f}  y {ev[:, 1].mean():.3f}", flush=True)


if __name__ == "__main__":
    main()
