"""A URDF of the P-5 generated from the DH table (thesis Table 3.1).

Paul's A_i = Rot(z, th_i) F_i with the fixed part F_i = Trans(z, d_i) Trans(x, a_i)
Rot(x, alpha_i).  A URDF joint applies its fixed origin first and its rotation last, so
the chain is written as

    joint i: parent = URDF link i-1, origin = F_{i-1}, axis z  ->  URDF link i

and URDF link i's frame is DH frame i-1 turned by th_i.  A fixed joint with origin F_5
(d5 along z) then gives the link ``link5`` whose frame *is* DH frame 5, the frame of the
thesis's T05.  Two small revolute joints (``mount_x``, ``mount_y``) carry the camera-plus-
laser bracket; the plant drives them as a spring-damper (the compliant mount).

With gears (``[play] model = "gear"``) five more revolute joints, ``rotor1`` ... ``rotor5``,
each a disk on a vertical axle fixed in the base, below the floor and without collision or
visual shapes: the motors' rotors as the gears see them.  The base never moves, so only
each disk's inertia about its own axle acts; the plant couples rotor i to joint i through
the gear (``p5cli.plant.arm``).  A rotor's inertia through its gear, J_rotor N^2, is large
about its axle only, which no solid on an arm link could represent: hence the base.

Masses and inertias: uniform solid cylinders of the DH lengths and the radii in
``experiments/plant.toml`` ([arm]); see the reasons there.  Lengths in the URDF are in
metres (PyBullet's unit); the thesis's centimetres are converted here and nowhere else
in this module.
"""

from __future__ import annotations

import math
from pathlib import Path

from ..kinematics import JOINT_LIMITS_RAD, dh_table
from .spec import PlantSpec

M_PER_CM = 0.01

#: URDF joint names in PyBullet joint-index order (fixed joints included).
ARM_JOINTS = ("joint1", "joint2", "joint3", "joint4", "joint5")
MOUNT_JOINTS = ("mount_x", "mount_y")
#: The two-finger gripper's prismatic joints (only in ``p5_urdf(..., gripper=True)``).
FINGER_JOINTS = ("finger_left", "finger_right")
FINGER_LINKS = ("finger_left_link", "finger_right_link")
#: With gears (plant.toml [play] model = "gear"): the five motors' rotors, each on its own
#: axle in the base (see ``p5_urdf``).
ROTOR_JOINTS = ("rotor1", "rotor2", "rotor3", "rotor4", "rotor5")
LINK5_NAME = "link5"
BRACKET_NAME = "bracket"


def _cyl_inertia(m: float, r: float, length: float) -> tuple[float, float, float]:
    """(ixx, iyy, izz) of a solid cylinder along its own z axis, kg m^2."""
    trans = m * (3 * r * r + length * length) / 12.0
    return trans, trans, 0.5 * m * r * r


def _f(x: float) -> str:
    return f"{x:.9g}"


