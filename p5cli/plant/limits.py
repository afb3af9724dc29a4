"""What each plant number may physically be: sign, zero, whole or not, and a ceiling.

``plant.toml``'s ``[ranges]`` give the *admissible* range of the open parameters (what a
sensitivity study or a fit may try).  This table is wider and covers every number: the
values for which the plant is a physical thing at all (a mass above zero, a probability
within 0..1, a threshold some grey level can pass).  A plant file or an override holding a
value outside it is refused in one line before any trial runs, instead of failing inside
PyBullet, dividing by zero or running with every trial lost.

Each entry is ``section.key -> Limit``; a vector's limit applies to each element.
``tests/test_plant_limits.py`` holds the table to the documented plant's numeric keys (no
number without a limit) and tries zero, negative, huge and NaN on every key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Limit:
    """``lower`` .. ``upper`` (``open_lower``: the lower end excluded), ``whole``: an integer;
    ``why`` says what the quantity is, for the error message."""

    lower: float
    upper: float
    why: str
    open_lower: bool = False
    whole: bool = False

    def allows(self, v: float) -> bool:
        if not math.isfinite(v) or (self.whole and v != int(v)):
            return False
        above = v > self.lower if self.open_lower else v >= self.lower
        return above and v <= self.upper

    def describe(self) -> str:
        lo = f"above {self.lower:g}" if self.open_lower else f"at least {self.lower:g}"
        kind = "a whole number " if self.whole else ""
        return f"{kind}{lo} and at most {self.upper:g}"


def _pos(upper: float, why: str) -> Limit:
    """Strictly positive, at most ``upper``."""
    return Limit(0.0, upper, why, open_lower=True)


def _nonneg(upper: float, why: str) -> Limit:
    return Limit(0.0, upper, why)


def _any(bound: float, why: str) -> Limit:
    return Limit(-bound, bound, why)


_RGB = Limit(0.0, 1.0, "a colour's red, green and blue, 0 (none) to 1 (full)")
_FRACTION = Limit(0.0, 1.0, "a coefficient of the renderer's light, 0 to 1")

LIMITS: dict[str, Limit] = {
    "physics.dt_s": _pos(0.01, "the physics step, s (above 10 ms the 60 Hz gears and the CAMAC tick are not resolved)"),
    "physics.gravity_m_s2": _nonneg(100.0, "gravity, m/s^2, pointing down (0: weightless)"),
    "geometry.home_xyz_cm": _any(1000.0, "the home pose, base cm (the table and the reach are checked too)"),
    "geometry.table_size_cm": _pos(1000.0, "the table's size, cm"),
    "geometry.table_centre_xy_cm": _any(1000.0, "the table's centre, base cm"),
    "geometry.pedestal_radius_cm": _pos(200.0, "the pedestal's radius, cm"),
    "geometry.floor_z_cm": Limit(-1000.0, 0.0, "the floor's height, base cm, at or below the table (z = 0)"),
    "arm.link_mass_kg": _pos(10000.0, "a link's mass, kg (PyBullet takes a zero mass for a fixed body)"),
    "arm.link_radius_cm": _pos(100.0, "a link's radius, cm"),
    "arm.joint_damping_Nms": _nonneg(10000.0, "a joint's viscous damping, N m s"),
    "arm.bearing_friction_frac": _nonneg(1.0, "a link bearing's Coulomb friction as a fraction of its joint's "
                                          "torque limit (0: none; 1: the motor cannot turn it)"),
    "controller.tick_s": _pos(1.0, "the CAMAC's control tick, s"),
    "controller.counts_per_rad": _pos(1e7, "encoder counts per radian"),
    "controller.tolerance_counts": Limit(0, 1e6, "the move's completion tolerance, counts", whole=True),
    "controller.hold_tolerance_counts": Limit(0, 1e6, "the hold's return tolerance, counts", whole=True),
    "controller.v_max_rad_s": _pos(10.0, "the drive's top speed, rad/s"),
    "controller.ramp_rad": _nonneg(10.0, "the slow-down zone, rad (0: the ratio law)"),
    "controller.servo_v_max_rad_s": _pos(10.0, "the streaming programs' top speed, rad/s"),
    "controller.servo_ramp_rad": _nonneg(10.0, "the streaming programs' slow-down zone, rad"),
    "controller.velocity_loop_hz": _pos(1000.0, "the velocity loop's bandwidth, Hz"),
    "controller.velocity_integral_hz": _pos(1000.0, "the velocity loop's integral corner, Hz (the hold "
                                                    "preloads its integrator by dividing by it)"),
    "controller.torque_limit_Nm": _pos(1e5, "a motor's torque limit, N m"),
    "controller.move_timeout_s": _pos(3600.0, "a move's time-out, s"),
    "play.backlash_rad": _nonneg(0.5, "a gear's dead band, rad"),
    "play.gear_hz": _pos(1e4, "a gear mesh's locked-rotor frequency, Hz"),
    "play.rotor_inertia_ratio": _pos(1000.0, "a rotor's inertia over its link's"),
    "play.contact_damping_ratio": _nonneg(10.0, "the teeth's damping ratio"),
    "disturbance.tach_bias_std_rad_s": _nonneg(1.0, "a standard deviation, rad/s"),
    "disturbance.tach_bias_tau_s": _pos(1e6, "a correlation time, s"),
    "disturbance.mount_drift_std_rad": _nonneg(1.0, "a standard deviation, rad"),
    "disturbance.mount_drift_tau_s": _pos(1e6, "a correlation time, s"),
    "disturbance.vibration_accel_std_rad_s2": _nonneg(1000.0, "a standard deviation, rad/s^2"),
    "disturbance.hold_wander_std_rad": _nonneg(1.0, "a standard deviation, rad"),
    "disturbance.hold_wander_tau_s": _pos(1e6, "a correlation time, s"),
    "mount.natural_hz": _pos(1e4, "the mount's natural frequency, Hz"),
    "mount.damping_ratio": _nonneg(10.0, "the mount's damping ratio"),
    "mount.bracket_mass_kg": _pos(1000.0, "the bracket's mass, kg"),
    "mount.drop_cm": _nonneg(100.0, "how far the camera hangs below link 5, cm"),
    "camera.full_size_px": Limit(16, 4096, "the full frame's width and height, px", open_lower=False, whole=True),
    "camera.zoom": Limit(1, 16, "the zoom's pixel decimation (1: none)", whole=True),
    "camera.px_per_cm_full": _pos(1000.0, "full-frame pixels per cm on the table"),
    "camera.near_cm": _pos(100.0, "the renderer's near plane, cm"),
    "camera.far_cm": _pos(1e5, "the renderer's far plane, cm (beyond the near plane)"),
    "camera.fps": _pos(1000.0, "frames per second"),
    "camera.sync_hz": _pos(10000.0, "vertical syncs per second"),
    "camera.readout_frames": Limit(0, 100, "frames spent digitising an exposure", whole=True),
    "camera.light_ambient": _FRACTION,
    "camera.light_diffuse": _FRACTION,
    "camera.read_noise_grey": _nonneg(255.0, "the read noise's standard deviation, grey levels"),
    "camera.impulse_prob": Limit(0.0, 1.0, "a probability per pixel"),
    "camera.threshold_grey": Limit(0, 254, "the input LUT's threshold, a grey level (at 255 no pixel is ever "
                                           "above it)", whole=True),
    "laser.offset_cm": _any(100.0, "the laser's offset from the camera, cm"),
    "laser.spot_radius_cm": _pos(100.0, "the laser spot's radius, cm"),
    "laser.rgb": _RGB,
    "object.radius_cm": _pos(100.0, "the disk's radius, cm"),
    "object.thickness_cm": _pos(100.0, "the disk's thickness, cm"),
    "object.rgb": _RGB,
    "table.rgb": _RGB,
    "targets.linear_speed_px_s": _pos(10000.0, "the linear motion's speed, full-frame px/s"),
    "targets.circle_radius_cm": _pos(1000.0, "the circle's radius, cm"),
    "targets.circle_rpm": _pos(1000.0, "the circle's turns per minute"),
    "targets.circle_centre_xy_cm": _any(1000.0, "the circle's centre, base cm"),
    "gripper.finger_length_cm": _pos(100.0, "a finger's length, cm"),
    "gripper.finger_width_cm": _pos(100.0, "a finger's width, cm"),
    "gripper.finger_thickness_cm": _pos(100.0, "a finger's thickness, cm"),
    "gripper.open_half_gap_cm": _pos(100.0, "half the open fingers' gap, cm"),
    "gripper.finger_mass_kg": _pos(100.0, "a finger's mass, kg"),
    "gripper.finger_damping_Ns_m": _nonneg(1e5, "a finger's slide damping, N s/m"),
    "gripper.close_speed_cm_s": _pos(1000.0, "the fingers' closing speed, cm/s"),
    "gripper.grip_force_N": _pos(1e5, "the grip's force, N"),
    "gripper.finger_friction": _nonneg(100.0, "a friction coefficient"),
    "gripper.object_height_cm": _pos(100.0, "the grasped object's height, cm"),
    "gripper.object_mass_kg": _pos(1000.0, "the grasped object's mass, kg"),
    "gripper.object_friction": _nonneg(100.0, "a friction coefficient"),
    "gripper.texture_dots_cm": _any(100.0, "a texture dot's place on the object, cm"),
    "gripper.texture_dot_diameter_cm": _pos(100.0, "a texture dot's diameter, cm"),
    "gripper.texture_rgb": _RGB,
    "gripper.carrier_side_cm": _pos(1000.0, "the carrier's side, cm"),
    "gripper.carrier_thickness_cm": _pos(100.0, "the carrier's thickness, cm"),
    "gripper.carrier_mass_kg": _pos(1e5, "the carrier's mass, kg"),
    "gripper.carrier_max_force_N": _pos(1e7, "the carrier's driving force limit, N"),
}


def _numbers(v: Any):
    """Every number in ``v`` (a number, or lists of them), with its index path."""
    if isinstance(v, bool):
        return
    if isinstance(v, (int, float)):
        yield "", v
    elif isinstance(v, list):
        for i, item in enumerate(v):
            for sub, x in _numbers(item):
                yield f"[{i}]{sub}", x


def limit_problem(data: dict[str, Any]) -> str | None:
    """The first value of the plant table ``data`` outside its physical limit, as
    ``[section] key ...`` text, or None when every value is inside."""
    for name, lim in LIMITS.items():
        sec, key = name.split(".")
        if key not in data.get(sec, {}):
            continue
        for where, x in _numbers(data[sec][key]):
            if not lim.allows(x):
                return f"[{sec}] {key}{where} = {x!r} is not {lim.describe()}: {lim.why}"
    cam = data.get("camera", {})
    if "near_cm" in cam and "far_cm" in cam and not cam["far_cm"] > cam["near_cm"]:
        return f"[camera] far_cm = {cam['far_cm']!r} must lie beyond near_cm = {cam['near_cm']!r}"
    dt = data.get("physics", {}).get("dt_s")
    periods = [("controller", "tick_s", data.get("controller", {}).get("tick_s"), "the CAMAC tick"),
               ("camera", "fps", 1.0 / cam["fps"] if cam.get("fps") else None, "the video frame period 1/fps"),
               ("camera", "sync_hz", 1.0 / cam["sync_hz"] if cam.get("sync_hz") else None,
                "the vertical sync period 1/sync_hz")]
    for sec, key, period, what in periods:  # the plant steps whole physics steps between these events
        if dt is None or period is None:
            continue
        n = period / dt
        if n < 1.0 - 1e-6 or abs(n - round(n)) > 1e-6:
            return (f"[{sec}] {key} = {data[sec][key]!r}: {what} ({period:.6g} s) must be a whole number (>= 1) "
                    f"of physics steps ([physics] dt_s = {dt:.6g} s)")
    return None
