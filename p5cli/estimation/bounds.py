"""Cramer-Rao lower bounds on the prediction error.

Images at times t_i with independent Gaussian centre noise of standard deviation sigma
(px, per axis).  For a motion model z(t) = f(t; p) with unknown parameters p, the
Fisher information is F = J^T J / sigma^2 (J = df/dp at the images), and any unbiased
estimate of the position at t* has covariance >= G F^-1 G^T with G = df/dp at t*.  The
bound on the RMS error magnitude is sqrt(trace) of that.

- linear (constant velocity): p = (x0, vx, y0, vy)
- circular (uniform, unknown centre, radius, phase and rate): p = (cx, cy, r, th0, w)
"""

from __future__ import annotations

import numpy as np

from .predictors import circle_jacobian


def _bound(J: np.ndarray, G: np.ndarray, sigma_px: float) -> float:
    F = J.T @ J / sigma_px ** 2
    C = G @ np.linalg.pinv(F) @ G.T
    return float(np.sqrt(np.trace(C)))


def crlb_linear(t_s, t_query_s: float, sigma_px: float) -> float:
    """RMS error bound (px) for constant-velocity motion seen at ``t_s``, predicted at ``t_query_s``."""
    t = np.asarray(t_s, dtype=float)
    one, zero = np.ones_like(t), np.zeros_like(t)
    J = np.vstack([np.column_stack([one, t, zero, zero]), np.column_stack([zero, zero, one, t])])
    G = np.array([[1.0, t_query_s, 0.0, 0.0], [0.0, 0.0, 1.0, t_query_s]])
    return _bound(J, G, sigma_px)


def crlb_circular(t_s, t_query_s: float, sigma_px: float, radius_px: float, omega_rad_s: float,
                  phase_rad: float = 0.0) -> float:
    """RMS error bound (px) for uniform circular motion (radius, rate, phase at t = 0)."""
    p = np.array([0.0, 0.0, radius_px, phase_rad, omega_rad_s])
    t = np.asarray(t_s, dtype=float)
    J = circle_jacobian(p, t)
    G = circle_jacobian(p, np.array([t_query_s]))
    return _bound(J, G, sigma_px)
