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


def stream_twist(plant, q_cmd: np.ndarray, v_base_cm_s, T: float) -> np.ndarray:
    """Turn a camera-down translation (base frame, cm/s) into joint rates through the arm's
    Jacobian, integrate them over ``T`` s into the next joint target and stream it to the
    drive; returns the new target.  UnreachableError if it leaves the joint limits."""
    from ..kinematics import check_joint_limits, joint_rates

    q_new = np.asarray(q_cmd, dtype=float) + T * joint_rates(q_cmd, v_base_cm_s)
    check_joint_limits(q_new)
    plant.command(q_new)
    return q_new
