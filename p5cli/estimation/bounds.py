"""Lower bounds on the interception error of a look, under the noise the plant makes.

A look gives n centres per image axis at times t_i (s, the last image at 0); each centre's
error e_i (centre minus the calibrated pixel of the object's true place) has second
moments S = E[e e^T] (px^2), and the trial's final error, had the arm been sent to the
object's true place, is e_f, with k = E[e e_f] and s_ff = E[e_f^2].  A predictor that
extrapolates its model's fit T s ahead misses the true place by a^T e (+ a bias when its
model does not hold the motion), and its final error is e_f - a^T e: the arm's own error
and the final snap's, less the part of them the look's error shares (an arm that sags the
same way at home and at the target puts both off alike, so they cancel: the eye-in-hand
point).  Over predictors linear in the centres and unbiased for a model (X^T a = g: X the
model's regressors at the images, g at T), the smallest mean square is universal
kriging's (``gls.kriging_mse``)

    s_ff - k^T S^-1 k + (g - X^T S^-1 k)^T (X^T S^-1 X)^-1 (g - X^T S^-1 k),

and with k = 0, s_ff = 0 it is the prediction's own error, the generalised least-squares
variance g^T (X^T S^-1 X)^-1 g (the model's Cramer-Rao bound under S for Gaussian noise).

The families (``FAMILIES``): constant velocity (1, t per axis: the thesis's estimator and
the cv filter), constant acceleration (1, t, t^2) and uniform circular motion (centre,
radius, phase, rate; linearised at the truth, and on a straight line at zero curvature:
1, t along the line, 1, t, t^2 across it).  A family that does not hold the motion (a
line on the circle) adds the bias of its weights on the noise-free track, averaged over
the circle's phase, which the trials draw uniformly.  A look's bound is the smallest over
the families.  Noise per axis is ``(S, k, s_ff)``.

The plant's rare gross images (``gate``) are left out by ``oracle_bound``: the bound of a
predictor told which images are gross, which a predictor that must find them itself can
approach but not pass; the moments are then those of the looks without one.

``crlb_linear`` and ``crlb_circular`` are the white-noise special case (S = sigma^2 I,
k = 0), the bound this project used before the noise inside a look was measured.
"""

from __future__ import annotations

import numpy as np

from .gls import joint_variance, kriging_mse, polynomial
from .predictors import circle_jacobian

#: The model families a bound ranges over, and their polynomial order per axis.
FAMILIES = ("cv", "ca", "circle")
_ORDER = {"cv": 1, "ca": 2}
#: Phases over which a circle's errors are averaged (the trials draw the phase uniformly).
PHASES = 64


def prediction_only(S) -> tuple:
    """The noise of an axis for the prediction's own error: (S, k = 0, s_ff = 0)."""
    S = np.asarray(S, dtype=float)
    return S, np.zeros(len(S)), 0.0


def _polynomial_mse(order: int, t, T: float, noise, truth=None, truth_at_query=None) -> float:
    S, k, sff = noise
    return kriging_mse(polynomial(t, order), S, k, sff, polynomial([T], order)[0], truth, truth_at_query)


