"""The plant file's sections as typed, frozen values (``spec.camera.fps``).

One dataclass per ``plant.toml`` section; its fields are the section's keys, units in the
names, vectors as tuples.  The documented ``plant.toml`` gives each value, its reason and
its admissible range; these classes give each key its type and say which thesis page the
section models.  ``tests/test_plant_sections.py`` holds the two in step: the same
sections, the same keys, values of the declared types.

A section is built from a table that ``p5cli.plant.spec.check_values`` has already checked
(keys and kinds against the documented file), so building one only turns lists into
tuples; it never converts a number.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

Vector = tuple[float, ...]


@dataclass(frozen=True)
class Physics:
    """PyBullet's integration: the step and gravity."""

    dt_s: float
    gravity_m_s2: float


@dataclass(frozen=True)
class Geometry:
    """The work cell (thesis Fig. 2.1): the home pose every experiment starts from, the
    table, the pedestal and the floor, in the base frame, cm."""

    home_xyz_cm: Vector
    table_size_cm: Vector
    table_centre_xy_cm: Vector
    pedestal_radius_cm: float
    floor_z_cm: float


@dataclass(frozen=True)
class Arm:
    """The five links' masses, radii, joint damping (viscous) and bearing friction (Coulomb,
    a fraction of each joint's torque limit: ``p5cli.plant.bearing``), joints 1-5."""

    link_mass_kg: Vector
    link_radius_cm: Vector
    joint_damping_Nms: Vector
    bearing_friction_frac: float


@dataclass(frozen=True)
class Controller:
    """The CAMAC joint controller (pp. 58-60): its tick, encoder counts, completion
    tolerance, hold mode, drive law (``v_max_rad_s``, ``ramp_rad``: 0 is the ratio law) and
    the streaming programs' settings (``servo_*``)."""

    tick_s: float
    counts_per_rad: float
    tolerance_counts: int
    hold: str
    hold_tolerance_counts: int
    v_max_rad_s: float
    ramp_rad: float
    servo_v_max_rad_s: float
    servo_ramp_rad: float
    velocity_loop_hz: float
    velocity_integral_hz: float
    torque_limit_Nm: Vector
    move_timeout_s: float


@dataclass(frozen=True)
class Play:
    """The gears between motors and links: model (``gear`` or ``rigid``), backlash,
    stiffness as a natural frequency, rotor inertia and contact damping, joints 1-5."""

    model: str
    backlash_rad: Vector
    gear_hz: Vector
    rotor_inertia_ratio: Vector
    contact_damping_ratio: float


@dataclass(frozen=True)
class Disturbance:
    """What moves a held arm (repeatability, p. 62): tachometer bias, mount drift,
    vibration and the hold's slow wander, each a standard deviation and a time constant."""

    tach_bias_std_rad_s: float
    tach_bias_tau_s: float
    mount_drift_std_rad: float
    mount_drift_tau_s: float
    vibration_accel_std_rad_s2: float
    hold_wander_std_rad: float
    hold_wander_tau_s: float


@dataclass(frozen=True)
class Mount:
    """The wrist bracket that carries camera and laser: its resonance, damping, mass and
    how far below link 5 the camera hangs."""

    natural_hz: float
    damping_ratio: float
    bracket_mass_kg: float
    drop_cm: float


@dataclass(frozen=True)
class Camera:
    """The wrist camera and frame grabber (pp. 31-35): image size, zoom, scale, clipping,
    frame rate and sync, readout, lighting, noise and the listing's grey threshold."""

    full_size_px: tuple[int, ...]
    zoom: int
    px_per_cm_full: float
    near_cm: float
    far_cm: float
    fps: float
    sync_hz: float
    readout_frames: int
    light_ambient: float
    light_diffuse: float
    read_noise_grey: float
    impulse_prob: float
    threshold_grey: int


@dataclass(frozen=True)
class Laser:
    """The wrist laser (p. 36): its spot's offset from the camera axis, size and colour."""

    offset_cm: Vector
    spot_radius_cm: float
    rgb: Vector


@dataclass(frozen=True)
class Object:
    """The moving disk (p. 37): radius, thickness, colour."""

    radius_cm: float
    thickness_cm: float
    rgb: Vector


@dataclass(frozen=True)
class Table:
    """The table top's colour."""

    rgb: Vector


@dataclass(frozen=True)
class Targets:
    """The moving object's conditions (p. 63): the linear speed in image pixels per
    second and the circle's radius, speed and centre."""

    linear_speed_px_s: float
    circle_radius_cm: float
    circle_rpm: float
    circle_centre_xy_cm: Vector


@dataclass(frozen=True)
class Gripper:
    """The grasping programs' two-finger gripper, the graspable object and its carrier
    (the servoing paper's set-up; optional: only the grasp experiments read it)."""

    finger_length_cm: float
    finger_width_cm: float
    finger_thickness_cm: float
    open_half_gap_cm: float
    finger_mass_kg: float
    finger_damping_Ns_m: float
    close_speed_cm_s: float
    grip_force_N: float
    finger_friction: float
    object_height_cm: float
    object_mass_kg: float
    object_friction: float
    texture_dots_cm: tuple[Vector, ...]
    texture_dot_diameter_cm: float
    texture_rgb: Vector
    carrier_side_cm: float
    carrier_thickness_cm: float
    carrier_mass_kg: float
    carrier_max_force_N: float


#: Each plant section's class, by the section's name in plant.toml.
SECTIONS: dict[str, type] = {
    "physics": Physics, "geometry": Geometry, "arm": Arm, "controller": Controller, "play": Play,
    "disturbance": Disturbance, "mount": Mount, "camera": Camera, "laser": Laser, "object": Object,
    "table": Table, "targets": Targets, "gripper": Gripper,
}


def _frozen(value: Any) -> Any:
    """Lists (vectors, lists of vectors) as tuples; every other value as it is."""
    return tuple(_frozen(v) for v in value) if isinstance(value, list) else value


def build(name: str, table: dict[str, Any]):
    """The typed section ``name`` from its checked table of keys."""
    cls = SECTIONS[name]
    return cls(**{f.name: _frozen(table[f.name]) for f in dataclasses.fields(cls)})
