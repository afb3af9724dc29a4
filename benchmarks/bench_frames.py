"""Frame benchmark: what each centre and blob finder costs on a frame of any content.

Run with `make bench` (or `python benchmarks/bench_frames.py`).  For every finder it times
a clean frame (the thesis's disk, and the laser spot for the all-objects finders) and
adversarial frames (checkerboards of period 1 and 2, full white, dense and sparse noise,
1-pixel stripes), each the best of several repeats, and prints the worst frame's cost
against the clean frame's with the frame that cost it.  A frame a finder refuses
(UnusableFrame) is timed to the refusal.  A benchmark prints figures; it asserts nothing.
"""

from __future__ import annotations

import time

import numpy as np

from p5cli.servo.tracker import FeatureTracker
from p5cli.vision import centres, crosshairs_centre, find_blob
from p5cli.vision.centres import METHODS, UnusableFrame

H, W = 240, 256
REPEATS = 5


def frames() -> dict[str, np.ndarray]:
    r, c = np.mgrid[0:H, 0:W]
    rng = np.random.default_rng(0)
    disk = (r - 120.3) ** 2 + (c - 128.6) ** 2 < 14.0 ** 2   # the 1.5 in disk at the home height, zoomed px
    spot = (r - 60.0) ** 2 + (c - 200.0) ** 2 < 2.5 ** 2     # the laser spot
    return {
        "clean": disk | spot,
        "checker-1": (r + c) % 2 == 0,
        "checker-2": ((r // 2) + (c // 2)) % 2 == 0,
        "full": np.ones((H, W), bool),
        "noise-50%": rng.random((H, W)) < 0.5,
        "noise-10%": rng.random((H, W)) < 0.1,
        "noise-90%": rng.random((H, W)) < 0.9,
        "disk+noise-3%": disk ^ (rng.random((H, W)) < 0.03),
        "rows-1": r % 2 == 0,
        "cols-1": c % 2 == 0,
    }


def _track(img: np.ndarray) -> None:
    grey = np.where(img, 230, 15).astype(np.uint8)
    tr = FeatureTracker(half=3, search=10)
    tr.select(grey, (0, H, 0, W), 6)
    tr.update(np.roll(grey, (2, -3), axis=(0, 1)))


def finders() -> dict[str, callable]:
    out = {"crosshairs_centre": lambda im: crosshairs_centre(im),
           "crosshairs_centre integer": lambda im: crosshairs_centre(im, integer=True)}
    for m in METHODS:
        out[f"centres {m}"] = lambda im, m=m: centres(im, method=m)
        if m != "crosshairs":
            out[f"centres {m} first"] = lambda im, m=m: centres(im, method=m, first=True)
    out["find_blob"] = lambda im: find_blob(im, 20)
    out["FeatureTracker select+update"] = _track
    return out


def cost_ms(fn, img) -> tuple[float, bool]:
    """Best of REPEATS wall ms, and whether the finder refused the frame."""
    best, refused = float("inf"), False
    for _ in range(REPEATS):
        t = time.perf_counter()
        try:
            fn(img)
        except UnusableFrame:
            refused = True
        best = min(best, time.perf_counter() - t)
    return 1e3 * best, refused


def main() -> None:
    imgs = frames()
    print(f"{'finder':34s} {'clean ms':>9s} {'worst ms':>9s} {'worst/clean':>11s}  worst frame")
    ratios = []
    for name, fn in finders().items():
        clean, _ = cost_ms(fn, imgs["clean"])
        worst = max(((cost_ms(fn, im), k) for k, im in imgs.items() if k != "clean"), key=lambda v: v[0][0])
        (ms, refused), frame = worst
        ratios.append(ms / clean)
        print(f"{name:34s} {clean:9.3f} {ms:9.3f} {ms / clean:11.1f}  {frame}{' (refused)' if refused else ''}")
    print(f"largest worst/clean ratio over the finders: {max(ratios):.1f}")


if __name__ == "__main__":
    main()