def family_error(family: str, motion: str, t_s, T_s: float, nx, ny, radius_px: float = 0.0,
                 omega_rad_s: float = 0.0) -> tuple[float, float]:
    """(mean square error, of which the bias^2), px^2 summed over both axes, of
    ``family``'s best linear unbiased prediction ``T_s`` after the last of the images at
    ``t_s`` on ``motion`` ("linear-x", "linear-y" or "circular", of ``radius_px`` at
    ``omega_rad_s``), the axes' noises ``nx``, ``ny`` = (S, k, s_ff)."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    if family not in FAMILIES:
        raise ValueError(f"unknown model family {family!r}; choose from {', '.join(FAMILIES)}")
    if motion in ("linear-x", "linear-y"):
        if family == "circle":  # linearised at zero curvature: a parabola across the line
            along, across = (nx, ny) if motion == "linear-x" else (ny, nx)
            return _polynomial_mse(1, t, T_s, along) + _polynomial_mse(2, t, T_s, across), 0.0
        k = _ORDER[family]
        return _polynomial_mse(k, t, T_s, nx) + _polynomial_mse(k, t, T_s, ny), 0.0
    if motion != "circular":
        raise ValueError(f"unknown motion {motion!r}")
    phases = np.arange(PHASES) * 2 * np.pi / PHASES
    if family == "circle":
        n = len(t)
        S = np.block([[nx[0], np.zeros((n, n))], [np.zeros((n, n)), ny[0]]])
        K = np.zeros((2 * n, 2))
        K[:n, 0], K[n:, 1] = nx[1], ny[1]
        Sff = np.diag([nx[2], ny[2]])
        mse = [kriging_mse(circle_jacobian(p, t), S, K, Sff, circle_jacobian(p, np.array([T_s])).T)
               for p in ([0.0, 0.0, radius_px, ph, omega_rad_s] for ph in phases)]
        return float(np.mean(mse)), 0.0
    k = _ORDER[family]
    noisy = _polynomial_mse(k, t, T_s, nx) + _polynomial_mse(k, t, T_s, ny)
    total = []
    for ph in phases:
        a, aq = ph + omega_rad_s * t, ph + omega_rad_s * T_s
        total.append(_polynomial_mse(k, t, T_s, nx, radius_px * np.cos(a), radius_px * np.cos(aq))
                     + _polynomial_mse(k, t, T_s, ny, radius_px * np.sin(a), radius_px * np.sin(aq)))
    mse = float(np.mean(total))
    return mse, mse - noisy


def look_bound(motion: str, t_s, T_s: float, nx, ny, radius_px: float = 0.0, omega_rad_s: float = 0.0,
               families=FAMILIES) -> dict:
    """The smallest over ``families`` of the mean square error (px^2): ``{"family", "mse",
    "bias2"}`` of the family that gives it."""
    best = None
    for f in families:
        mse, bias2 = family_error(f, motion, t_s, T_s, nx, ny, radius_px, omega_rad_s)
        if best is None or mse < best["mse"]:
            best = {"family": f, "mse": mse, "bias2": bias2}
    return best


def oracle_bound(motion: str, t_s, T_s: float, nx, ny, patterns: dict, radius_px: float = 0.0,
                 omega_rad_s: float = 0.0, families=FAMILIES) -> dict:
    """``look_bound`` for an oracle that knows each look's gross images (``gate.gross_images``)
    and leaves them out: ``patterns`` maps the tuple of image indices left out to the share
    of looks that lose them (``()``: the whole look), the noises ``nx``, ``ny`` are those
    of the looks without a gross image, and a family's mean square is its sub-looks'
    mean squares averaged with those shares; the smallest over ``families``."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    total = sum(patterns.values())
    best = None
    for f in families:
        mse = bias2 = 0.0
        for out, share in patterns.items():
            keep = np.setdiff1d(np.arange(len(t)), np.asarray(out, dtype=int))
            sub = [(np.asarray(S)[np.ix_(keep, keep)], np.asarray(k)[keep], sff) for S, k, sff in (nx, ny)]
            m, b = family_error(f, motion, t[keep], T_s, sub[0], sub[1], radius_px, omega_rad_s)
            mse += share / total * m
            bias2 += share / total * b
        if best is None or mse < best["mse"]:
            best = {"family": f, "mse": mse, "bias2": bias2}
    return best


def rate_identified(t_s, Sx, Sy, radius_px: float, omega_rad_s: float, within: float = 0.5) -> bool:
    """Whether the look identifies a circle's rate: its linearised standard error (the
    Fisher information of all five parameters under Sx, Sy, averaged over the phase) under
    ``within`` times the rate.  Three images do not (five parameters from six numbers,
    the curvature read against the fast noise alone), and there the linearised bound of
    the circle is no bound: the fit's error is dominated by the nonlinearity."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    se = []
    for ph in np.arange(PHASES) * 2 * np.pi / PHASES:
        p = np.array([0.0, 0.0, radius_px, ph, omega_rad_s])
        G = np.zeros((1, 5))
        G[0, 4] = 1.0
        se.append(float(joint_variance(circle_jacobian(p, t), Sx, Sy, G)[0, 0]))
    return bool(np.sqrt(np.mean(se)) < within * abs(omega_rad_s))


def crlb_linear(t_s, t_query_s: float, sigma_px: float) -> float:
    """RMS error bound (px) for constant-velocity motion seen at ``t_s`` with white noise
    of ``sigma_px`` per axis, predicted at ``t_query_s``."""
    S = sigma_px ** 2 * np.eye(len(np.asarray(t_s).reshape(-1)))
    return float(np.sqrt(2 * _polynomial_mse(1, t_s, t_query_s, prediction_only(S))))


def crlb_circular(t_s, t_query_s: float, sigma_px: float, radius_px: float, omega_rad_s: float,
                  phase_rad: float = 0.0) -> float:
    """RMS error bound (px) for uniform circular motion (radius, rate, phase at t = 0)
    with white noise of ``sigma_px`` per axis."""
    t = np.asarray(t_s, dtype=float).reshape(-1)
    S = sigma_px ** 2 * np.eye(len(t))
    p = np.array([0.0, 0.0, radius_px, phase_rad, omega_rad_s])
    C = joint_variance(circle_jacobian(p, t), S, S, circle_jacobian(p, np.array([t_query_s])))
    return float(np.sqrt(np.trace(C)))
