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


class OutlineDepth:
    """Depth from the outline's scale against the camera's own approach: a point on the
    outline at the blob's equivalent radius a = sqrt(area / pi) (normalised units) from its
    centroid moves by da = zeta a tz T as the camera approaches at tz along its optical axis
    (the encoders' measured approach), so ``estimator`` (eqs 4.16-4.20 on that one point)
    sees only what the camera's own motion explains.  A flat object's outline keeps its
    size wherever it slides on the table (the image of a plane parallel to the image plane
    scales by f/Z alone), so the object's motion cannot read as depth; without an approach
    the update has no gain and the estimate holds."""

    def __init__(self, estimator: InverseDepthEstimator):
        self.estimator = estimator
        self.a_prev: float | None = None

    @property
    def depth(self) -> float:
        return self.estimator.depth

    def observe(self, a: float, tz: float, T: float) -> float:
        """One frame: the outline's equivalent radius ``a`` (normalised) after the camera
        approached at ``tz`` (the units of Z per s) for ``T`` s; returns 1/Z."""
        self.estimator.advance(tz * T)
        if self.a_prev is not None:
            self.estimator.update(self.a_prev, 0.0, [a - self.a_prev, 0.0], [0.0, 0.0, tz], np.zeros(3), T)
        self.a_prev = float(a)
        return self.estimator.zeta


class ScaleDepth:
    """Depth from the outline's size against the camera's own approach, by least squares.

    The object's radius R = a Z is constant while the camera approaches it by s (the
    encoders' travel along the optical axis since the start, + towards it), so its image's
    equivalent radius a (normalised) obeys 1 / a = Z_0 / R - s / R.  A thick object also
    shows its side away from the image centre: a wall of height h at the image distance
    rho (normalised) adds a band h rho / Z wide along half the outline, so a grows by the
    factor (1 + kappa rho), kappa = h / (pi R) (a 2 mm disk of 1.25 cm radius: 5%, 1% at the
    edge of the view), which the camera's own approach must not be confused with.  To first
    order 1 / a = alpha - beta s - gamma rho with theta = (Z_0 / R, 1 / R, kappa Z_0 / R):
    linear in theta, estimated by a Kalman filter on that constant (recursive least
    squares), and Z = alpha / beta - s.
    Every frame is compared with every other, so the radius's frame noise does not
    accumulate; a flat object sliding on the table keeps its size, so its motion cannot read
    as depth; until the camera has approached, the prior ``z0`` stands.

    ``rel_noise``: the radius's relative standard deviation per frame; ``rel_p0``: the
    prior's relative standard deviation on 1 / R; ``kappa_p0``: the prior's on kappa."""

    def __init__(self, z0: float, rel_noise: float, rel_p0: float = 0.5, kappa_p0: float = 0.2):
        self.z0, self.rel_noise = float(z0), float(rel_noise)
        self.rel_p0, self.kappa_p0 = float(rel_p0), float(kappa_p0)
        self.theta: np.ndarray | None = None
        self.P: np.ndarray | None = None
        self.s = 0.0

    @property
    def depth(self) -> float:
        if self.theta is None or not self.theta[1] > 0:
            return self.z0
        return float(self.theta[0] / self.theta[1] - self.s)

    def observe(self, a: float, s: float, rho: float = 0.0) -> float:
        """One frame: equivalent radius ``a`` (normalised) at the image distance ``rho``
        (normalised) from the principal point, after the camera's total approach ``s`` (the
        units of Z) since the first frame; returns the depth now."""
        self.s = float(s)
        y = 1.0 / float(a)
        r = (self.rel_noise * y) ** 2  # var(1/a) = (sigma_a / a)^2 / a^2
        H = np.array([1.0, -self.s, -float(rho)])
        if self.theta is None:  # the first frame: 1/R from the prior depth, Z_0/R from the frame
            beta = y / self.z0
            self.theta = np.array([y + beta * self.s, beta, 0.0])
            prior = np.diag([0.0, (self.rel_p0 * beta) ** 2, (self.kappa_p0 * y) ** 2])
            # alpha = y + beta s + gamma rho exactly at this frame, up to the frame's noise
            G = np.array([[0.0, self.s, float(rho)], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
            self.P = G @ prior @ G.T + np.diag([r, 0.0, 0.0])
            return self.depth
        S = float(H @ self.P @ H) + r
        K = self.P @ H / S
        self.theta = self.theta + K * (y - float(H @ self.theta))
        self.P = self.P - np.outer(K, H @ self.P)
        return self.depth
