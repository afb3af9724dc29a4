"""Centre finding on the binary zoomed image (thesis ch. II pp. 24-30, ch. V Fig 5.1).

Coordinates: x = column, y = row, zoomed pixels, origin at the top-left pixel's centre
(Table 4.1's convention).  A binary image is any 2-D array whose non-zero pixels are
object.

- ``crosshairs_centre``: the thesis's method.  Scan every 5th line for a first object
  pixel; walk the horizontal chord (chords under 4 px are noise: the scan goes on; a
  chord bridges a single-pixel hole, the mark of impulse noise inside an object); walk
  the vertical chord through its midpoint; routine ACENT refines with two more vertical
  chords at x_c +- L/4 and two horizontal chords at y_c +- V/4 (chords under 3 px are
  skipped) and averages.
- ``turtle``: the boundary follower the thesis tried and dropped (left on object, right
  on background; centroid of the deduplicated boundary pixels).
- ``filtered-turtle``: Fig 5.1's 3 x 3 averaging of the 0/250 image and re-threshold at
  80 first, then the turtle.
- ``moments``: the area centroid (scipy.ndimage), the modern baseline.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

SCAN_STEP = 5          # every 5th line (p. 27)
MIN_CHORD = 4          # a first chord shorter than this is noise (p. 28)
MIN_ACENT_CHORD = 3    # ACENT skips refinement chords shorter than this (listing)
CHORD_GAP = 1          # a chord walks across one background pixel: an impulse-noise hole, not an edge
METHODS = ("crosshairs", "turtle", "filtered-turtle", "moments")


def _as_bool(binary) -> np.ndarray:
    img = np.asarray(binary)
    if img.ndim != 2:
        raise ValueError(f"a binary image must be 2-D, got shape {img.shape}")
    return img != 0


def _run(line: np.ndarray, i: int, gap: int = 0) -> tuple[int, int]:
    """Inclusive ends of the run of object pixels through index ``i`` of ``line``,
    bridging holes of up to ``gap`` background pixels."""
    n = len(line)

    def walk(pos: int, step: int) -> int:
        while True:
            nxt = pos + step
            k = 0
            while k < gap and 0 <= nxt + k * step < n and not line[nxt + k * step]:
                k += 1
            j = nxt + k * step
            if 0 <= j < n and line[j]:
                pos = j
            else:
                return pos

    return walk(i, -1), walk(i, 1)


def _first_chords(img: np.ndarray):
    """Yield (row, start, end) of every horizontal chord of >= MIN_CHORD px met by the
    scan of every 5th line, in scan order."""
    h, _ = img.shape
    for y in range(0, h, SCAN_STEP):
        row = img[y]
        xs = np.flatnonzero(row)  # the scan's walk, jumping straight to each object pixel
        k = 0
        while k < len(xs):
            a, b = _run(row, int(xs[k]), CHORD_GAP)
            if b - a + 1 >= MIN_CHORD:
                yield y, a, b
            k = int(np.searchsorted(xs, b + 1))


def _vchord(img, x: int, y: int):
    """Midpoint and length of the vertical chord through (x, y).

    The listing bounds this walk at +-(L/2 + 15) lines; for the thesis's small disk that
    bound is never reached, and dropping it lets larger objects be measured too.
    """
    h = img.shape[0]
    if not (0 <= x < img.shape[1]) or not (0 <= y < h) or not img[y, x]:
        return None
    a, b = _run(img[:, x], y, CHORD_GAP)
    return (a + b) / 2.0, b - a + 1


def _hchord(img, x: int, y: int):
    w = img.shape[1]
    if not (0 <= y < img.shape[0]) or not (0 <= x < w) or not img[y, x]:
        return None
    a, b = _run(img[y], x, CHORD_GAP)
    return (a + b) / 2.0, b - a + 1


def _crosshairs_from(img, y0: int, a: int, b: int, integer: bool):
    """Cross-hairs + ACENT from the first chord (row y0, columns a..b)."""
    rnd = (lambda v: float(int(v))) if integer else float  # listing: INTEGER truncates
    L = b - a + 1
    xc = rnd((a + b) / 2.0)
    v = _vchord(img, int(xc), y0)
    if v is None:
        return None
    yc, V = rnd(v[0]), v[1]
    # ACENT: vertical chords at x_c +- L/4 through the row y_c
    ys = [yc]
    for dx in (-L / 4.0, L / 4.0):
        c = _vchord(img, int(round(xc + dx)), int(yc))
        if c is not None and c[1] >= MIN_ACENT_CHORD:
            ys.append(c[0])
    yc = rnd(sum(ys) / len(ys))
    # horizontal chords through y_c and at y_c +- V/4
    xs = []
    for dy in (0.0, -V / 4.0, V / 4.0):
        c = _hchord(img, int(xc), int(round(yc + dy)))
        if c is not None and c[1] >= MIN_ACENT_CHORD:
            xs.append(c[0])
    if xs:
        xc = rnd(sum(xs) / len(xs))
    return xc, yc


def crosshairs_centre(binary, integer: bool = False) -> tuple[float, float] | None:
    """Centre (x, y) of the first object the thesis's scan meets, or None (pp. 27-30).

    ``integer=True`` truncates every midpoint and average toward zero as the listing's
    INTEGER variables do; the default keeps the half-pixel midpoints.
    """
    img = _as_bool(binary)
    for y, a, b in _first_chords(img):
        c = _crosshairs_from(img, y, a, b, integer)
        if c is not None:
            return c
    return None


# ------------------------------------------------------------------ turtle
_DIRS = ((0, 1), (1, 0), (0, -1), (-1, 0))  # (dy, dx): east, south, west, north (clockwise)


def turtle_boundary(img: np.ndarray, y0: int, x0: int, max_steps: int | None = None) -> np.ndarray:
    """Boundary pixels (N, 2) as (y, x) found by the turtle from object pixel (y0, x0).

    On an object pixel turn left, on a background pixel turn right, then step; stop when
    the turtle is back at the start pixel heading the way it started.
    """
    h, w = img.shape
    max_steps = 8 * (h + w) * 4 if max_steps is None else max_steps
    y, x, d = y0, x0, 0
    seen = []
    for _ in range(max_steps):
        inside = 0 <= y < h and 0 <= x < w and img[y, x]
        if inside:
            seen.append((y, x))
            d = (d - 1) % 4   # left
        else:
            d = (d + 1) % 4   # right
        dy, dx = _DIRS[d]
        y, x = y + dy, x + dx
        if (y, x, d) == (y0, x0, 0) and len(seen) > 1:
            break
    # sorted distinct (y, x) pairs: np.unique(..., axis=0)'s rows, without its sort of a structured view
    return np.array(sorted(set(seen)), dtype=int) if seen else np.empty((0, 2), dtype=int)


def _turtle_centre(img, y0: int, x0: int) -> tuple[float, float]:
    pts = turtle_boundary(img, y0, x0)
    return float(pts[:, 1].mean()), float(pts[:, 0].mean())


def average_filter(binary, size: int = 3, high: float = 250.0, threshold: float = 80.0) -> np.ndarray:
    """Fig 5.1: average the 0/``high`` image over a size x size window, re-threshold."""
    img = _as_bool(binary).astype(float) * high
    return ndimage.uniform_filter(img, size=size, mode="constant") > threshold


# ------------------------------------------------------------------ all objects
def centres(binary, method: str = "crosshairs", integer: bool = False,
            min_area: int = 6, first: bool = False) -> list[tuple[float, float]]:
    """Centres (x, y) of every object in the image, in the thesis's scan order.

    For the scan-based methods (cross-hairs, turtle) each object found is erased (its
    connected component) and the scan resumes, as the calibration needs both the laser
    spot and the disk.  ``moments`` returns the area centroid of every connected
    component of at least ``min_area`` px.  ``first``: the turtle methods stop at the
    first object (the same centre, without labelling the image to erase it).
    """
    if method not in METHODS:
        raise ValueError(f"unknown centre method {method!r}; choose from {', '.join(METHODS)}")
    img = _as_bool(binary)
    if method == "filtered-turtle":
        img = average_filter(img)
    if method == "moments":
        # ndimage.label numbers components in raster order of their first pixel: scan order
        lab, n = ndimage.label(img)
        if n == 0:
            return []
        flat = lab.ravel()
        rows, cols = np.divmod(np.arange(flat.size), img.shape[1])
        area = np.bincount(flat, minlength=n + 1)[1:]
        sum_y = np.bincount(flat, weights=rows, minlength=n + 1)[1:]
        sum_x = np.bincount(flat, weights=cols, minlength=n + 1)[1:]
        return [(float(sum_x[k] / area[k]), float(sum_y[k] / area[k])) for k in np.flatnonzero(area >= min_area)]
    if first and method != "crosshairs":  # the turtle's first object: no erasing needed
        hit = next(_first_chords(img), None)
        return [] if hit is None else [_turtle_centre(img, hit[0], hit[1])]
    work = img.copy()
    lab, _ = ndimage.label(work)
    out = []
    while True:
        hit = next(_first_chords(work), None)
        if hit is None:
            return out
        y, a, b = hit
        if method == "crosshairs":
            c = _crosshairs_from(work, y, a, b, integer)
        else:
            c = _turtle_centre(work, y, a)
        if c is not None:
            out.append(c)
        work[lab == lab[y, a]] = False


def zoomed_to_centred(xy) -> np.ndarray:
    """Zoomed top-left pixels to the listing's full-frame centred pixels:
    X = 2x - 256, Y = 2y - 240."""
    xy = np.asarray(xy, dtype=float)
    return np.stack([2.0 * xy[..., 0] - 256.0, 2.0 * xy[..., 1] - 240.0], axis=-1)


def centred_to_zoomed(XY) -> np.ndarray:
    """Inverse of ``zoomed_to_centred``."""
    XY = np.asarray(XY, dtype=float)
    return np.stack([(XY[..., 0] + 256.0) / 2.0, (XY[..., 1] + 240.0) / 2.0], axis=-1)


def find_blob(binary: np.ndarray, min_area: int):
    """The largest white component with its holes (the texture dots) filled: centroid
    (col, row) zoomed px, area px, bounding box (r0, r1, c0, c1), and its orientation
    (angle of the major axis from the image x axis towards y (rows), rad in (-pi/2, pi/2],
    and the ratio of the second moments' axes, 1 for a round blob); None if none."""
    lab, n = ndimage.label(binary)
    if n == 0:
        return None
    areas = np.bincount(lab.ravel())[1:]
    k = int(np.argmax(areas)) + 1
    if areas[k - 1] < min_area:
        return None
    # the holes are filled inside the component's bounding box padded by one background
    # pixel: everything outside the box is background connected to the image's border, so
    # this is binary_fill_holes of the whole frame, at the cost of the box
    r_sl, c_sl = ndimage.find_objects(lab, max_label=k)[k - 1]
    r0, c0 = r_sl.start, c_sl.start
    box = np.pad(lab[r_sl, c_sl] == k, 1)
    rows, cols = np.nonzero(ndimage.binary_fill_holes(box)[1:-1, 1:-1])
    rows, cols = rows + r0, cols + c0
    dc, dr = cols - cols.mean(), rows - rows.mean()
    mxx, myy, mxy = float(np.mean(dc * dc)), float(np.mean(dr * dr)), float(np.mean(dc * dr))
    angle = 0.5 * math.atan2(2.0 * mxy, mxx - myy)
    root = math.hypot(0.5 * (mxx - myy), mxy)
    major, minor = 0.5 * (mxx + myy) + root, 0.5 * (mxx + myy) - root
    ratio = math.sqrt(major / minor) if minor > 0 else math.inf
    return (np.array([cols.mean(), rows.mean()]), int(len(rows)),
            (int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1), (angle, ratio))
