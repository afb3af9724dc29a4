"""Diagnostic: the still axis's geometric floor, how often a moving disk's INTEGER centre
on the axis it does NOT move along changes within a three-image look with no noise and no
disturbance at all, only the finder's geometry (thesis pp. 27-30, routine ACENT).

Synthetic binary disks (a pixel is object when its centre is inside the circle: what a
noiseless render thresholded at mid-grey gives) move by ``step`` zoomed px an image along
x or y; each look starts at a random sub-pixel phase (uniform over 20 x 20 px), so the
rate is over every phase, never one.  Printed per reading of the finder, radius and step:
the share of looks whose still-axis centre changes at all, and the share whose second
difference x3 - 2 x2 + x1 is non-zero (what the thesis's estimator multiplies by T/dT),
each with its Wilson 95% interval.

The readings (every one the thesis's text or listing admits):
- ``text``: the digest of the text, and the package's ``crosshairs_centre``: vertical
  chords at x_c +- L/4 give y, then horizontal chords at y_c +- V/4 give x;
- ``listing``: routine ACENT as the scanned listing reads: horizontal chords first at rows
  y_c -+ COUNTY/4 (integer division) over x_c +- L, each chord's centre LAST - COUNT/2, x_c
  the integer third of the three; then vertical chords at columns x_c -+ L/4 for y;
- ``no ACENT``: the first chord's midpoint and the vertical chord through it alone.

The radii: the pinhole's 10.65 zoomed px of the 1-inch disk at the identified scale, and
radii drawn uniformly over 5-20 zoomed px (the thesis's bounds: a disk the chord test
does not reject, inside the corner positions of Table 4.1).  The steps: the identified
line's speed over the nominal 0.25 s (4.33 zoomed px) and over the field-synchronised
17/60 s (4.91).

    .venv/bin/python scripts/finder_floor.py [--looks 1000] [--seed 0]
"""

from __future__ import annotations

import argparse

import numpy as np

from p5cli.protocols.grasp import wilson
from p5cli.vision.centres import _scan, crosshairs_centre

H, W = 240, 256
_Y, _X = np.mgrid[0:H, 0:W]


def disk(cx: float, cy: float, r: float) -> np.ndarray:
    return (_X - cx) ** 2 + (_Y - cy) ** 2 <= r * r


def _count_centre(line: np.ndarray, lo: int) -> tuple[int, int]:
    """(LAST - COUNT/2, COUNT) of the object pixels of ``line`` (its first index ``lo``)."""
    idx = np.flatnonzero(line)
    return (int(idx[-1]) + lo - len(idx) // 2, len(idx)) if len(idx) else (0, 0)


def listing_centre(img: np.ndarray):
    """ACENT as the listing's OCR reads it (every variable INTEGER, divisions truncate)."""
    ys, a, b = _scan(img)
    if not len(ys):
        return None
    y0, a, b = int(ys[0]), int(a[0]), int(b[0])
    L = b - a + 1
    xc = a + L // 2  # XCENT = XLTH/2 + TEMPX
    lo = max(0, y0 - L // 2 - 15)
    yc, county = _count_centre(img[lo:y0 + L // 2 + 16, xc], lo)  # YCENT = LASTY - COUNTY/2
    if county < 2:
        return None
    xs = [xc]
    for dy in (-(county // 4), county // 4):
        lo = max(0, xc - L)
        c, n = _count_centre(img[yc + dy, lo:xc + L + 1], lo)
        xs.append(c if n >= 3 else xc)
    xc = sum(xs) // 3
    yv = [yc]
    for dx in (-(L // 4), L // 4):
        lo = max(0, yc - county)
        c, n = _count_centre(img[lo:yc + county + 1, xc + dx], lo)
        yv.append(c if n >= 3 else yc)
    return xc, sum(yv) // 3


def no_acent_centre(img: np.ndarray):
    """The first chord's midpoint and the vertical chord's through it, truncated."""
    ys, a, b = _scan(img)
    if not len(ys):
        return None
    y0, a, b = int(ys[0]), int(a[0]), int(b[0])
    xc = (a + b) // 2
    col = np.flatnonzero(img[:, xc])
    run = col[(col <= y0 + 40) & (col >= y0)]
    return xc, (int(run[0]) + int(run[-1])) // 2


READINGS = {"text": lambda img: crosshairs_centre(img, integer=True), "listing": listing_centre,
            "no ACENT": no_acent_centre}


def floor(finder, radius, step: float, axis: str, looks: int, rng) -> tuple[float, float]:
    """(share of looks whose still-axis centre changes, share with a non-zero second difference)."""
    still = 1 if axis == "x" else 0
    changed = d2 = 0
    for _ in range(looks):
        r = radius(rng)
        cx, cy = 100 + 20 * rng.random(), 100 + 20 * rng.random()
        v = []
        for k in range(3):
            c = finder(disk(cx + k * step, cy, r) if axis == "x" else disk(cx, cy + k * step, r))
            v.append(c[still])
        changed += max(v) != min(v)
        d2 += v[2] - 2 * v[1] + v[0] != 0
    return changed / looks, d2 / looks


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--looks", type=int, default=1000, help="random phases per reading, radius, step and motion")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--steps", type=float, nargs="+", default=None,
                    help="zoomed px an image (default: 4.33 and 4.91, the identified line over 0.25 s and 17/60 s)")
    ap.add_argument("--readings", nargs="+", default=list(READINGS), choices=list(READINGS))
    args = ap.parse_args()
    radii = {"10.65": lambda rng: 10.65, "U(5, 20)": lambda rng: rng.uniform(5.0, 20.0)}
    steps = ({"4.33 (0.25 s)": 4.33, "4.91 (17/60 s)": 4.91} if args.steps is None
             else {f"{s:g}": s for s in args.steps})
    print(f"{'reading':<9} {'radius':<9} {'step px':<15} {'motion':<6} {'still axis changes (95%)':<26} "
          f"{'second difference != 0 (95%)'}")
    for name in args.readings:
        finder = READINGS[name]
        for rname, radius in radii.items():
            for sname, step in steps.items():
                for axis in "xy":
                    rng = np.random.default_rng([args.seed, ord(axis)])  # the same phases for every reading
                    ch, d2 = floor(finder, radius, step, axis, args.looks, rng)
                    ci_c = wilson(round(ch * args.looks), args.looks)
                    ci_d = wilson(round(d2 * args.looks), args.looks)
                    print(f"{name:<9} {rname:<9} {sname:<15} {axis:<6} "
                          f"{ch:.3f} ({ci_c[0]:.3f}-{ci_c[1]:.3f}){'':<8} {d2:.3f} ({ci_d[0]:.3f}-{ci_d[1]:.3f})",
                          flush=True)


if __name__ == "__main__":
    main()
