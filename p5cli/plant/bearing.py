"""The link side of each joint: the Coulomb friction of its output bearing and seals.

The encoders sit on the motors (thesis p. 59), so with gears (plant.toml [play]) each link
hangs on its gear's teeth and, inside the backlash, on nothing else: without friction an
unloaded link (the base's vertical axis above all) coasts through its dead band for
seconds after a move, and a still disk's image moves inside a look that follows it.  A
real arm's link turns on a preloaded bearing behind a shaft seal, whose friction torque
does not depend on speed (Coulomb) and holds the link where it stops.

Each link joint ``i`` gets a friction torque of at most

    tau_f,i = arm.bearing_friction_frac * controller.torque_limit_Nm[i]

against its motion, and sticks while the torque on it stays below that: PyBullet's
velocity motor at a target of zero speed with its force bounded by ``tau_f,i``, a
constraint solved with the rest of the step (exact stiction, no stiff smoothing of
sign(qdot)).  The viscous part of the bearing is ``arm.joint_damping_Nms`` (the URDF's
joint damping).  The drive's torques (``p5cli.plant.arm``) act beside it: the velocity
loop's integrator takes up the friction a move has to overcome, as a real drive's does.

A fraction of the rated torque is how drive makers state a bearing's and seal's loss; the
admissible range and its reason are in plant.toml's [ranges].
"""

from __future__ import annotations

from ..lazy import lazy_module
from ._quiet import quiet_fds
from .spec import PlantSpec

pb = lazy_module("pybullet", __name__, "pb", quiet_fds)


def bearing_torques_Nm(spec: PlantSpec) -> list[float]:
    """Each link's Coulomb friction torque, N m: the bearing's fraction of the joint's torque limit."""
    frac = float(spec.arm.bearing_friction_frac)
    return [frac * float(t) for t in spec.controller.torque_limit_Nm]


def apply_bearing_friction(bc, robot: int, link_idx: list[int], spec: PlantSpec) -> list[float]:
    """Put each link joint's bearing friction on it (PyBullet keeps a joint's motor settings
    until they are set again, so once after the drive has switched the default motors off);
    returns the torques, N m.  At a fraction of 0 the joints stay free."""
    torques = bearing_torques_Nm(spec)
    bc.setJointMotorControlArray(robot, list(link_idx), pb.VELOCITY_CONTROL,
                                 targetVelocities=[0.0] * len(link_idx), forces=torques)
    return torques
