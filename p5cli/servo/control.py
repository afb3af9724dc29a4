"""The control law (the servoing paper's eq 4.13) and its stability measure.

With features y(k), desired y_des, J = T L (the per-period Jacobian) and delay d:

    u(k) = -(J^T G_w J + G_l)^-1 J^T G_w { [y(k) - y_des] + sum_{m=1}^{d-1} J(k-m) u(k-m) }

minimising the weighted error d periods ahead plus G_l's cost on the command.  For
d = 1 the error evolves as e(k+1) = (I - J M) e(k), M = (J^T G_w J + G_l)^-1 J^T G_w,
and decays when ||I - J M||_2 < 1.
"""

from __future__ import annotations

from collections import deque

import numpy as np


def stability_measure(J: np.ndarray, Gw: np.ndarray, Gl: np.ndarray, on_range: bool = False) -> float:
    """||I - J M||_2 with M = (J^T G_w J + G_l)^-1 J^T G_w.

    With more feature coordinates than motions (2N > dof) the error has a part no motion
    can change (outside the range of J), where I - J M is the identity, so the norm is 1;
    ``on_range=True`` measures the contraction of the part the law acts on."""
    M = np.linalg.solve(J.T @ Gw @ J + Gl, J.T @ Gw)
    A = np.eye(J.shape[0]) - J @ M
    if on_range:
        Q, _ = np.linalg.qr(J)
        A = A @ Q
    return float(np.linalg.norm(A, 2))


class ControlLaw:
    """Eq 4.13 with memory of the last d - 1 commands and their Jacobians."""

    def __init__(self, Gw: np.ndarray, Gl: np.ndarray, delay: int = 1):
        if delay < 1:
            raise ValueError(f"the delay d is at least 1 period, got {delay}")
        self.Gw, self.Gl, self.d = np.asarray(Gw, float), np.asarray(Gl, float), int(delay)
        self.history: deque = deque(maxlen=self.d - 1)

    def command(self, y, y_des, J: np.ndarray) -> np.ndarray:
        e = np.asarray(y, dtype=float).reshape(-1) - np.asarray(y_des, dtype=float).reshape(-1)
        # + sum_{m=1}^{d-1} J(k-m) u(k-m): the commands already sent but not yet seen (when the
        # feature set has changed since, the current J stands in for the old one)
        for J_old, u_old in self.history:
            e = e + (J_old if J_old.shape == J.shape else J) @ u_old
        A = J.T @ self.Gw @ J + self.Gl
        u = -np.linalg.solve(A, J.T @ self.Gw @ e)
        if self.d > 1:
            self.history.append((J, u))
        return u


#: R_base_cam of a camera pointing down with its x along base x (camera y = -base y, z = -base z).
DOWN = np.diag([1.0, -1.0, -1.0])


