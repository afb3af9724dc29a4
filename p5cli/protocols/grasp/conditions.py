"""A grasp attempt's conditions: what each attempt draws from experiments/grasp.toml's
ranges (its start, speed and direction or circle, lamp, puck size, mass, friction and
heading), the plant they make, and the target's motion."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ...plant import PlantSpec, Static
from ...plant.targets import Linear, linear_speed_cm_s, thesis_circular


#: The object's motion; "bar" is a still 4 x 2 cm bar (not round: the hand must roll onto it).
TARGETS = ("static", "linear", "circular", "bar")


#: trials.csv's condition columns, in the order they are drawn.
CONDITIONS = ("start_dx_cm", "start_dy_cm", "speed", "direction_deg", "circle_radius_cm", "circle_dx_cm",
              "circle_dy_cm", "phase_deg", "light", "diameter_cm", "mass_kg", "friction", "yaw_deg")


def draw_conditions(kind: str, rng: np.random.Generator, s) -> dict:
    """One attempt's conditions from ``s``'s ranges (experiments/grasp.toml), all drawn for
    every target in one order (so a target's attempt i sees the same lamp and puck whatever
    the motion); those a target does not use are NaN."""
    u = lambda r: float(rng.uniform(*r))  # noqa: E731
    off = float(s.start_offset_cm)
    c = {"start_dx_cm": float(rng.uniform(-off, off)), "start_dy_cm": float(rng.uniform(-off, off)),
         "speed": u(s.speed_range), "direction_deg": float(rng.uniform(0.0, 360.0)),
         "circle_radius_cm": u(s.circle_radius_cm),
         "circle_dx_cm": float(rng.uniform(-s.circle_centre_cm, s.circle_centre_cm)),
         "circle_dy_cm": float(rng.uniform(-s.circle_centre_cm, s.circle_centre_cm)),
         "phase_deg": float(rng.uniform(0.0, 360.0)), "light": u(s.light_range), "diameter_cm": u(s.diameter_range_cm),
         "mass_kg": u(s.mass_range_kg), "friction": u(s.friction_range), "yaw_deg": float(rng.uniform(0.0, 360.0))}
    still = ("speed", "direction_deg", "circle_radius_cm", "circle_dx_cm", "circle_dy_cm", "phase_deg")
    unused = {"static": still, "bar": still + ("diameter_cm",),
              "linear": ("circle_radius_cm", "circle_dx_cm", "circle_dy_cm", "phase_deg"),
              "circular": ("start_dx_cm", "start_dy_cm", "direction_deg")}[kind]
    return {k: (math.nan if k in unused else v) for k, v in c.items()}


def condition_spec(spec: PlantSpec, c: dict) -> PlantSpec:
    """The plant of an attempt, set up for streamed targets (``PlantSpec.streaming``): the
    lamp scaled, the puck's size, mass and friction."""
    cam = spec.camera
    changes = {"camera": {"light_ambient": cam.light_ambient * c["light"],
                          "light_diffuse": cam.light_diffuse * c["light"]},
               "gripper": {"object_mass_kg": c["mass_kg"], "object_friction": c["friction"]}}
    if not math.isnan(c["diameter_cm"]):
        changes["object"] = {"radius_cm": c["diameter_cm"] / 2.0}
    return spec.streaming().with_overrides(changes)  # the grasp streams targets to the CAMAC


def draw_target(spec: PlantSpec, kind: str, c: dict, t0: float):
    """The attempt's object motion from its conditions ``c``: a static place off home, a
    line from a start off home in any direction, or a circle of the drawn radius about a
    shaft near home; the puck lies at its drawn heading."""
    hx, hy = spec.geometry.home_xyz_cm[:2]
    yaw = math.radians(c["yaw_deg"])
    if kind in ("static", "bar"):
        return Static(hx + c["start_dx_cm"], hy + c["start_dy_cm"], yaw)
    if kind == "linear":
        a = math.radians(c["direction_deg"])
        v = c["speed"] * linear_speed_cm_s(spec)
        return Linear(hx + c["start_dx_cm"], hy + c["start_dy_cm"], v * math.cos(a), v * math.sin(a), t0, yaw)
    if kind == "circular":
        circle = thesis_circular(spec, math.radians(c["phase_deg"]), t0, c["speed"], c["circle_radius_cm"],
                                 (hx + c["circle_dx_cm"], hy + c["circle_dy_cm"]))
        return replace(circle, yaw0_rad=yaw)
    raise ValueError(f"unknown grasp target {kind!r}; choose from {', '.join(TARGETS)}")
