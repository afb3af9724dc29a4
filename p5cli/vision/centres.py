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

Cost per frame is bounded whatever the frame holds: the scan is a whole-array pass (the
listing walks pixel by pixel; the chords found are the same), a chord through a point a
walk over a Python list (at most the line's length), a frame gives at most
``MAX_OBJECTS`` objects and the turtle at most ``turtle_budget`` steps,
past which the frame is refused as ``UnusableFrame`` (a vidicon full of noise, a wrong
threshold, a lamp that saturates the frame).  ``benchmarks/bench_frames.py`` prints the
worst frame's cost against a clean frame's.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..lazy import lazy_module

ndimage = lazy_module("scipy.ndimage", __name__, "ndimage")

SCAN_STEP = 5          # every 5th line (p. 27)
MIN_CHORD = 4          # a first chord shorter than this is noise (p. 28)
MIN_ACENT_CHORD = 3    # ACENT skips refinement chords shorter than this (listing)
CHORD_GAP = 1          # a chord walks across one background pixel: an impulse-noise hole, not an edge
METHODS = ("crosshairs", "turtle", "filtered-turtle", "moments")
#: The most objects ``centres`` reads from one frame.  A scene of the thesis holds the
#: disk and the laser spot (the calibration's frames, pp. 35-37); eight leaves room for
#: noise blobs the scan also meets.  A frame with more is not a scene the method can read.
MAX_OBJECTS = 8


class UnusableFrame(ValueError):
    """A frame no centre can be read from at a bounded cost: more objects than
    ``MAX_OBJECTS``, or outlines longer than the turtle's budget.  Callers treat it as a
    frame in which the object was not found."""


def turtle_budget(shape) -> int:
    """The turtle's steps per frame: twice its walk round an object that fills the frame
    (4 (h + w) steps, measured), so any convex object fits with room to spare."""
    h, w = shape
    return 8 * (h + w)


def _as_bool(binary) -> np.ndarray:
    img = np.asarray(binary)
    if img.ndim != 2:
        raise ValueError(f"a binary image must be 2-D, got shape {img.shape}")
    return img != 0


def _runs(rows: np.ndarray, gap: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every run of object pixels along the rows of the 2-D bool array ``rows``, a run
    walking across holes of up to ``gap`` background pixels between object pixels:
    (row, first, last) index arrays in raster order, ends inclusive.  A few whole-array
    passes whatever the content."""
    n, w = rows.shape
    padded = np.zeros((n, w + 2), dtype=bool)
    padded[:, 1:-1] = rows
    # a row's changes alternate run start, run end; raster order keeps each pair together
    change = np.flatnonzero(padded[:, 1:] != padded[:, :-1])
    r, first = np.divmod(change[0::2], w + 1)
    last = change[1::2] % (w + 1) - 1
    if gap > 0 and len(first) > 1:
        # a run joins the one before it when both are on one row with a hole of <= gap between
        joins = np.zeros(len(first), dtype=bool)
        joins[1:] = (r[1:] == r[:-1]) & (first[1:] - last[:-1] - 1 <= gap)
        head = ~joins
        tail = np.ones(len(first), dtype=bool)
        tail[:-1] = head[1:]
        r, first, last = r[head], first[head], last[tail]
    return r, first, last


def _walk(px: list, i: int, gap: int) -> tuple[int, int]:
    """The listing's chord walk along the pixel list ``px`` from object pixel ``i``, each
    way, across holes of up to ``gap`` background pixels: the run's inclusive ends."""
    n = len(px)

    def end(pos: int, step: int) -> int:
        while True:
            nxt = pos + step
            k = 0
            while k < gap and 0 <= nxt + k * step < n and not px[nxt + k * step]:
                k += 1
            j = nxt + k * step
            if 0 <= j < n and px[j]:
                pos = j
            else:
                return pos

    return end(i, -1), end(i, 1)


def _run(line: np.ndarray, i: int, gap: int = 0) -> tuple[int, int]:
    """Inclusive ends of the run of object pixels through index ``i`` (an object pixel)
    of the 1-D ``line``, walking across holes of up to ``gap`` background pixels.  The
    walk reads a Python list (one conversion, then no numpy scalar per pixel): its cost is
    the chord's length, at most the line's."""
    return _walk(line.tolist(), i, gap)


def _scan(img: np.ndarray, y_from: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(row, start, end) arrays of every horizontal chord of >= MIN_CHORD px that the scan
    of every 5th line meets from line ``y_from`` (a multiple of SCAN_STEP) on, in scan
    order (p. 27)."""
    lines = np.arange(y_from, img.shape[0], SCAN_STEP)
    r, first, last = _runs(img[lines], CHORD_GAP)
    keep = last - first + 1 >= MIN_CHORD
    return lines[r[keep]], first[keep], last[keep]


def _first_chord(img: np.ndarray, y_from: int = 0) -> tuple[int, int, int] | None:
    """The scan's first chord from line ``y_from`` on, (row, start, end), or None."""
    ys, a, b = _scan(img, y_from)
    return (int(ys[0]), int(a[0]), int(b[0])) if len(ys) else None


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


def _nearest(v: float) -> int:
    """The pixel nearest ``v``, a half rounded up: the same pixel whatever whole number of
    pixels the object is shifted by (Python's ``round`` rounds a half to the even
    neighbour, so a chord's position at x_c +- L/4 would depend on x_c's parity)."""
    return math.floor(v + 0.5)


def _crosshairs_from(img, y0: int, a: int, b: int, integer: bool):
    """Cross-hairs + ACENT from the first chord (row y0, columns a..b); None when the
    chord's midpoint is a hole it walked across."""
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
        c = _vchord(img, _nearest(xc + dx), int(yc))
        if c is not None and c[1] >= MIN_ACENT_CHORD:
            ys.append(c[0])
    yc = rnd(sum(ys) / len(ys))
    # horizontal chords through y_c and at y_c +- V/4
    xs = []
    for dy in (0.0, -V / 4.0, V / 4.0):
        c = _hchord(img, int(xc), _nearest(yc + dy))
        if c is not None and c[1] >= MIN_ACENT_CHORD:
            xs.append(c[0])
    if xs:
        xc = rnd(sum(xs) / len(xs))
    return xc, yc


def crosshairs_centre(binary, integer: bool = False) -> tuple[float, float] | None:
    """Centre (x, y) of the first object the thesis's scan meets, or None (pp. 27-30).

    ``integer=True`` truncates every midpoint and average toward zero as the listing's
    INTEGER variables do; the default keeps the half-pixel midpoints.  The scan skips a
    chord whose midpoint is a hole it walked across (no vertical chord passes there), as
    the listing's scan goes on past it.
    """
    img = _as_bool(binary)
    ys, a, b = _scan(img)
    usable = np.flatnonzero(img[ys, (a + b) // 2])  # the midpoint pixel is object
    if len(usable) == 0:
        return None
    k = int(usable[0])
    return _crosshairs_from(img, int(ys[k]), int(a[k]), int(b[k]), integer)


# ------------------------------------------------------------------ turtle
_DIRS = ((0, 1), (1, 0), (0, -1), (-1, 0))  # (dy, dx): east, south, west, north (clockwise)


def _turtle_walk(img: np.ndarray, y0: int, x0: int, max_steps: int) -> tuple[np.ndarray, int]:
    """The turtle's boundary pixels (N, 2) as (y, x) from object pixel (y0, x0) and the
    steps it took; UnusableFrame when it is not back at its start within ``max_steps``.

    The walk runs on the frame with a one-pixel background border, as flat byte indices:
    off an object the turtle only turns right, so it never goes more than a pixel past
    the frame, and no step needs a bounds check or a numpy scalar."""
    h, w = img.shape
    w2 = w + 2
    px = np.pad(np.asarray(img, dtype=bool), 1).tobytes()
    step = (1, w2, -1, -w2)  # _DIRS as flat offsets: east, south, west, north
    p0 = (y0 + 1) * w2 + x0 + 1
    p, d = p0, 0
    seen = []
    for n in range(1, max_steps + 1):
        if px[p]:
            seen.append(p)
            d = (d - 1) & 3   # left
        else:
            d = (d + 1) & 3   # right
        p += step[d]
        if p == p0 and d == 0 and len(seen) > 1:
            flat = np.unique(np.array(seen))  # sorted distinct pixels, row-major = sorted (y, x)
            return np.stack([flat // w2 - 1, flat % w2 - 1], axis=1).astype(int), n
    raise UnusableFrame(f"the turtle's outlines in this frame are longer than its {max_steps}-step budget")


def _turtle_centre(img: np.ndarray, y0: int, x0: int, max_steps: int) -> tuple[tuple[float, float], int]:
    """The mean (x, y) of the turtle's boundary pixels from (y0, x0), and the steps it took."""
    pts, steps = _turtle_walk(img, y0, x0, max_steps)
    return (float(pts[:, 1].mean()), float(pts[:, 0].mean())), steps


def turtle_boundary(img: np.ndarray, y0: int, x0: int, max_steps: int | None = None) -> np.ndarray:
    """Boundary pixels (N, 2) as (y, x) found by the turtle from object pixel (y0, x0).

    On an object pixel turn left, on a background pixel turn right, then step; stop when
    the turtle is back at the start pixel heading the way it started.  A walk that has not
    closed within ``max_steps`` (default ``turtle_budget``) raises UnusableFrame.
    """
    img = _as_bool(img)
    return _turtle_walk(img, y0, x0, turtle_budget(img.shape) if max_steps is None else max_steps)[0]


def average_filter(binary, size: int = 3, high: float = 250.0, threshold: float = 80.0) -> np.ndarray:
    """Fig 5.1: average the 0/``high`` image over a size x size window, re-threshold."""
    img = _as_bool(binary).astype(float) * high
    return ndimage.uniform_filter(img, size=size, mode="constant") > threshold


# ------------------------------------------------------------------ all objects
def _moments(img: np.ndarray, min_area: int, max_objects: int | None) -> list[tuple[float, float]]:
    """Area centroids (x, y) of the components of >= ``min_area`` px, in scan order;
    UnusableFrame past ``max_objects`` of them (None: no limit)."""
    # ndimage.label numbers components in raster order of their first pixel: scan order
    lab, n = ndimage.label(img)
    if n == 0:
        return []
    flat = lab.ravel()
    rows, cols = np.divmod(np.arange(flat.size), img.shape[1])
    area = np.bincount(flat, minlength=n + 1)[1:]
    big = np.flatnonzero(area >= min_area)
    if max_objects is not None and len(big) > max_objects:
        raise UnusableFrame(f"{len(big)} objects of >= {min_area} px in the frame, more than {max_objects}")
    sum_y = np.bincount(flat, weights=rows, minlength=n + 1)[1:]
    sum_x = np.bincount(flat, weights=cols, minlength=n + 1)[1:]
    return [(float(sum_x[k] / area[k]), float(sum_y[k] / area[k])) for k in big]


def centres(binary, method: str = "crosshairs", integer: bool = False,
            min_area: int = 6, first: bool = False, max_objects: int = MAX_OBJECTS) -> list[tuple[float, float]]:
    """Centres (x, y) of every object in the image, in the thesis's scan order.

    For the scan-based methods (cross-hairs, turtle) each object found is erased (its
    connected component) and the scan resumes, as the calibration needs both the laser
    spot and the disk.  ``moments`` returns the area centroid of every connected
    component of at least ``min_area`` px.  ``first``: the first object only
    (``crosshairs_centre`` for the cross-hairs; no labelling to erase it).  A frame in
    which the scan meets more than ``max_objects`` objects (or ``moments`` finds more),
    or whose outlines exhaust the turtle's budget, raises UnusableFrame.
    """
    if method not in METHODS:
        raise ValueError(f"unknown centre method {method!r}; choose from {', '.join(METHODS)}")
    img = _as_bool(binary)
    if method == "filtered-turtle":
        img = average_filter(img)
    if method == "moments":
        found = _moments(img, min_area, None if first else max_objects)
        return found[:1] if first else found
    budget = turtle_budget(img.shape)
    if first and method == "crosshairs":
        c = crosshairs_centre(img, integer)
        return [] if c is None else [c]
    if first:  # the turtle's first object: no erasing needed
        hit = _first_chord(img)
        if hit is None:
            return []
        return [_turtle_centre(img, hit[0], hit[1], budget)[0]]
    work = img.copy()
    lab, _ = ndimage.label(work)
    out: list[tuple[float, float]] = []
    y_from, met = 0, 0
    while True:
        # Lines above the last hit had no chord then, and erasing makes none: the scan resumes there
        hit = _first_chord(work, y_from)
        if hit is None:
            return out
        met += 1
        if met > max_objects:
            raise UnusableFrame(f"the scan meets more than {max_objects} objects in the frame")
        y, a, b = hit
        if method == "crosshairs":
            c = _crosshairs_from(work, y, a, b, integer)
        else:
            c, used = _turtle_centre(work, y, a, budget)
            budget -= used
        if c is not None:
            out.append(c)
        work[lab == lab[y, a]] = False
        y_from = y


def zoomed_to_centred(xy) -> np.ndarray:
    """Zoomed top-left pixels to the listing's full-frame centred pixels:
    X = 2x - 256, Y = 2y - 240."""
    xy = np.asarray(xy, dtype=float)
    return np.stack([2.0 * xy[..., 0] - 256.0, 2.0 * xy[..., 1] - 240.0], axis=-1)


def centred_to_zoomed(XY) -> np.ndarray:
    """Inverse of ``zoomed_to_centred``."""
    XY = np.asarray(XY, dtype=float)
    return np.stack([(XY[..., 0] + 256.0) / 2.0, (XY[..., 1] + 240.0) / 2.0], axis=-1)


class Blob(NamedTuple):
    """The largest white component of a binary frame, its holes filled (``find_blob``)."""

    centroid: np.ndarray                   # (col, row), zoomed px
    area: int                              # px
    box: tuple[int, int, int, int]         # (r0, r1, c0, c1), rows and columns [r0, r1) x [c0, c1)
    orientation: tuple[float, float]       # (the major axis's angle from the image x axis towards y (rows),
                                           #  rad in (-pi/2, pi/2]; the ratio of the second moments' axes, 1 round)


def find_blob(binary: np.ndarray, min_area: int) -> Blob | None:
    """The largest white component with its holes (the texture dots) filled, as a ``Blob``:
    centroid, area, bounding box and orientation; None if none of ``min_area`` px."""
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
    return Blob(np.array([cols.mean(), rows.mean()]), int(len(rows)),
                (int(rows.min()), int(rows.max()) + 1, int(cols.min()), int(cols.max()) + 1), (angle, ratio))
