"""The P-5 loaded into a PyBullet client from its generated URDF, and the motors' rotor
inertias that the geared plant needs (``[play] rotor_inertia_ratio``)."""

from __future__ import annotations

import functools
import os
import tempfile

from ._quiet import quiet_fds

from ..kinematics import home_joints
from .arm import movable_joints
from ..lazy import lazy_module
from .spec import PlantSpec
from .urdf import ARM_JOINTS, write_p5_urdf

pb = lazy_module("pybullet", __name__, "pb", quiet_fds)
bullet_client = lazy_module("pybullet_utils.bullet_client", __name__, "bullet_client", quiet_fds)


def load_p5(bc: bullet_client.BulletClient, spec: PlantSpec, gripper: bool, rotor_inertia=None) -> int:
    """The P-5's URDF (``urdf.p5_urdf``) loaded into ``bc``; its body id."""
    fd, path = tempfile.mkstemp(suffix=".urdf", prefix="p5_")
    os.close(fd)
    try:
        write_p5_urdf(spec, path, gripper, rotor_inertia)
        return bc.loadURDF(path, [0, 0, 0], useFixedBase=True, flags=pb.URDF_USE_INERTIA_FROM_FILE)
    finally:
        os.unlink(path)


@functools.lru_cache(maxsize=64)
def rotor_inertias(spec: PlantSpec, gripper: bool) -> tuple[float, ...]:
    """Each motor's rotor inertia through its gear, kg m^2: ``[play] rotor_inertia_ratio``
    times its link's inertia at home (the mass matrix's diagonal at that joint: the link and
    all it carries, the bracket and the hand included).  Computed once per plant, in a
    client of its own, on the arm without rotors (they sit in the base and change no link's)."""
    with quiet_fds():
        bc = bullet_client.BulletClient(connection_mode=pb.DIRECT)
    try:
        robot = load_p5(bc, spec, gripper)
        movable = movable_joints(bc, robot)
        names = [bc.getJointInfo(robot, j)[1].decode() for j in movable]
        q = [0.0] * len(movable)
        for name, v in zip(ARM_JOINTS, home_joints(spec.geometry.home_xyz_cm)):
            q[names.index(name)] = float(v)
        M = bc.calculateMassMatrix(robot, q)
        return tuple(float(r) * float(M[names.index(n)][names.index(n)])
                     for n, r in zip(ARM_JOINTS, spec.play.rotor_inertia_ratio))
    finally:
        bc.disconnect()
