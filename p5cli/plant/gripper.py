"""The two-finger hand on link 5 (the grasp world; ``[gripper]`` in plant.toml).

Two prismatic fingers in the URDF, velocity-driven under the motor's force limit
``grip_force_N``: closing, each stops where it touches and then squeezes with that force
(closing on contact, as the second source's hand).  Travel is cm from the open stop.
"""

from __future__ import annotations

from ._quiet import quiet_fds
from ..lazy import lazy_module

pb = lazy_module("pybullet", __name__, "pb", quiet_fds)

M_PER_CM = 0.01
CM_PER_M = 100.0


class Gripper:
    """The fingers of ``robot`` (joint indices ``finger_idx``) in the world of ``scene``."""

    def __init__(self, bc, robot: int, finger_idx: list[int], spec, scene):
        self.bc, self.robot, self.idx, self.g, self.scene = bc, robot, list(finger_idx), spec.gripper, scene
        for j in self.idx:
            bc.changeDynamics(robot, j, lateralFriction=float(self.g.finger_friction))

    def _drive(self, sign: float) -> None:
        self.bc.setJointMotorControlArray(self.robot, self.idx, pb.VELOCITY_CONTROL,
                                          targetVelocities=[sign * self.g.close_speed_cm_s * M_PER_CM] * 2,
                                          forces=[float(self.g.grip_force_N)] * 2)

    def open(self) -> None:
        """Drive both fingers out to their open stops."""
        self._drive(-1.0)

    def close(self) -> None:
        """Drive both fingers in at ``close_speed_cm_s``: they stop where they touch and
        squeeze with ``grip_force_N``."""
        self._drive(1.0)

    def travel_cm(self) -> tuple[float, float]:
        """How far each finger has closed from its open stop, cm (``open_half_gap_cm`` = shut)."""
        return tuple(s[0] * CM_PER_M for s in self.bc.getJointStates(self.robot, self.idx))

    def contacts(self) -> tuple[set, set]:
        """Per finger, what it touches: a set of "object", "carrier", "table" or "other"."""
        names = {self.scene.object: "object", self.scene.carrier: "carrier", self.scene.table: "table"}
        out = []
        for j in self.idx:
            hits = self.bc.getContactPoints(bodyA=self.robot, linkIndexA=j)
            out.append({names.get(c[2], "other") for c in hits if c[2] != self.robot})
        return out[0], out[1]
