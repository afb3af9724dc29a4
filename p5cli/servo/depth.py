"""On-line inverse-depth estimation per feature (the servoing paper's eqs 4.14-4.20).

With zeta = 1/Z the measured displacement of a feature over one period is
dy(k) = zeta(k) h(k-d) + g(k-d) + noise, where h = T [x tz - tx, y tz - ty] is the
translation's part per unit inverse depth and g = T L_rot r the rotation's (known).
A scalar Kalman recursion estimates zeta:

    prediction   zeta-(k) = zeta+(k-1),   p-(k) = p+(k-1) + s
    gain         K(k) = p-(k) h^T [h p-(k) h^T + N]^-1
    update       zeta+(k) = zeta-(k) + K(k) [dy(k) - g - zeta-(k) h],   p+(k) = (1 - K h) p-(k)
"""

from __future__ import annotations

import numpy as np


class InverseDepthEstimator:
    """One feature's 1/Z (1/m or 1/cm: the units of the translations given)."""

    def __init__(self, zeta0: float, p0: float, s: float = 0.0, noise: float = 1e-6):
        self.zeta, self.p, self.s = float(zeta0), float(p0), float(s)
        self.N = np.eye(2) * float(noise)

    @property
    def depth(self) -> float:
        return 1.0 / self.zeta if self.zeta > 0 else np.inf

    def advance(self, approach: float) -> float:
        """Carry the estimate through a known approach of the camera along its optical axis
        by ``approach`` (the units of Z; + towards the feature): Z- = Z+ - approach, with p
        scaled by (dzeta-/dzeta+)^2.  The paper's prediction keeps zeta (a random walk),
        which lags a fast approach (Z falls five-fold in a grasp's 3-s reach); the encoders
        measure the camera's own travel, so the grasp loop uses it here."""
        if not self.zeta > 0:
            return self.zeta
        z_new = 1.0 / self.zeta - float(approach)
        if z_new <= 0:
            return self.zeta  # the feature would be behind the camera: keep the estimate, the update will correct it
        zeta_new = 1.0 / z_new
        self.p *= (zeta_new / self.zeta) ** 4  # d(1/(1/zeta - a))/dzeta = (zeta-/zeta+)^2
        self.zeta = zeta_new
        return self.zeta

    def update(self, x: float, y: float, dy, t, r, T: float) -> float:
        """One period: the feature was at normalised (x, y) and moved by ``dy`` (2,) while
        the camera had translation ``t`` (3,) and rotation ``r`` (3,) for ``T`` s."""
        t = np.asarray(t, dtype=float)
        r = np.asarray(r, dtype=float)
        h = T * np.array([x * t[2] - t[0], y * t[2] - t[1]])
        g = T * np.array([x * y * r[0] - (1 + x * x) * r[1] + y * r[2],
                          (1 + y * y) * r[0] - x * y * r[1] - x * r[2]])
        # prediction
        p_minus = self.p + self.s
        # K = p- h^T [h p- h^T + N]^-1
        S = p_minus * np.outer(h, h) + self.N
        K = p_minus * h @ np.linalg.inv(S)
        # update
        self.zeta = self.zeta + float(K @ (np.asarray(dy, dtype=float) - g - self.zeta * h))
        self.p = float((1.0 - K @ h) * p_minus)
        return self.zeta
