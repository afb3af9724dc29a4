"""Diagnostic: how often the thesis estimator's second difference ERR = x3 - 2 x2 + x1 is
non-zero on a moving disk seen from the held home pose, with the plant's held-pose
disturbances on, all off, one at a time, without the vidicon's impulse noise, with another
hold mode (controller.hold) and the other gears' model (play.model).

The estimator multiplies ERR by T/dT (12 at T = 3 s, 36 at T = 9 s), so any ERR != 0 on
the inactive axis puts tens of pixels of error there (docs/experiments.md, Table 4.2).

A rate, not one phase: each track starts at a random point (uniform over 4 x 4 cm of the
table, so over every sub-pixel phase of the INTEGER centres) with its own seed, and each
fraction comes with its Wilson 95% interval over the image triples (a track's triples
overlap, so the interval is somewhat narrower than the truth).

    .venv/bin/python scripts/second_difference.py [--tracks 120] [--frames 15] [--plant NAME|FILE] [--all-cases]
"""

from __future__ import annotations

import argparse

import numpy as np

from p5cli.plant import Plant, load_spec
from p5cli.plant.targets import thesis_linear
from p5cli.protocols.grasp import wilson
from p5cli.vision import crosshairs_centre, zoomed_to_centred

DISTURBANCES = ("tach_bias_std_rad_s", "mount_drift_std_rad", "vibration_accel_std_rad_s2", "hold_wander_std_rad")


def nonzero_fraction(spec, axis: str, tracks: int, frames: int, seed: int = 0) -> dict:
    """Fractions of image triples with ERR != 0 on the inactive and the active axis
    (listing: centres truncated), with their Wilson intervals and the triple count."""
    rng = np.random.default_rng([seed, ord(axis)])
    d2 = []
    for s in range(tracks):
        x0 = (82.0 if axis == "x" else 86.0) + rng.uniform(0.0, 4.0)
        start = (x0, -8.0 + rng.uniform(0.0, 4.0))
        with Plant(seed=int(rng.integers(2 ** 31)), spec=spec) as p:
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
    out = {"triples": len(d2)}
    for name, col in (("inactive", 1 - active), ("active", active)):
        k = int((d2[:, col] != 0).sum())
        out[name] = k / len(d2)
        out[name + "_ci"] = wilson(k, len(d2))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", type=int, default=120, help="random tracks per motion and case")
    ap.add_argument("--frames", type=int, default=15, help="images per track, 0.25 s apart")
    ap.add_argument("--plant", default=None,
                    help="a plant NAME (identified, documented) or FILE (default: the identified plant, as every command)")
    ap.add_argument("--all-cases", action="store_true",
                    help="also each disturbance alone, all off, the other hold mode and gears' model")
    args = ap.parse_args()
    spec = load_spec(args.plant)
    off = {k: 0.0 for k in DISTURBANCES}
    cases = [(f"plant as {args.plant or 'identified'}", spec)]
    if not args.all_cases:
        return _print(cases, args)
    cases.append(("all held-pose disturbances off", spec.with_overrides({"disturbance": off})))
    for k in DISTURBANCES:
        cases.append((f"only {k}", spec.with_overrides({"disturbance": {**off, k: getattr(spec.disturbance, k)}})))
    cases.append(("camera.impulse_prob = 0 (clean frames)", spec.with_overrides({"camera": {"impulse_prob": 0.0}})))
    cases.append(("disturbances off, impulses off, read noise 2", spec.with_overrides(
        {"disturbance": off, "camera": {"impulse_prob": 0.0, "read_noise_grey": 2.0}})))  # binary frames: geometry
    other = "deadband" if spec.controller.hold != "deadband" else "tolerance"
    cases.append((f"controller.hold = {other}", spec.with_overrides({"controller": {"hold": other}})))
    model = "rigid" if spec.play.model == "gear" else "gear"
    cases.append((f"play.model = {model}", spec.with_overrides({"play": {"model": model}})))
    _print(cases, args)


def _print(cases, args) -> None:
    print(f"{'case':<42} {'motion':<9} {'triples':>7} {'inactive ERR!=0 (95%)':>24} {'active ERR!=0 (95%)':>22}")
    for name, sp in cases:
        for axis in ("x", "y"):
            f = nonzero_fraction(sp, axis, args.tracks, args.frames)
            ina = f"{f['inactive']:.3f} ({f['inactive_ci'][0]:.3f}-{f['inactive_ci'][1]:.3f})"
            act = f"{f['active']:.3f} ({f['active_ci'][0]:.3f}-{f['active_ci'][1]:.3f})"
            print(f"{name:<42} {'linear ' + axis:<9} {f['triples']:7d} {ina:>24} {act:>22}", flush=True)


if __name__ == "__main__":
    main()