def _origin(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> str:
    return (f'<origin xyz="{" ".join(_f(v) for v in xyz)}" '
            f'rpy="{" ".join(_f(v) for v in rpy)}"/>')


def _link(name: str, mass: float, inertia, com=(0, 0, 0), rpy=(0, 0, 0),
          geometry: str | None = None, colour: str = "0.9 0.5 0.1 1", collision: bool = True) -> str:
    ixx, iyy, izz = inertia
    parts = [f'  <link name="{name}">',
             f'    <inertial>{_origin(com, rpy)}<mass value="{_f(mass)}"/>'
             f'<inertia ixx="{_f(ixx)}" iyy="{_f(iyy)}" izz="{_f(izz)}" ixy="0" ixz="0" iyz="0"/></inertial>']
    if geometry:
        parts.append(f'    <visual>{_origin(com, rpy)}<geometry>{geometry}</geometry>'
                     f'<material name="{name}_mat"><color rgba="{colour}"/></material></visual>')
        if collision:
            parts.append(f'    <collision>{_origin(com, rpy)}<geometry>{geometry}</geometry></collision>')
    parts.append("  </link>")
    return "\n".join(parts)


def _joint(name: str, kind: str, parent: str, child: str, xyz, rpy, axis=(0, 0, 1),
           limit: tuple[float, float] | None = None, damping: float = 0.0) -> str:
    s = [f'  <joint name="{name}" type="{kind}">', f"    <parent link=\"{parent}\"/><child link=\"{child}\"/>",
         f"    {_origin(xyz, rpy)}"]
    if kind != "fixed":
        s.append(f'    <axis xyz="{" ".join(_f(v) for v in axis)}"/>')
        if kind != "continuous":  # a continuous joint has no travel limits (and no limit constraint)
            lo, hi = limit if limit else (-math.pi, math.pi)
            s.append(f'    <limit lower="{_f(lo)}" upper="{_f(hi)}" effort="1000" velocity="10"/>')
        s.append(f'    <dynamics damping="{_f(damping)}" friction="0"/>')
    s.append("  </joint>")
    return "\n".join(s)


def _gripper(spec: PlantSpec) -> list[str]:
    """Two fingers hanging from link 5 (z down the approach), one each side along link-5 y,
    closing towards the axis on prismatic joints (0 = open, ``open_half_gap_cm`` = shut).
    Dark like the table, so the input LUT never sees them."""
    g = spec.gripper
    L, w, t = (v * M_PER_CM for v in (g.finger_length_cm, g.finger_width_cm, g.finger_thickness_cm))
    gap = g.open_half_gap_cm * M_PER_CM
    m = float(g.finger_mass_kg)
    ixx = m * (t * t + L * L) / 12.0
    iyy = m * (w * w + L * L) / 12.0
    izz = m * (w * w + t * t) / 12.0
    out = []
    for name, link, side in zip(FINGER_JOINTS, FINGER_LINKS, (1.0, -1.0)):
        out.append(_link(link, m, (ixx, iyy, izz), com=(0, 0, L / 2),
                         geometry=f'<box size="{_f(w)} {_f(t)} {_f(L)}"/>', colour="0.08 0.08 0.08 1"))
        out.append(_joint(name, "prismatic", LINK5_NAME, link, (0.0, side * (gap + t / 2), 0.0), (0, 0, 0),
                          axis=(0.0, -side, 0.0), limit=(0.0, gap), damping=float(g.finger_damping_Ns_m)))
    return out


def _rotors(inertia) -> list[str]:
    """The five rotors (disks on vertical axles in the base, 1 m below the floor's reach)."""
    out = []
    for i, (name, J) in enumerate(zip(ROTOR_JOINTS, inertia)):
        link = f"{name}_disk"
        out.append(_link(link, 1.0, (0.6 * J, 0.6 * J, J)))  # a thick disk (a thin one, J/2, sits on the
                                                               # inertia triangle inequality's edge)
        out.append(_joint(name, "continuous", "base_link", link, (0.0, 0.3 * i, -3.0), (0, 0, 0)))
    return out


def p5_urdf(spec: PlantSpec, gripper: bool = False, rotor_inertia=None) -> str:
    """The URDF text of the P-5 with its camera bracket, for ``spec``'s masses; with
    ``gripper`` also the two-finger hand of ``spec.gripper`` on link 5 (the grasp world);
    with ``rotor_inertia`` (five, kg m^2: the geared plant's) also the motors' rotors."""
    arm, mount = spec.arm, spec.mount
    masses = arm.link_mass_kg
    radii = [r * M_PER_CM for r in arm.link_radius_cm]
    damping = arm.joint_damping_Nms
    dh = dh_table()  # d5 = 0: link 5's frame at the wrist (kinematics.dh_table)
    out = ['<?xml version="1.0"?>', '<robot name="ge_p5">']
    # Frame 0: the base, at the table-top plane; the pedestal reaches down to the floor.
    ped_len = -spec.geometry.floor_z_cm * M_PER_CM
    ped_r = spec.geometry.pedestal_radius_cm * M_PER_CM
    out.append(_link("base_link", 0.0, (0, 0, 0), com=(0, 0, -ped_len / 2),
                     geometry=f'<cylinder radius="{_f(ped_r)}" length="{_f(ped_len)}"/>',
                     colour="0.3 0.3 0.3 1"))
    parent = "base_link"
    parent_fixed = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))  # F_0 = identity
    for i in range(5):
        alpha, a, d = dh[i]
        a_m, d_m = a * M_PER_CM, d * M_PER_CM
        m, r = masses[i], radii[i]
        name = f"link{i + 1}" if i < 4 else "wrist_roll"
        # The link's solid spans F_i: d along z, then a along x (in URDF link i's frame).
        if d_m > 0:
            geom_len, com, rpy = d_m, (0.0, 0.0, d_m / 2), (0.0, 0.0, 0.0)
        elif a_m > 0:
            geom_len, com, rpy = a_m, (a_m / 2, 0.0, 0.0), (0.0, math.pi / 2, 0.0)
        else:  # wrist housings: a short cylinder about the joint axis
            geom_len, com, rpy = 2 * r, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        out.append(_link(name, m, _cyl_inertia(m, r, geom_len), com=com, rpy=rpy,
                         geometry=f'<cylinder radius="{_f(r)}" length="{_f(geom_len)}"/>'))
        out.append(_joint(ARM_JOINTS[i], "revolute", parent, name, *parent_fixed,
                          limit=tuple(JOINT_LIMITS_RAD[i]), damping=damping[i]))
        parent = name
        parent_fixed = ((a_m, 0.0, d_m), (alpha, 0.0, 0.0))  # F_i as a URDF origin
    # F_5 (d5 along z): link5 is DH frame 5 exactly.
    out.append(_link(LINK5_NAME, 0.01, (1e-6, 1e-6, 1e-6)))
    out.append(_joint("flange", "fixed", parent, LINK5_NAME, *parent_fixed))
    # The compliant mount: tilt about link-5 x, then about y, then the bracket.
    out.append(_link("mount_gimbal", 0.05, (1e-5, 1e-5, 1e-5)))
    out.append(_joint("mount_x", "revolute", LINK5_NAME, "mount_gimbal", (0, 0, 0), (0, 0, 0),
                      axis=(1, 0, 0), limit=(-0.2, 0.2)))
    drop = mount.drop_cm * M_PER_CM
    mb = mount.bracket_mass_kg
    br = 0.04
    out.append(_link(BRACKET_NAME, mb, _cyl_inertia(mb, br, drop), com=(0, 0, drop / 2),
                     geometry=f'<cylinder radius="{_f(br)}" length="{_f(drop)}"/>',
                     colour="0.2 0.2 0.25 1", collision=False))
    out.append(_joint("mount_y", "revolute", "mount_gimbal", BRACKET_NAME, (0, 0, 0), (0, 0, 0),
                      axis=(0, 1, 0), limit=(-0.2, 0.2)))
    if gripper:  # after the mount
        out.extend(_gripper(spec))
    if rotor_inertia is not None:  # last: every other joint keeps its index
        out.extend(_rotors(rotor_inertia))
    out.append("</robot>")
    return "\n".join(out) + "\n"


def write_p5_urdf(spec: PlantSpec, path: str | Path, gripper: bool = False, rotor_inertia=None) -> Path:
    """Write ``p5_urdf(spec, gripper, rotor_inertia)`` to ``path`` and return it."""
    path = Path(path)
    path.write_text(p5_urdf(spec, gripper, rotor_inertia))
    return path