class TargetMotion:
    """The target's own motion on the table, for the feed-forward law: each frame places the
    target in the base frame from the camera's position (the encoders) and the feature's
    normalised coordinates at the estimated depth (camera x = base x, y = -base y, so
    p = p_cam + Z (x, -y)), and a Kalman filter per base axis on position, velocity and
    acceleration (a white-noise jerk of intensity ``q``, (cm/s^3)^2 s; a measured position's
    noise ``r``, cm^2) estimates its velocity.  A constant velocity is followed without
    lag and a turning one (the circle's) with its rate of change.  What the encoders miss
    of the camera's motion (the mount's ring after a move) enters as position noise, so it
    is filtered rather than differentiated.  The feed-forward command is the target's
    velocity itself: a camera moving with the target keeps it still in the image
    (Chaumette and Hutchinson's moving-target term, L_t u = -(target's image velocity), is
    this at the feature's depth)."""

    def __init__(self, q: float, r: float):
        self.q, self.r = float(q), float(r)
        self.x: np.ndarray | None = None  # per base axis (rows): position cm, velocity cm/s, acceleration cm/s^2
        self.P: np.ndarray | None = None

    def velocity(self, ahead: float = 0.0) -> np.ndarray:
        """The target's base-frame (x, y) velocity, cm/s, predicted ``ahead`` s on (the loop's
        delay); zero before the first frame."""
        if self.x is None:
            return np.zeros(2)
        return self.x[:, 1] + float(ahead) * self.x[:, 2]

    def camera_command(self, ahead: float = 0.0, R_base_cam=DOWN) -> np.ndarray:
        """The feed-forward camera velocity (tx, ty) in camera axes, cm/s (``R_base_cam``:
        the camera's orientation, by default pointing down with x = base x)."""
        v = self.velocity(ahead)
        return (np.asarray(R_base_cam, dtype=float).T @ np.array([v[0], v[1], 0.0]))[:2]

    @staticmethod
    def _model(T: float, q: float) -> tuple[np.ndarray, np.ndarray]:
        F = np.array([[1.0, T, T * T / 2.0], [0.0, 1.0, T], [0.0, 0.0, 1.0]])
        Q = q * np.array([[T ** 5 / 20.0, T ** 4 / 8.0, T ** 3 / 6.0],
                          [T ** 4 / 8.0, T ** 3 / 3.0, T ** 2 / 2.0],
                          [T ** 3 / 6.0, T ** 2 / 2.0, T]])
        return F, Q

    def coast(self, T: float) -> np.ndarray:
        """A frame whose placement is not to be trusted (the object cut by the image's
        edge): the motion predicted ``T`` s on without a measurement."""
        if self.x is not None:
            self._predict(T)
        return self.velocity()

    def _predict(self, T: float) -> None:
        F, Q = self._model(T, self.q)
        for i in range(2):
            self.x[i] = F @ self.x[i]
            self.P[i] = F @ self.P[i] @ F.T + Q

    def update(self, p_cam_xy, xy_norm, Z: float, T: float, R_base_cam=DOWN) -> np.ndarray:
        """One frame: the camera at base ``p_cam_xy`` (cm) with orientation ``R_base_cam``
        saw the feature at normalised ``xy_norm`` at depth ``Z`` (cm), ``T`` s after the
        last frame; returns the velocity."""
        ray = np.asarray(R_base_cam, dtype=float) @ np.array([xy_norm[0], xy_norm[1], 1.0])
        z = np.asarray(p_cam_xy, dtype=float)[:2] + float(Z) * ray[:2]
        if self.x is None:
            self.x = np.stack([[z[0], 0.0, 0.0], [z[1], 0.0, 0.0]])
            big = 1.0e4
            self.P = np.stack([np.diag([self.r, big, big])] * 2)
            return self.velocity()
        self._predict(T)
        for i in range(2):
            P = self.P[i]
            k = P[:, 0] / (P[0, 0] + self.r)
            self.x[i] = self.x[i] + k * (z[i] - self.x[i][0])
            self.P[i] = P - np.outer(k, P[0])
        return self.velocity()


class FrameGap:
    """A closed loop's tolerance of frames without its target (dropped, spoilt, hidden):
    ``missed()`` counts one more in a row and says whether the run is now lost (more than
    ``limit``); ``seen()`` resets the count.  In between the drive keeps its last target."""

    def __init__(self, limit: int):
        self.limit, self.run = int(limit), 0

    def missed(self) -> bool:
        self.run += 1
        return self.run > self.limit

    def seen(self) -> None:
        self.run = 0


def stream_twist(plant, q_cmd: np.ndarray, v_base_cm_s, T: float, w_base_rad_s=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Turn a camera-down twist (base frame: translation cm/s, rotation rad/s, with the
    camera pointing down only a turn about the vertical) into joint rates through the arm's
    Jacobian, integrate them over ``T`` s into the next joint target and stream it to the
    drive; returns the new target.  UnreachableError if it leaves the joint limits."""
    from ..kinematics import check_joint_limits, joint_rates

    q_new = np.asarray(q_cmd, dtype=float) + T * joint_rates(q_cmd, v_base_cm_s, w_base_rad_s)
    check_joint_limits(q_new)
    plant.command(q_new)
    return q_new
