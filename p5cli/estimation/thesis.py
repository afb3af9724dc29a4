"""The thesis's three-image estimator (pp. 62-66, Fig 3.14, the listing's ESTIMATION routine).

Images at t1, t2 = t1 + dT, t3 = t1 + 2 dT; the prediction is for t3 + T, in the same
units as the centres (the listing's full-frame centred camera pixels).  With
v1 = (x2 - x1)/dT, v2 = (x3 - x2)/dT and vavg = (v1 + v2)/2:

    x3_hat = ((x1 + 2 v1 dT) + (x2 + v1 dT)) / 2                (= 2 x2 - x1)
    xerr   = x3 - x3_hat
    x4     = [(x1 + (v1 + v2) dT + vavg T) + (x2 + v2 dT + vavg T) + (x3 + vavg T)] / 3
             + xerr T / dT

and likewise y.  ``variant="text"`` is these equations in floating point.
``variant="listing"`` is the Fortran program's arithmetic, which produced Table 4.2:

- centres, differences, velocities, estimates and errors are INTEGER variables, so every
  assignment truncates toward zero, and INTEGER / INTEGER divides with truncation;
- the correction is a magnitude E = sqrt((xerr T/dT)^2 + (yerr T/dT)^2) at the angle
  ANG = ATAN(FLOAT(ERRY3 / ERRX3)) (integer division first, ATAN not ATAN2; pi/2 when
  ERRX3 = 0), added as E cos(ANG), E sin(ANG): for ERRX3 < 0 both corrections flip sign.

``listing_estimate`` is the routine as it ran: INTEGER zoomed centres in, the change test
between images 1 and 3 first, the estimate in zoomed pixels, converted to the P vector's
full-frame centred pixels only after it (``listing_p``); ``catch_up`` is the MAIN
program's mode for a still object.  ``thesis_predict`` applies the same arithmetic to
whatever centres it is given (the predictors' common interface).

The scan of these lines is poor; this is its most consistent reading (docs/experiments.md).
"""

from __future__ import annotations

import math

import numpy as np

VARIANTS = ("listing", "text")

#: The catch-up guard's box (listing, MAIN): a new target closer than this to the previous
#: commanded base position in both x and y leaves the robot where it is, cm.
CATCH_UP_CM = 2.0


def _trunc(v: float) -> int:
    """Fortran INTEGER assignment: truncate toward zero."""
    return int(math.trunc(v))


