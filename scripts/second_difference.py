"""Diagnostic: how often the thesis estimator's second difference ERR = x3 - 2 x2 + x1 is
non-zero on a moving disk seen from the held home pose, with the plant's held-pose
disturbances on, all off, one at a time, with the other hold mode (controller.hold) and the
other gears' model (play.model).

The estimator multiplies ERR by T/dT (12 at T = 3 s, 36 at T = 9 s), so any ERR != 0 on
the inactive axis puts tens of pixels of error there (docs/experiments.md, Table 4.2).

    .venv/bin/python scripts/second_difference.py [--tracks 6] [--frames 15]
"""

from __future__ import annotations

import argparse

import numpy as np

from p5cli.plant import Plant, load_spec
from p5cli.plant.targets import thesis_linear
from p5cli.vision import crosshairs_centre, zoomed_to_centred

DISTURBANCES = ("tach_bias_std_rad_s", "mount_drift_std_rad", "vibration_accel_std_rad_s2")


def nonzero_fraction(spec, axis: str, tracks: int, frames: int) -> tuple[float, float]:
    """(inactive, active) fraction of image triples with ERR != 0 (listing: centres truncated)."""
    d2 = []
    for s in range(tracks):
        start = (82.0 + s, -8.0 + s) if axis == "x" else (86.0 + s, -8.0 + s)
        with Plant(seed=s, spec=spec) as p:
            p.laser_on = False
            p.step(1.0)
            p.place_object(thesis_linear(spec, axis, start, 1.0, p.now))
            cs = []
            for k in range(frames):
                if k:
                    p.step(0.25)  # the protocol's snap, wait, snap
                c = crosshairs_centre(p.snap().binary, integer=True)  # the listing's INTEGER zoomed centres
                cs.append(zoomed_to_centred(np.array(c)))
        cs = np.trunc(np.array(cs))
        d2.append(cs[2:] - 2 * cs[1:-1] + cs[:-2])
    d2 = np.concatenate(d2)
    active = 0 if axis == "x" else 1
    return float((d2[:, 1 - active] != 0).mean()), float((d2[:, active] != 0).mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", type=int, default=6)
    ap.add_argument("--frames", type=int, default=15)
    args = ap.parse_args()
    spec = load_spec()
    off = {k: 0.0 for k in DISTURBANCES}
    cases = [("plant as plant.toml", spec), ("all held-pose disturbances off", spec.with_overrides({"disturbance": off}))]
    for k in DISTURBANCES:
        cases.append((f"only {k}", spec.with_overrides({"disturbance": {**off, k: spec.disturbance.get(k)}})))
    other = "continuous" if spec.controller.hold == "deadband" else "deadband"
    cases.append((f"controller.hold = {other}", spec.with_overrides({"controller": {"hold": other}})))
    model = "rigid" if spec.play.model == "gear" else "gear"
    cases.append((f"play.model = {model}", spec.with_overrides({"play": {"model": model}})))
    print(f"{'case':<42} {'motion':<9} {'inactive ERR!=0':>16} {'active ERR!=0':>14}")
    for name, sp in cases:
        for axis in ("x", "y"):
            ina, act = nonzero_fraction(sp, axis, args.tracks, args.frames)
            print(f"{name:<42} {'linear ' + axis:<9} {ina:16.2f} {act:14.2f}")


if __name__ == "__main__":
    main()
