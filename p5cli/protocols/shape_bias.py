"""Centre bias on non-symmetric objects (thesis ch. V, Fig 5.1: noise filtering and the
turtle's true centroid).

The cross-hairs take the midpoints of chords, which is the centre only for shapes
symmetric about the chords; a turned rectangle pulls them off.  The boundary (turtle)
and area (moments) centroids of a centrally symmetric shape are its centre.  A trial: a
plant seeded from (seed, shape), arm holding home, the shape still at ``object_xy_cm``,
``measurements`` frames through every method.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..plant import Plant, PlantSpec, Static
from ..seeding import derive_seed
from .static_imaging import measure_still

EXPERIMENT = "shape-bias"


def shape_run(task: dict) -> dict:
    spec = PlantSpec(task["spec"], "<task>")
    shape = {k: v for k, v in task["shape"].items() if k != "name"}
    rows = []
    with Plant(seed=task["seed"], spec=spec, shape=shape) as plant:
        plant.laser_on = False
        plant.step(task["settle_s"])
        x, y = task["object_xy_cm"]
        plant.place_object(Static(x, y))
        # the true centre's pixel: the shape's centre (top face) through the pinhole model
        p_cam = np.linalg.solve(plant.camera_pose(), [x, y, spec.object.thickness_cm, 1.0])[:3]
        tx, ty = plant.intrinsics.project(p_cam)
        for m in measure_still(plant, task["measurements"], task["interval_s"], task["methods"]):
            m.pop("t_s")
            rows.append({"shape": task["shape"]["name"], "seed": task["seed"], **m, "true_x": float(tx),
                         "true_y": float(ty)})
        return {"rows": rows, "sim_s": plant.now}


def make_tasks(spec: PlantSpec, protocol: dict, seed: int, measurements: int) -> list[dict]:
    return [{"spec": spec.as_dict(), "shape": dict(s), "seed": derive_seed(seed, EXPERIMENT, s["name"]),
             "measurements": measurements, "interval_s": float(protocol["interval_s"]),
             "settle_s": float(protocol["settle_s"]), "object_xy_cm": list(protocol["object_xy_cm"]),
             "methods": list(protocol["methods"])} for s in protocol["shapes"]]


def summarise(trials: pd.DataFrame) -> pd.DataFrame:
    """Per shape and method: bias (mean centre minus the true pixel), its distance from the
    moments centroid, scatter; zoomed px."""
    lines = []
    for (shape, method), g in trials.groupby(["shape", "method"], sort=False):
        ok = g[g.status == "ok"]
        bx, by = float((ok.x - ok.true_x).mean()), float((ok.y - ok.true_y).mean())
        lines.append({"row": f"{shape}: {method}", "shape": shape, "method": method, "bias_x": bx, "bias_y": by,
                      "bias": math.hypot(bx, by), "std_x": float(ok.x.std(ddof=1)), "std_y": float(ok.y.std(ddof=1)),
                      "ok": len(ok), "lost": int((g.status != "ok").sum())})
    df = pd.DataFrame(lines)
    ref = df[df.method == "moments"].set_index("shape")[["bias_x", "bias_y"]]
    df["off_moments"] = [math.hypot(r.bias_x - ref.at[r.shape, "bias_x"], r.bias_y - ref.at[r.shape, "bias_y"])
                         if r.shape in ref.index else math.nan for r in df.itertuples()]
    return df
