"""Laser depth (thesis ch. V, Fig 5.2): holding a fixed height over a non-flat surface.

Depth calibration: with the working pose's camera looking straight down, the spot's
image column is u = cx + k / Z (k = f b), Z the range from the camera to the surface.
Two snaps over the flat table at two known arm heights fix k and cx.  Then along the
traverse each snap gives the surface height at the spot, h = (z_link5 - drop) - k / (u - cx),
placed at the spot's base x (the camera calibration's link-5 coordinates of the laser
pixel); the next move commands z = standoff + h interpolated at the camera's next x.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..calibration import Calibration
from ..kinematics import fk, working_joints
from ..plant import Plant, PlantSpec, Static
from ..seeding import derive_seed
from ..vision import centres, zoomed_to_centred
from .intercept import calibration_from_task

EXPERIMENT = "laser-depth"


def _spot_u(plant: Plant, method: str) -> float:
    found = centres(plant.snap().binary, method=method)
    if len(found) != 1:
        return math.nan
    return float(zoomed_to_centred(np.array(found[0]))[0])


def depth_run(task: dict) -> dict:
    spec = PlantSpec(task["spec"], "<task>")
    cal: Calibration = calibration_from_task(task["calibration"])
    drop = float(spec.mount.drop_cm)
    rows = []
    with Plant(seed=task["seed"], spec=spec, surface=task["surface"]) as plant:
        plant.place_object(Static(-500.0, 0.0))  # nothing on the table but the relief
        # depth calibration over the flat start of the table
        us, inv_z = [], []
        for z in task["calibration_z_cm"]:
            plant.move_to(working_joints(task["x_start_cm"], 0.0, z))
            plant.step(task["settle_s"])
            us.append(_spot_u(plant, task["spot_method"]))
            inv_z.append(1.0 / (z - drop))
        k, cx = np.polyfit(inv_z, us, 1)  # u = cx + k / Z
        # the spot's base x offset from link 5, from the camera calibration of the laser pixel
        T_start = fk(working_joints(task["x_start_cm"], 0.0))
        spot_dx = float(cal.table_point(cal.laser_px, T_start)[0] - T_start[0, 3])
        map_x, map_h = [], []
        x = task["x_start_cm"]
        while x <= task["x_end_cm"] + 1e-9:
            h_cmd = float(np.interp(x, map_x, map_h)) if map_x else 0.0
            z_cmd = task["standoff_cm"] + h_cmd
            res = plant.move_to(working_joints(x, 0.0, z_cmd))
            plant.step(task["settle_s"])
            z_actual = float(plant.link5_pose()[2, 3])
            u = _spot_u(plant, task["spot_method"])
            ok = math.isfinite(u) and u > cx
            h_est = (z_cmd - drop) - k / (u - cx) if ok else math.nan
            if ok:
                map_x.append(x + spot_dx)
                map_h.append(h_est)
            h_cam = plant.surface_height_cm(x)
            h_spot = plant.surface_height_cm(x + spot_dx)
            rows.append({"surface": task["surface"]["name"], "seed": task["seed"], "x_cm": x,
                         "status": "ok" if ok else "lost", "z_cmd_cm": z_cmd, "z_link5_cm": z_actual,
                         "surface_under_camera_cm": h_cam, "standoff_cm": z_actual - h_cam,
                         "standoff_error_cm": z_actual - h_cam - task["standoff_cm"], "spot_x_cm": x + spot_dx,
                         "surface_at_spot_cm": h_spot, "height_measured_cm": h_est,
                         "height_error_cm": h_est - h_spot if ok else math.nan, "spot_u_px": u,
                         "move_s": res.duration_s})
            x = round(x + task["step_cm"], 6)
        return {"rows": rows, "sim_s": plant.now, "k": float(k), "cx": float(cx), "spot_dx_cm": spot_dx}


def make_tasks(spec: PlantSpec, protocol: dict, cal_task: dict, seed: int) -> list[dict]:
    keys = ("standoff_cm", "x_start_cm", "x_end_cm", "step_cm", "settle_s")
    return [{"spec": spec.as_dict(), "calibration": cal_task, "surface": dict(s),
             "seed": derive_seed(seed, EXPERIMENT, s["name"]), **{k: float(protocol[k]) for k in keys},
             "calibration_z_cm": [float(z) for z in protocol["calibration_z_cm"]],
             "spot_method": protocol["spot_method"]} for s in protocol["surfaces"]]


def summarise(trials: pd.DataFrame) -> pd.DataFrame:
    lines = []
    for surf, g in trials.groupby("surface", sort=False):
        ok = g[g.status == "ok"]
        e = g.standoff_error_cm
        lines.append({"row": surf, "steps": len(g), "ok": len(ok),
                      "standoff_error_mean_cm": float(e.mean()), "standoff_error_rms_cm": float(np.sqrt(np.mean(e ** 2))),
                      "standoff_error_max_cm": float(e.abs().max()),
                      "height_error_rms_cm": float(np.sqrt(np.mean(ok.height_error_cm ** 2))),
                      "height_error_max_cm": float(ok.height_error_cm.abs().max())})
    return pd.DataFrame(lines)
