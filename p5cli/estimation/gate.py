"""Gross images in a look: the ones a predictor leaves out, and the ones an oracle knows.

The plant makes rare gross centre errors: a held joint that creeps out of the CAMAC's
completion tolerance is driven back at the full ratio-law speed (thesis p. 60's law
applied repetitively while the arm holds, plant.toml ``controller.hold``), and the jolt
rings the compliant camera mount (plant.toml [mount], ~20 Hz, lightly damped) for a
tenth of a second or two; an image exposed in that ring sees the disk off by up to tens of
px, along the axis the jolt tilts the camera, while the images before and after are not.
``p5 look-noise`` measures how often (``gross`` in its summary).

- ``gross_images`` (the oracle's, on measured errors against the truth): an image whose
  error departs from its look's median error by more than ``limit_px`` on either axis.
  The part common to a look shifts every image alike and the fast part is a fraction of a
  px, so a few px marks a gross image whatever the look's common error.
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


def gross_images(ex, ey, limit_px: float) -> np.ndarray:
    """(looks, images) bool: the images of each look (errors ``ex``, ``ey``: (looks,
    images), px; NaN for a lost image, never gross) whose error departs from the look's
    median error by more than ``limit_px`` on either axis."""
    out = np.zeros(np.shape(ex), dtype=bool)
    for e in (np.asarray(ex, dtype=float), np.asarray(ey, dtype=float)):
        if e.size == 0:
            continue
        med = np.nanmedian(e, axis=1, keepdims=True) if e.shape[1] else e
        with np.errstate(invalid="ignore"):
            out |= np.abs(e - med) > limit_px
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
