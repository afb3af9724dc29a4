"""Timing (thesis ch. IV p. 72): the calculation's wall time and the robot moves' sim time.

Run i is an interception trial up to the end of the move (``intercept.look_and_move``)
with motion ``motions[i % 3]`` and horizon ``horizons_s[(i // 3) % 4]``: the calculation
(three frames to joint angles: centres, estimate, calibration, IK) is timed with
``time.perf_counter`` around the real code; the move's duration is the plant's sim time
from command to the count tolerance.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ..plant import Plant, PlantSpec
from ..seeding import derive_seed
from .intercept import calibration_from_task, look_and_move, trial_task

EXPERIMENT = "timing"
TABLE = "timing"
ROW = "1000 runs"  # the thesis's row name, whatever the run count (n is a column)


def timing_run(task: dict) -> dict:
    spec = PlantSpec(task["spec"], "<task>")
    cal = calibration_from_task(task["calibration"])
    with Plant(seed=task["seed"], spec=spec) as plant:
        rec = look_and_move(task, plant, cal, np.random.default_rng([task["seed"], 1]))
        sim_s = plant.now
    return {"run": task["trial"], "seed": task["seed"], "motion": task["motion"], "horizon": task["horizon_s"],
            "status": rec["status"], "calculation_time_s": rec["calc_wall_s"], "robot_move_time_s": rec["move_s"],
            "settled": rec["settled"], "hold": rec["hold"], "target_x_cm": rec["target_x_cm"],
            "target_y_cm": rec["target_y_cm"], "sim_s": sim_s}


def make_tasks(spec: PlantSpec, protocol: dict, intercept: dict, cal_task: dict, seed: int, runs: int) -> list[dict]:
    motions, horizons = list(protocol["motions"]), [float(h) for h in protocol["horizons_s"]]
    spec_dict = spec.as_dict()
    return [trial_task(spec_dict, cal_task, intercept, i, derive_seed(seed, EXPERIMENT, i), motions[i % len(motions)],
                       horizons[(i // len(motions)) % len(horizons)], intercept["estimator"], intercept["latency_s"],
                       intercept["images"], intercept["interval_s"]) for i in range(runs)]


def summarise(trials: pd.DataFrame) -> pd.DataFrame:
    """Mean calculation time (every run that got to the calculation) and mean move time
    (runs that moved: not lost, not held by the catch-up guard), s, with spread."""
    calc = trials.calculation_time_s.dropna()
    moved = trials[(trials.status == "ok") & ~trials.hold.astype(bool)].robot_move_time_s
    return pd.DataFrame([{
        "row": ROW, "runs": len(trials), "moves": len(moved),
        "calculation_time": float(calc.mean()) if len(calc) else math.nan,
        "calculation_time_median": float(calc.median()) if len(calc) else math.nan,
        "calculation_time_max": float(calc.max()) if len(calc) else math.nan,
        "robot_move_time": float(moved.mean()) if len(moved) else math.nan,
        "robot_move_time_std": float(moved.std(ddof=1)) if len(moved) > 1 else math.nan,
        "robot_move_time_min": float(moved.min()) if len(moved) else math.nan,
        "robot_move_time_max": float(moved.max()) if len(moved) else math.nan,
        "moves_not_settled": int((~trials.loc[moved.index, "settled"].astype(bool)).sum()),
    }])