def _idiv(a: int, b: int) -> int:
    """Fortran INTEGER / INTEGER: the quotient truncated toward zero."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b > 0) else -q


def _text(obs: np.ndarray, dt: float, horizon: float) -> np.ndarray:
    x1, x2, x3 = obs
    v1 = (x2 - x1) / dt
    v2 = (x3 - x2) / dt
    vavg = (v1 + v2) / 2.0
    # x3_hat = ((x1 + 2 v1 dT) + (x2 + v1 dT)) / 2
    x3_hat = ((x1 + 2.0 * v1 * dt) + (x2 + v1 * dt)) / 2.0
    err = x3 - x3_hat
    est = ((x1 + (v1 + v2) * dt + vavg * horizon) + (x2 + v2 * dt + vavg * horizon) + (x3 + vavg * horizon)) / 3.0
    # + xerr T / dT
    return est + err * horizon / dt


def _listing(obs: np.ndarray, dt: float, horizon: float) -> np.ndarray:
    p = [[_trunc(v) for v in row] for row in obs]  # PBUF: INTEGER centres
    est4 = []
    errs = []
    for k in range(2):
        x1, x2, x3 = p[0][k], p[1][k], p[2][k]
        delx2, delx3 = x2 - x1, x3 - x2
        velx2, velx3 = _trunc(delx2 / dt), _trunc(delx3 / dt)
        est13 = _trunc(x1 + 2 * velx2 * dt)
        est23 = _trunc(x2 + velx2 * dt)
        eav3 = _idiv(est13 + est23, 2)
        errs.append(x3 - eav3)
        vavg = _idiv(velx2 + velx3, 2)  # (VELX2+VELX3)/2: INTEGER division
        est14 = _trunc(x1 + (velx2 + velx3) * dt + vavg * horizon)
        est24 = _trunc(x2 + velx3 * dt + vavg * horizon)
        est34 = _trunc(x3 + vavg * horizon)
        est4.append(_idiv(est14 + est24 + est34, 3))
    errx3, erry3 = errs
    e = math.sqrt((errx3 * (horizon / dt)) ** 2 + (erry3 * (horizon / dt)) ** 2)
    ang = math.pi / 2 if errx3 == 0 else math.atan(float(_idiv(erry3, errx3)))
    return np.array([_trunc(est4[0] + e * math.cos(ang)), _trunc(est4[1] + e * math.sin(ang))], dtype=float)


def thesis_predict(obs, dt: float, horizon: float, variant: str = "listing") -> np.ndarray:
    """Predicted centre (2,) ``horizon`` s after the third of three centres ``obs`` (3, 2)
    taken ``dt`` s apart (thesis pp. 62-66; ``variant`` "listing" or "text", see module)."""
    obs = np.asarray(obs, dtype=float)
    if obs.shape != (3, 2):
        raise ValueError(f"obs must be three (x, y) centres, shape (3, 2); got {obs.shape}")
    if not np.all(np.isfinite(obs)):
        raise ValueError("obs must be finite")
    if not (dt > 0 and math.isfinite(dt)):
        raise ValueError(f"dt must be a positive number of seconds, got {dt}")
    if not (horizon >= 0 and math.isfinite(horizon)):
        raise ValueError(f"horizon must be a non-negative number of seconds, got {horizon}")
    if variant == "text":
        return _text(obs, dt, horizon)
    if variant == "listing":
        return _listing(obs, dt, horizon)
    raise ValueError(f"unknown estimator variant {variant!r}; choose from {', '.join(VARIANTS)}")


def listing_estimate(pbuf, dt: float, horizon: float, change_px: int) -> tuple[str, tuple[int, int]]:
    """The listing's ESTIMATION routine as it ran, on PBUF: the three cross-hairs centres as
    INTEGER zoomed pixels (x, y; top-left origin), ``dt`` the nominal TIME between images
    and ``horizon`` TIME2, s.

    First the change between images 1 and 3, DELTAX = PBUF(1,3) - PBUF(1,1) and likewise
    DELTAY (the "TEST CHANGE" lines): when both |DELTAX| and |DELTAY| are below
    ``change_px`` (the threshold is illegible in the scan) the object counts as still and
    the routine returns ("still", image 3's centre): the arm is to go where the object was
    last seen (the catch-up mode, ``catch_up``).  Otherwise ("estimate", (EAV(3), EAV(4))):
    the estimate of position 4 in INTEGER zoomed pixels, by the arithmetic ``_listing``
    describes.  Convert with ``listing_p``."""
    p = [(int(x), int(y)) for x, y in pbuf]
    if len(p) != 3 or any(x != float(a) or y != float(b) for (x, y), (a, b) in zip(p, pbuf)):
        raise ValueError(f"pbuf must be three INTEGER (x, y) centres, got {pbuf!r}")
    if not (dt > 0 and math.isfinite(dt)) or not (horizon >= 0 and math.isfinite(horizon)):
        raise ValueError(f"dt must be positive and horizon non-negative seconds, got {dt}, {horizon}")
    delta_x, delta_y = p[2][0] - p[0][0], p[2][1] - p[0][1]
    if abs(delta_x) < change_px and abs(delta_y) < change_px:
        return "still", p[2]
    eav = _listing(np.array(p, dtype=float), dt, horizon)
    return "estimate", (int(eav[0]), int(eav[1]))


def listing_p(eav) -> np.ndarray:
    """The P vector's camera coordinates from zoomed INTEGER pixels, after the estimate:
    P(1) = FLOAT(EAV(3))*2 - 256, P(2) = FLOAT(EAV(4))*2 - 240 (full-frame px, centred)."""
    return np.array([float(eav[0]) * 2 - 256, float(eav[1]) * 2 - 240])


def catch_up(pcur_xy_cm, prev_xy_cm, box_cm: float = CATCH_UP_CM) -> tuple[np.ndarray, np.ndarray]:
    """The listing's catch-up mode (MAIN, after a "still" estimate): PCUR, where the object
    was last seen in base x, y (cm), against PREV, where the mode last sent the arm (home
    at the program's start, carried from loop to loop).  Within ``box_cm`` of PREV in both
    x and y the arm is sent to PREV again; otherwise PREV becomes PCUR and the arm goes
    there.  Returns (the base x, y to move to, the new PREV)."""
    pcur, prev = np.asarray(pcur_xy_cm, dtype=float), np.asarray(prev_xy_cm, dtype=float)
    if abs(pcur[0] - prev[0]) < box_cm and abs(pcur[1] - prev[1]) < box_cm:
        return prev.copy(), prev.copy()
    return pcur.copy(), pcur.copy()


def catch_up_hold(new_xy_cm, last_xy_cm, box_cm: float = CATCH_UP_CM) -> bool:
    """The false-velocity guard (listing, MAIN): True when the new base target is within
    ``box_cm`` of the last commanded one in both x and y, so the robot stays put."""
    if last_xy_cm is None:
        return False
    dx = abs(new_xy_cm[0] - last_xy_cm[0])
    dy = abs(new_xy_cm[1] - last_xy_cm[1])
    return dx < box_cm and dy < box_cm
