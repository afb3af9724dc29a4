"""The general discrete Kalman filter of Table 4.3 (thesis p. 77, after Sage and Melsa 1971).

Message model       x(j+1) = Phi x(j) + Gamma w(j) + B u(j)
Observation model   z(j)   = H x(j) + v(j) + y(j)            (y: a known bias)
Prior statistics    E w = w_mean, E v = v_mean, cov w = Vw, cov v = Vv,
                    cov(w(j), v(k)) = Vwv delta_jk, var x(0) = V0

One-stage prediction gain   Kp = Gamma Vwv Vv^-1
One-stage prediction        x(j+1|j) = Phi x(j|j) + Gamma w_mean + B u
                                       + Kp [z(j) - v_mean - y(j) - H x(j|j)]
A priori variance           V(j+1|j) = (Phi - Kp H) V(j|j) (Phi - Kp H)^T
                                       + Gamma Vw Gamma^T - Kp Vv Kp^T
Filter gain                 K(j+1) = V(j+1|j) H^T [H V(j+1|j) H^T + Vv]^-1
Filter                      x(j+1|j+1) = x(j+1|j) + K [z(j+1) - v_mean - y(j+1) - H x(j+1|j)]
A posteriori variance       V(j+1|j+1) = [I - K H] V(j+1|j)

During pure prediction (no measurements, and the thesis drops the noise term, p. 78)
the variance grows as V(k+1) = Phi V(k) Phi^T.
"""

from __future__ import annotations

import numpy as np


class GeneralKalman:
    """Table 4.3's filter with constant matrices.  ``x``, ``V``: the filtered estimate
    x(j|j) and its variance V(j|j) after the last ``update``."""

    def __init__(self, Phi, H, x0, V0, Gamma=None, B=None, Vw=None, Vv=None, Vwv=None, w_mean=None,
                 v_mean=None):
        self.Phi = np.atleast_2d(np.asarray(Phi, dtype=float))
        n = self.Phi.shape[0]
        self.H = np.atleast_2d(np.asarray(H, dtype=float))
        m = self.H.shape[0]
        self.Gamma = np.eye(n) if Gamma is None else np.atleast_2d(np.asarray(Gamma, dtype=float))
        p = self.Gamma.shape[1]
        self.B = None if B is None else np.atleast_2d(np.asarray(B, dtype=float))
        self.Vw = np.zeros((p, p)) if Vw is None else np.atleast_2d(np.asarray(Vw, dtype=float))
        self.Vv = np.eye(m) if Vv is None else np.atleast_2d(np.asarray(Vv, dtype=float))
        self.Vwv = np.zeros((p, m)) if Vwv is None else np.atleast_2d(np.asarray(Vwv, dtype=float))
        self.w_mean = np.zeros(p) if w_mean is None else np.asarray(w_mean, dtype=float)
        self.v_mean = np.zeros(m) if v_mean is None else np.asarray(v_mean, dtype=float)
        self.x = np.asarray(x0, dtype=float).reshape(n)
        self.V = np.atleast_2d(np.asarray(V0, dtype=float))
        # Kp = Gamma Vwv Vv^-1
        self.Kp = self.Gamma @ self.Vwv @ np.linalg.inv(self.Vv)
        self._last_z = None
        self._last_bias = np.zeros(m)

    def predict(self, u=None) -> np.ndarray:
        """One-stage prediction x(j+1|j) and the a priori variance; returns the prediction.
        The cross-covariance term uses the measurement of the last ``update`` (if any)."""
        x_pred = self.Phi @ self.x + self.Gamma @ self.w_mean
        if u is not None and self.B is not None:
            x_pred = x_pred + self.B @ np.atleast_1d(np.asarray(u, dtype=float))
        if self._last_z is not None:
            # + Kp [z(j) - v_mean - y(j) - H x(j|j)]
            x_pred = x_pred + self.Kp @ (self._last_z - self.v_mean - self._last_bias - self.H @ self.x)
        A = self.Phi - self.Kp @ self.H
        # V(j+1|j) = (Phi - Kp H) V (Phi - Kp H)^T + Gamma Vw Gamma^T - Kp Vv Kp^T
        self.V = A @ self.V @ A.T + self.Gamma @ self.Vw @ self.Gamma.T - self.Kp @ self.Vv @ self.Kp.T
        self.x = x_pred
        self._last_z = None
        return self.x.copy()

    def update(self, z, bias=None) -> np.ndarray:
        """Filter with measurement z(j+1) (known bias y(j+1)); returns x(j+1|j+1)."""
        z = np.atleast_1d(np.asarray(z, dtype=float))
        bias = np.zeros_like(z) if bias is None else np.atleast_1d(np.asarray(bias, dtype=float))
        S = self.H @ self.V @ self.H.T + self.Vv
        # K = V H^T [H V H^T + Vv]^-1
        K = np.linalg.solve(S.T, (self.V @ self.H.T).T).T
        # x(j+1|j+1) = x(j+1|j) + K [z - v_mean - y - H x(j+1|j)]
        self.x = self.x + K @ (z - self.v_mean - bias - self.H @ self.x)
        # V(j+1|j+1) = [I - K H] V(j+1|j)
        self.V = (np.eye(len(self.x)) - K @ self.H) @ self.V
        self._last_z, self._last_bias = z, bias
        return self.x.copy()


def constant_velocity(dt: float, accel_std: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(Phi, Gamma, Vw, H) of a 1-D constant-velocity model, state (position, velocity),
    sampled every ``dt`` s, driven by white acceleration of standard deviation
    ``accel_std`` held over each interval (Gamma = (dt^2/2, dt))."""
    Phi = np.array([[1.0, dt], [0.0, 1.0]])
    Gamma = np.array([[dt * dt / 2.0], [dt]])
    Vw = np.array([[accel_std ** 2]])
    H = np.array([[1.0, 0.0]])
    return Phi, Gamma, Vw, H


def prediction_variance(V: np.ndarray, Phi_T: np.ndarray) -> np.ndarray:
    """V(k+T) = Phi(T) V Phi(T)^T: the variance after a pure prediction (p. 78)."""
    return Phi_T @ V @ Phi_T.T
