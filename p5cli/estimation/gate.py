"""Gross images in a look: the ones a predictor leaves out, and the ones an oracle knows.

The plant makes rare gross centre errors: a held joint that creeps out of the CAMAC's
completion tolerance is driven back at the full ratio-law speed (thesis p. 60's law
applied repetitively while the arm holds, plant.toml ``controller.hold``), and the jolt
rings the compliant camera mount (plant.toml [mount], ~20 Hz, lightly damped) for a
tenth of a second or two; an image exposed in that ring sees the disk off by up to tens of
px, along the axis the jolt tilts the camera, while the images before and after are not.
``p5 look-noise`` measures how often (its summary's ``gross_looks``, ``gross_images``,
``gross_max_px`` and ``gross_after_correction``).

- ``gross_images`` (the oracle's, on measured errors against the truth): the image whose
  error departs most from the line through its look's other images' errors, when it
  departs by more than ``limit_px`` on either axis.  The part common to a look shifts every
  image alike, the arm's drift through the look is a ramp, and the fast part is a fraction
  of a px, so a few px off that line marks a gross image.
- ``screen`` (a predictor's, on the centres alone): the image whose leaving out lowers the
  chi-square of a parabola per axis (generalised least squares under the look's noise) by
  more than ``gate``, when the look has enough images to tell (``min_images``).  A
  parabola, not a line, so that a circle's arc is not read as a gross image: over a look
  of a few seconds its arc departs from a parabola by a fraction of a px.

Units: full-frame px, seconds; chi-square drops are dimensionless.
"""

from __future__ import annotations

import numpy as np

from .gls import gls_fit, polynomial

#: The screen's model: a parabola per image axis.
SCREEN_ORDER = 2
#: The fewest images the screen looks at: a parabola of 3 parameters left with at least
#: two degrees of freedom per axis once an image is out.
MIN_IMAGES = 6


def departures(e) -> np.ndarray:
    """(looks, images): each image's error ``e`` (looks, images; px) minus the straight line
    through its look's other images' errors fitted by least squares on the image index (a
    look's images are evenly spaced), px.  A drift of the arm during the look (a ramp, or
    a gently bent one) lies on such a line; a jolt of one image does not."""
    e = np.asarray(e, dtype=float)
    looks, n = e.shape
    out = np.zeros_like(e)
    if n < 3:
        return out
    idx = np.arange(n, dtype=float)
    for i in range(n):
        keep = idx != i
        X = np.column_stack([np.ones(n - 1), idx[keep]])
        coef, *_ = np.linalg.lstsq(X, e[:, keep].T, rcond=None)  # (2, looks)
        out[:, i] = e[:, i] - (coef[0] + coef[1] * i)
    return out


def gross_images(ex, ey, limit_px: float, min_images: int = 3) -> np.ndarray:
    """(looks, images) bool: in each look (errors ``ex``, ``ey``: (looks, images), px) the
    one image that departs most from the line through the others' errors (``departures``,
    the larger of the two axes'), when that departure is more than ``limit_px``.  One at
    most a look (hold corrections are seconds apart); a look with a lost image (NaN) or
    fewer than ``min_images`` images (at least 3) has none.  With ``min_images`` =
    ``MIN_IMAGES`` these are the gross images of the looks a predictor's ``screen`` could
    tell them in (the oracle's, and the noise the predictors are told); with the default,
    every look's departures are counted (``p5 look-noise``'s summary)."""
    ex, ey = np.asarray(ex, dtype=float), np.asarray(ey, dtype=float)
    out = np.zeros(ex.shape, dtype=bool)
    if ex.ndim != 2 or ex.shape[1] < max(3, int(min_images)) or ex.shape[0] == 0:
        return out
    whole = np.all(np.isfinite(ex) & np.isfinite(ey), axis=1)
    d = np.maximum(np.abs(departures(np.nan_to_num(ex))), np.abs(departures(np.nan_to_num(ey))))
    worst = np.argmax(d, axis=1)
    rows = np.flatnonzero(whole & (d[np.arange(len(d)), worst] > limit_px))
    out[rows, worst[rows]] = True
    return out


def screen(t, z, noise, gate: float, min_images: int = MIN_IMAGES) -> int | None:
    """The index of the one image of the look (times ``t``, s; centres ``z``, (n, 2) px;
    ``noise`` = (Sx, Sy) px^2) whose leaving out lowers the parabolas' chi-square summed
    over both axes by more than ``gate``, or None (no such image, or fewer than
    ``min_images`` images)."""
    t = np.asarray(t, dtype=float)
    z = np.asarray(z, dtype=float)
    n = len(t)
    if n < max(int(min_images), SCREEN_ORDER + 3):
        return None
    Sx, Sy = (np.asarray(S, dtype=float) for S in noise)

    def chi2(keep) -> float:
        X = polynomial(t[keep], SCREEN_ORDER)
        return sum(gls_fit(X, z[keep, a], S[np.ix_(keep, keep)])[1] for a, S in enumerate((Sx, Sy)))

    every = np.ones(n, dtype=bool)
    full = chi2(every)
    drops = []
    for i in range(n):
        keep = every.copy()
        keep[i] = False
        drops.append(full - chi2(keep))
    i = int(np.argmax(drops))
    return i if drops[i] > gate else None
