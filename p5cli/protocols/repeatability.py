"""Robot repeatability (thesis ch. IV p. 71-72): image, move over, image again.

A trial: a plant seeded from (experiment seed, trial); the arm at home; a stationary
disk; a snap; the disk's pixel carried by the calibration to the base target that puts
the laser on it; the move; a snap; the error = disk centre minus the laser's calibrated
pixel (full-frame centred px, the listing's camera unit).  The scatter of that error over
the trials is the repeatability of arm plus imaging.
"""

from __future__ import annotations

import math

import pandas as pd

from ..kinematics import UnreachableError, fk, home_joints, working_joints
from ..plant import Plant, PlantSpec, Static
from ..seeding import derive_seed
from .intercept import calibration_from_task, centre_px

EXPERIMENT = "repeatability"
TABLE = "repeatability"
ROW = "100 trials"  # the thesis's row name, whatever the trial count (n is a column)


def repeat_trial(task: dict) -> dict:
    spec = PlantSpec(task["spec"], "<task>")
    cal = calibration_from_task(task["calibration"])
    rec = {"trial": task["trial"], "seed": task["seed"], "status": "ok", "x0": math.nan, "y0": math.nan,
           "x": math.nan, "y": math.nan, "err_x": math.nan, "err_y": math.nan, "err_r": math.nan,
           "move_s": math.nan, "settled": False, "sim_s": math.nan}
    with Plant(seed=task["seed"], spec=spec) as plant:
        plant.laser_on = False
        plant.step(task["settle_s"])
        plant.place_object(Static(*task["object_xy_cm"]))
        c0 = centre_px(plant.snap())
        if c0 is None:
            return {**rec, "status": "lost"}
        rec.update(x0=c0[0], y0=c0[1])
        target = cal.pointer_target(c0, fk(home_joints()))
        try:
            q = working_joints(*target)
        except UnreachableError:
            return {**rec, "status": "unreachable"}
        res = plant.move_to(q)
        rec.update(move_s=res.duration_s, settled=res.settled)
        plant.step(task["post_move_s"])
        c1 = centre_px(plant.snap())
        rec["sim_s"] = plant.now
    if c1 is None:
        return {**rec, "status": "lost"}
    ex, ey = c1 - cal.laser_px
    rec.update(x=c1[0], y=c1[1], err_x=ex, err_y=ey, err_r=math.hypot(ex, ey))
    return rec


def make_tasks(spec: PlantSpec, protocol: dict, cal_task: dict, seed: int, trials: int) -> list[dict]:
    spec_dict = spec.as_dict()
    return [{"spec": spec_dict, "calibration": cal_task, "trial": i, "seed": derive_seed(seed, EXPERIMENT, i),
             "object_xy_cm": list(protocol["object_xy_cm"]), "settle_s": float(protocol["settle_s"]),
             "post_move_s": float(protocol["post_move_s"])} for i in range(trials)]


def summarise(trials: pd.DataFrame) -> pd.DataFrame:
    """Standard deviations of the final error in x, y and r = sqrt(x^2 + y^2) (ok trials),
    with the means beside them (full-frame px)."""
    ok = trials[trials.status == "ok"]
    line = {"row": ROW, "trials": len(trials), "ok": len(ok)}
    for q in ("x", "y", "r"):
        line[f"mean_err_{q}"] = float(ok[f"err_{q}"].mean()) if len(ok) else math.nan
        line[f"std_{q}"] = float(ok[f"err_{q}"].std(ddof=1)) if len(ok) > 1 else math.nan
    return pd.DataFrame([line])
