"""Target motions of the object on the table (thesis p. 72-75).

Every target gives the disk's centre in base coordinates (cm) as a function of sim time
(s); the plant moves the disk there on every physics step.

- ``Static``: a disk at rest (calibration, Table 4.1, repeatability).
- ``Linear``: constant velocity along base x or y, the thesis's disk pulled by a thread
  on a DC motor at its "36 pixels/sec".
- ``Circular``: about a motor shaft at the thesis's "4 inches" and "1.5 rpm".

The speed, radius and rate are plant.toml's [targets]: identified inside the precision of
those figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .spec import PlantSpec


@dataclass(frozen=True)
class Static:
    x_cm: float
    y_cm: float
    yaw0_rad: float = 0.0  # the object's heading as it lies
    moving = False

    def xy_cm(self, t_s: float) -> tuple[float, float]:
        return (self.x_cm, self.y_cm)

    def yaw_rad(self, t_s: float) -> float:
        return self.yaw0_rad


@dataclass(frozen=True)
class Linear:
    """x(t) = x0 + vx (t - t0); speed in cm/s."""

    x0_cm: float
    y0_cm: float
    vx_cm_s: float
    vy_cm_s: float
    t0_s: float = 0.0
    yaw0_rad: float = 0.0
    moving = True

    def xy_cm(self, t_s: float) -> tuple[float, float]:
        dt = t_s - self.t0_s
        return (self.x0_cm + self.vx_cm_s * dt, self.y0_cm + self.vy_cm_s * dt)

    def yaw_rad(self, t_s: float) -> float:
        return self.yaw0_rad  # a carriage translates


@dataclass(frozen=True)
class Circular:
    """Centre + radius (cos, sin)(phase0 + omega (t - t0)); counter-clockwise for rpm > 0."""

    cx_cm: float
    cy_cm: float
    radius_cm: float
    rpm: float
    phase0_rad: float = 0.0
    t0_s: float = 0.0
    yaw0_rad: float = 0.0
    moving = True

    @property
    def omega_rad_s(self) -> float:
        return 2.0 * math.pi * self.rpm / 60.0

    def xy_cm(self, t_s: float) -> tuple[float, float]:
        a = self.phase0_rad + self.omega_rad_s * (t_s - self.t0_s)
        return (self.cx_cm + self.radius_cm * math.cos(a), self.cy_cm + self.radius_cm * math.sin(a))

    def yaw_rad(self, t_s: float) -> float:
        """A turntable turns what it carries: the object's heading, from ``yaw0`` at t0."""
        return self.yaw0_rad + self.omega_rad_s * (t_s - self.t0_s)


def linear_speed_cm_s(spec: PlantSpec) -> float:
    """The thesis's 36 full-frame px/s converted with the plant's pixel scale."""
    return spec.targets.linear_speed_px_s / spec.camera.px_per_cm_full


def thesis_linear(spec: PlantSpec, axis: str, start_xy_cm, direction: float = 1.0, t0_s: float = 0.0,
                  speed: float = 1.0) -> Linear:
    """The thread-and-motor motion along base ``axis`` ('x' or 'y') at ``speed`` times the
    thesis's speed."""
    if axis not in ("x", "y"):
        raise ValueError(f"axis must be 'x' or 'y', not {axis!r}")
    v = math.copysign(speed * linear_speed_cm_s(spec), direction)
    vx, vy = (v, 0.0) if axis == "x" else (0.0, v)
    return Linear(float(start_xy_cm[0]), float(start_xy_cm[1]), vx, vy, t0_s)


def thesis_circular(spec: PlantSpec, phase0_rad: float = 0.0, t0_s: float = 0.0, speed: float = 1.0,
                    radius_cm: float | None = None, centre_xy_cm=None) -> Circular:
    """The thesis's circle (its 4 in at 1.5 rpm: the plant's [targets] circle_radius_cm and
    circle_rpm) about the shaft, turning at ``speed`` times its rate (and, when given,
    another radius or centre)."""
    t = spec.targets
    cx, cy = t.circle_centre_xy_cm if centre_xy_cm is None else centre_xy_cm
    r = t.circle_radius_cm if radius_cm is None else radius_cm
    return Circular(float(cx), float(cy), float(r), speed * t.circle_rpm, phase0_rad, t0_s)
