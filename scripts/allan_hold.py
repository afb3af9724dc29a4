"""Diagnostic: the held pose's time structure, as the camera sees it.  The disk lies still
under home; the arm holds home; the centre (area centroid, zoomed px: sub-pixel, so the
pixel grid does not hide slow motion) is taken from back-to-back snaps for ``--seconds``
of sim time, for each hold mode (plant.toml [controller] hold), and its Allan deviation
is printed from one snap period (back to back, a frame: 1/30 s) to a quarter of the run
(the longest averaging time with four averages: --seconds 1200 reaches 300 s).

    .venv/bin/python scripts/allan_hold.py [--seconds 300] [--seed 0]

Tables 4.1 and 4.2 bound it together: Table 4.1's sigma is ~0.9 zoomed px over 1000
samples, while Table 4.2's inactive axis leaves almost no room for the centre to move
within a 0.57 s three-image burst (docs/plant.md).
"""

from __future__ import annotations

import argparse

import numpy as np

from p5cli.plant import Plant, Static, load_spec
from p5cli.protocols.static_imaging import _allan, measure_still


def held_centres(spec, seconds: float, seed: int) -> tuple[np.ndarray, float]:
    """(centres (N, 2) zoomed px, the mean snap period in s) of the still disk under home."""
    with Plant(seed=seed, spec=spec) as plant:
        plant.laser_on = False
        plant.place_object(Static(*spec.geometry.home_xyz_cm[:2]))
        plant.step(2.0)  # the drives' start-up transient, as Table 4.1's settle
        n = int(round(seconds * spec.camera.fps / (1 + int(spec.camera.readout_frames))))
        rows = list(measure_still(plant, n, 0.0, ("moments",)))
    xy = np.array([(r["x"], r["y"]) for r in rows], dtype=float)
    t = np.array([r["t_s"] for r in rows])
    return xy, float(np.mean(np.diff(t)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=300.0, help="sim seconds of held pose per hold mode")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    spec = load_spec()
    table = {}
    for hold in ("deadband", "continuous"):
        xy, period = held_centres(spec.with_overrides({"controller": {"hold": hold}}), args.seconds, args.seed)
        for k, axis in enumerate("xy"):
            for tau, adev in _allan(xy[:, k], period):
                table.setdefault(round(tau, 3), {})[f"{hold} {axis}"] = adev
        print(f"hold = {hold}: {len(xy)} snaps {period:.4f} s apart; sd x {xy[:, 0].std():.3f}, "
              f"y {xy[:, 1].std():.3f} zoomed px over {args.seconds:g} s")
    cols = [f"{h} {a}" for h in ("deadband", "continuous") for a in "xy"]
    print("Allan deviation of the centre, zoomed px:")
    print(f"  {'tau (s)':>9} " + " ".join(f"{c:>14}" for c in cols))
    for tau in sorted(table):
        print(f"  {tau:9.3f} " + " ".join(f"{table[tau].get(c, float('nan')):14.4f}" for c in cols))


if __name__ == "__main__":
    main()
