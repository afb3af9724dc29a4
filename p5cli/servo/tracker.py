"""SSD feature tracking on grey frames (the servoing paper's section 3.1).

Matching: a feature at pixel p of image A is found in image B at the displacement
d = (u, v) inside the search area Omega = [-search, search]^2 that minimises

    e(p, d) = sum_{(m, n) in N} [I_A(p + (m, n)) - I_B(p + (m, n) + d)]^2

over the (2 half + 1)^2 neighbourhood N; a parabola through the minimum and its two
neighbours along each axis gives the sub-pixel part.  The reference image is the previous
frame (the paper's "update the reference every few frames" variant, here every frame),
so displacements accumulate frame to frame and features can be reselected at any time.

Selection: the auto-correlation surface e(p, d) of an image with itself is fitted, along
the four directions 0, 45, 90 and 135 degrees, by a parabola e(r) = a r^2 + b r + c over
r = -R..R; the confidence is the smallest curvature a.  A flat patch has a ~ 0 in every
direction, an edge in one, a corner or a dot in none: candidates above ``min_confidence``
are taken best first, at least ``min_separation_px`` apart.

Pixels are (row, column) = (v, u) of the zoomed frame; positions are float.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

#: The four directions of the auto-correlation fit, as (drow, dcol) unit steps.
_DIRECTIONS = ((0, 1), (1, 1), (1, 0), (1, -1))


class TrackerError(ValueError):
    """A tracking request the image cannot answer (window off the image, bad sizes)."""


def _patch(img: np.ndarray, r: int, c: int, half: int) -> np.ndarray:
    return img[r - half:r + half + 1, c - half:c + half + 1]


def _inside(shape, r: int, c: int, margin: int) -> bool:
    return margin <= r < shape[0] - margin and margin <= c < shape[1] - margin


def _parabola_offset(em: float, e0: float, ep: float) -> float:
    """Sub-pixel offset of the minimum of the parabola through (-1, em), (0, e0), (1, ep)."""
    den = em - 2.0 * e0 + ep
    if den <= 0:
        return 0.0
    return float(np.clip(0.5 * (em - ep) / den, -0.5, 0.5))


def ssd_surface(img_a: np.ndarray, img_b: np.ndarray, p, half: int, search: int) -> np.ndarray:
    """e(p, d) for every d in [-search, search]^2: a (2 search + 1)^2 array indexed
    [drow + search, dcol + search].  Raises TrackerError if N + Omega leaves the image."""
    r, c = int(round(p[0])), int(round(p[1]))
    if not _inside(img_a.shape, r, c, half) or not _inside(img_b.shape, r, c, half + search):
        raise TrackerError(f"feature at ({p[0]:.1f}, {p[1]:.1f}) too close to the image edge for "
                           f"neighbourhood {2 * half + 1} and search +-{search}")
    ref = _patch(img_a, r, c, half).astype(np.float64)
    area = _patch(img_b, r, c, half + search).astype(np.float64)
    win = sliding_window_view(area, ref.shape)
    return np.einsum("ijkl->ij", (win - ref) ** 2)


def match(img_a: np.ndarray, img_b: np.ndarray, p, half: int = 3, search: int = 8) -> tuple[np.ndarray, float]:
    """Where the feature at ``p`` (row, col) of ``img_a`` went in ``img_b``: the new
    position (float, sub-pixel) and the residual: the SSD at the best integer d over the
    reference patch's own energy about its mean (0 = a perfect match; 1 = no better than
    a flat patch; an edge half a pixel off scores ~0.3)."""
    e = ssd_surface(img_a, img_b, p, half, search)
    r, c = int(round(p[0])), int(round(p[1]))
    ref = _patch(img_a, r, c, half).astype(np.float64)
    energy = float(np.sum((ref - ref.mean()) ** 2)) + 1e-9
    i, j = np.unravel_index(int(np.argmin(e)), e.shape)
    dr, dc = float(i - search), float(j - search)
    if 0 < i < e.shape[0] - 1:
        dr += _parabola_offset(e[i - 1, j], e[i, j], e[i + 1, j])
    if 0 < j < e.shape[1] - 1:
        dc += _parabola_offset(e[i, j - 1], e[i, j], e[i, j + 1])
    base = np.array([round(p[0]), round(p[1])], dtype=float)
    frac = np.asarray(p, dtype=float) - base
    return base + frac + np.array([dr, dc]), float(e[i, j]) / energy


def confidence_map(img: np.ndarray, half: int = 3, radius: int = 2) -> np.ndarray:
    """The paper's selection measure at every pixel: the smallest curvature a of the
    parabolic fits e(r) = a r^2 + b r + c of the auto-correlation SSD along four
    directions, per neighbourhood pixel (grey levels^2 / px^2).  0 where the patch is flat
    along some line, and within ``half + radius`` px of the edge (no full neighbourhood)."""
    from scipy import ndimage

    f = np.asarray(img, dtype=np.float64)
    steps = np.arange(-radius, radius + 1)
    # least-squares parabola through (r, e(r)): one design matrix for every direction; row 0 gives a
    A = np.stack([steps ** 2.0, steps * 1.0, np.ones(len(steps))], axis=1)
    w_a = np.linalg.pinv(A)[0]
    size = 2 * half + 1
    best = np.full(f.shape, np.inf)
    for dr, dc in _DIRECTIONS:
        a = np.zeros(f.shape)
        for w, k in zip(w_a, steps):
            if k == 0:
                continue  # e(0) = 0
            shifted = np.roll(f, (-k * dr, -k * dc), axis=(0, 1))  # shifted[x] = f[x + k dir]
            # e_k at each pixel: the neighbourhood's mean squared difference (a box filter)
            a += w * ndimage.uniform_filter((shifted - f) ** 2, size=size, mode="constant")
        best = np.minimum(best, a / (dr * dr + dc * dc))  # per unit distance^2 along the diagonals too
    out = np.maximum(best, 0.0)
    m = half + radius
    out[:m], out[-m:], out[:, :m], out[:, -m:] = 0.0, 0.0, 0.0, 0.0
    return out


def confidence(img: np.ndarray, p, half: int = 3, radius: int = 2) -> float:
    """``confidence_map`` at one pixel ``p`` (row, col); TrackerError near the edge."""
    r0, c0 = int(round(p[0])), int(round(p[1]))
    if not _inside(np.shape(img), r0, c0, half + radius):
        raise TrackerError(f"candidate at ({p[0]:.1f}, {p[1]:.1f}) too close to the image edge")
    return float(confidence_map(img, half, radius)[r0, c0])


def select_features(img: np.ndarray, window: tuple[int, int, int, int], count: int, half: int = 3,
                    min_confidence: float = 20.0, min_separation_px: float = 6.0, margin: int = 0) -> np.ndarray:
    """Up to ``count`` features inside ``window`` = (row0, row1, col0, col1), best
    confidence first, at least ``min_separation_px`` apart, each at least ``margin`` px
    from the image edge (room for the search).  An (n, 2) array of (row, col); n may be
    fewer than ``count`` (none above ``min_confidence``)."""
    if count < 1 or half < 1:
        raise TrackerError("count and half must be at least 1")
    img = np.asarray(img)
    edge = max(half + 3, margin)
    r0, r1, c0, c1 = window
    r0, c0 = max(int(r0), edge), max(int(c0), edge)
    r1, c1 = min(int(r1), img.shape[0] - edge), min(int(c1), img.shape[1] - edge)
    if r1 <= r0 or c1 <= c0:
        return np.zeros((0, 2))
    q = confidence_map(img, half)[r0:r1, c0:c1]
    rows, cols = np.nonzero(q >= min_confidence)
    order = np.lexsort((cols, rows, -q[rows, cols]))
    chosen: list[tuple[int, int]] = []
    for i in order:
        r, c = int(rows[i]) + r0, int(cols[i]) + c0
        if all((r - a) ** 2 + (c - b) ** 2 >= min_separation_px ** 2 for a, b in chosen):
            chosen.append((r, c))
            if len(chosen) == count:
                break
    return np.array(chosen, dtype=float).reshape(-1, 2)


@dataclass
class FeatureTracker:
    """Features tracked frame to frame by SSD against the previous frame.

    ``update(frame)`` moves every feature and drops those whose match left the image or
    whose relative residual (see ``match``) exceeds ``max_residual`` (occluded or distorted); ``select(frame, window, count)`` replaces the set (reselection)."""

    half: int = 3
    search: int = 8
    max_residual: float = 0.6
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    kept: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    previous: np.ndarray | None = None
    frames_since_selection: int = 0

    def select(self, img: np.ndarray, window, count: int, min_confidence: float = 20.0,
               min_separation_px: float = 6.0) -> np.ndarray:
        self.points = select_features(img, window, count, self.half, min_confidence, min_separation_px,
                                      margin=self.half + self.search)
        self.kept = np.ones(len(self.points), dtype=bool)
        self.previous = np.asarray(img)
        self.frames_since_selection = 0
        return self.points

    def update(self, img: np.ndarray) -> np.ndarray:
        """Track into ``img``; returns the surviving points (n, 2); ``kept`` says which of
        the previous points survived."""
        if self.previous is None:
            raise TrackerError("select features before tracking")
        kept, mask = [], []
        for p in self.points:
            try:
                q, res = match(self.previous, img, p, self.half, self.search)
            except TrackerError:
                mask.append(False)
                continue
            ok = res <= self.max_residual and _inside(img.shape, int(round(q[0])), int(round(q[1])),
                                                      self.half + self.search)
            mask.append(ok)
            if ok:
                kept.append(q)
        self.kept = np.array(mask, dtype=bool)
        self.points = np.array(kept, dtype=float).reshape(-1, 2)
        self.previous = np.asarray(img)
        self.frames_since_selection += 1
        return self.points


def remove_impulses(img: np.ndarray, threshold: float = 60.0) -> np.ndarray:
    """A switching median: pixels more than ``threshold`` grey levels from their 3 x 3
    median (the vidicon's impulse noise) take the median; the rest, edges and small dots
    included, are kept.  An impulse in a neighbourhood would otherwise spoil its match."""
    from scipy import ndimage

    img = np.asarray(img)
    med = ndimage.median_filter(img, size=3)
    out = img.copy()
    bad = np.abs(img.astype(np.int32) - med.astype(np.int32)) > threshold
    out[bad] = med[bad]
    return out
