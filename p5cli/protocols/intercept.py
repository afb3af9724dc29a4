"""Look-then-move interception (thesis ch. IV p. 72-75, the listing's MAIN loop).

One trial: the arm at home; the disk moving; ``images`` snaps ``interval_s`` apart (the
program snaps, waits, snaps: the field sync makes the real spacing 17/60 s); the
calculation (centres, estimate, calibration, kinematics; its wall time measured around
the real code); the sim clock advanced by the calculation's latency; the catch-up guard;
the move; a wait until ``horizon`` s after the third image; a last snap; the error =
object centre minus the laser spot's calibrated pixel, full-frame centred px.
``timing`` runs the same trial up to the move.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pandas as pd

from ..calibration import Calibration, CameraToLink5
from ..estimation import catch_up_hold
from ..estimation.predictors import PREDICTORS, make_predictor
from ..kinematics import UnreachableError, fk, home_joints, working_joints
from ..plant import Plant, PlantSpec
from ..plant.targets import thesis_circular, thesis_linear
from ..seeding import derive_seed
from ..vision import crosshairs_centre, zoomed_to_centred

MOTIONS = ("linear-x", "linear-y", "circular")


def calibration_task(cal: Calibration) -> dict:
    """A calibration as plain data for a task."""
    return {"coefficients": list(cal.map.coefficients), "laser_px": [float(v) for v in cal.laser_px],
            "source": cal.source}


def calibration_from_task(d: dict) -> Calibration:
    return Calibration(CameraToLink5(*d["coefficients"]), np.asarray(d["laser_px"], dtype=float), d["source"])


def draw_motion(spec: PlantSpec, motion: str, rng: np.random.Generator, start_box_cm: float, t0_s: float):
    """The trial's target motion: a linear start and direction, or a circle phase, from ``rng``."""
    hx, hy = spec.geometry.home_xyz_cm[:2]
    if motion == "circular":
        return thesis_circular(spec, phase0_rad=float(rng.uniform(0, 2 * math.pi)), t0_s=t0_s)
    if motion not in ("linear-x", "linear-y"):
        raise ValueError(f"unknown motion {motion!r}; choose from {', '.join(MOTIONS)}")
    start = (hx + rng.uniform(-start_box_cm, start_box_cm), hy + rng.uniform(-start_box_cm, start_box_cm))
    direction = 1.0 if rng.random() < 0.5 else -1.0
    return thesis_linear(spec, motion[-1], start, direction, t0_s)


def centre_px(frame):
    """The disk's centre in full-frame centred px (the listing's camera coordinates), or None."""
    c = crosshairs_centre(frame.binary)
    return None if c is None else zoomed_to_centred(np.array(c))


def calculate(frames, cal: Calibration, T_base_link5, task: dict):
    """The images to joint angles (the timed part): centres, estimate, calibration, IK.

    The thesis's estimator uses the nominal interval as its dT (as the PDP-11 did); the
    other predictors use the frames' exposure times.  The prediction is for
    ``horizon_s`` after the last image.  Returns (q, predicted px, base target, status)."""
    obs = []
    for f in frames:
        c = centre_px(f)
        if c is None:
            return None, None, None, "lost"
        obs.append(c)
    t = np.array([f.t_s for f in frames]) - frames[-1].t_s
    predictor = make_predictor(task["estimator"], sigma_px=task["sigma_px"], dt_s=task["interval_s"])
    pred, _cov = predictor.fit(t, np.array(obs)).predict(task["horizon_s"])
    target = cal.pointer_target(pred, T_base_link5)
    try:
        q = working_joints(*target)
    except UnreachableError:
        return None, pred, target, "unreachable"
    return q, pred, target, "ok"


def look_and_move(task: dict, plant: Plant, cal: Calibration, rng: np.random.Generator) -> dict:
    """Setup, images, calculation, latency, guard and move; leaves the plant after the move."""
    spec = plant.spec
    plant.laser_on = False  # the pointer's pixel is known from the calibration
    q_home = home_joints()
    plant.step(task["settle_s"])
    target_motion = draw_motion(spec, task["motion"], rng, task["start_box_cm"], plant.now)
    plant.place_object(target_motion)
    frames = []
    for k in range(int(task["images"])):
        if k:
            plant.step(task["interval_s"])
        frames.append(plant.snap())
    t3 = frames[-1].t_s
    T05 = fk(q_home)  # the pose the program commanded
    t_wall = time.perf_counter()
    q, pred, target, status = calculate(frames, cal, T05, task)
    calc_wall_s = time.perf_counter() - t_wall
    latency = calc_wall_s if task["latency_s"] == "measured" else float(task["latency_s"])
    plant.step(latency)
    # the motion's sign in the image (camera x = base x, camera y = base -y); NaN on the circle
    if task["motion"] == "linear-x":
        direction = math.copysign(1.0, target_motion.vx_cm_s)
    elif task["motion"] == "linear-y":
        direction = -math.copysign(1.0, target_motion.vy_cm_s)
    else:
        direction = math.nan
    rec = {"status": status, "direction_px": direction, "t_images_s": [round(f.t_s, 6) for f in frames], "t3_s": t3,
           "calc_wall_s": calc_wall_s, "latency_s": latency,
           "pred_x": pred[0] if pred is not None else math.nan, "pred_y": pred[1] if pred is not None else math.nan,
           "target_x_cm": target[0] if target is not None else math.nan,
           "target_y_cm": target[1] if target is not None else math.nan,
           "hold": False, "move_s": math.nan, "settled": False}
    if status != "ok":
        return rec
    if catch_up_hold(target, T05[:2, 3]):
        rec.update(hold=True, move_s=0.0, settled=True)
        return rec
    res = plant.move_to(q)
    rec.update(move_s=res.duration_s, settled=res.settled)
    return rec


def intercept_trial(task: dict) -> dict:
    """One Table 4.2 trial (``task``: spec, calibration, seed, trial, motion, horizon_s,
    images, interval_s, latency_s, estimator, sigma_px, settle_s, start_box_cm)."""
    spec = PlantSpec(task["spec"], "<task>")
    cal = calibration_from_task(task["calibration"])
    rng = np.random.default_rng([task["seed"], 1])
    with Plant(seed=task["seed"], spec=spec) as plant:
        rec = look_and_move(task, plant, cal, rng)
        err = (math.nan, math.nan)
        if rec["status"] == "ok":
            plant.step(max(0.0, rec["t3_s"] + task["horizon_s"] - plant.now))
            frame = plant.snap()
            c = centre_px(frame)
            if c is None:
                rec["status"] = "lost"
            else:
                err = tuple(c - cal.laser_px)
            rec["t_final_s"] = frame.t_s
        ox, oy = plant.object_xy()
        sim_s = plant.now
    motion = task["motion"]
    return {"row": task.get("row", ""), "trial": task["trial"], "seed": task["seed"], "motion": motion.split("-")[0],
            "axis": motion.split("-")[1] if "-" in motion else "", "horizon": task["horizon_s"],
            "status": rec["status"], "err_x": err[0], "err_y": err[1], "estimator": task["estimator"],
            "images": task["images"], "interval_s": task["interval_s"],
            **{k: v for k, v in rec.items() if k not in ("status", "t_images_s")},
            "t1_s": rec["t_images_s"][0], "object_x_cm": ox, "object_y_cm": oy, "sim_s": sim_s}


# ----------------------------------------------------------------- Table 4.2
EXPERIMENT = "intercept"
TABLE = "4.2"
ESTIMATORS = PREDICTORS
SUMMARY_COLUMNS = {
    "mean_err_x": "mean of |err_x| over ok trials, full-frame px (the thesis's 'mean error': see docs/experiments.md)",
    "mean_err_y": "mean of |err_y|",
    "std_x": "standard deviation (ddof=1) of |err_x|",
    "std_y": "standard deviation of |err_y|",
    "mean_signed_err_x": "mean of err_x = object minus laser spot, signed",
    "mean_signed_err_y": "mean of signed err_y",
    "std_signed_x": "standard deviation of signed err_x",
    "std_signed_y": "standard deviation of signed err_y",
    "trials": "trials run", "ok": "trials with an error measured",
    "lost": "object not found in a frame", "unreachable": "target outside the arm's reach",
}


def row_name(motion: str, horizon: float) -> str:
    """Table 4.2's row names: ``linear y T=5``, ``circular T=9``."""
    t = f"{horizon:g}"
    return f"circular T={t}" if motion == "circular" else f"linear {motion[-1]} T={t}"


def check_in_view(spec: PlantSpec, protocol: dict, motions, images: int, interval_s: float) -> None:
    """SpecError unless the disk stays inside the camera's field for the whole look (the
    images a trial takes from home), wherever the protocol may start it: a linear motion
    from start_box_cm off home moving away for the look; the circle about its centre."""
    from ..plant.spec import SpecError

    cam, geo, tg = spec.camera, spec.geometry, spec.targets
    half = [n / 2 / cam.px_per_cm_full for n in cam.full_size_px]  # the field's half-width, half-height at the table
    room = min(half) - spec.object.radius_cm
    # the look: the images' spacing, plus a frame of sync wait and readout before each
    look_s = (images - 1) * interval_s + images * 2.0 / cam.fps
    if any(m.startswith("linear") for m in motions):
        v = tg.linear_speed_px_s / cam.px_per_cm_full
        reach = float(protocol["start_box_cm"]) + v * look_s
        if reach > room:
            v_max = max(room - float(protocol["start_box_cm"]), 0.0) / look_s * cam.px_per_cm_full
            raise SpecError(f"targets.linear_speed_px_s = {tg.linear_speed_px_s:g} takes the disk out of the "
                            f"{2 * half[0]:g} x {2 * half[1]:g} cm field during the {look_s:.2f} s look (it may start "
                            f"{protocol['start_box_cm']:g} cm off home): at most {v_max:.0f} px/s is allowed here")
    if "circular" in motions:
        off = math.hypot(tg.circle_centre_xy_cm[0] - geo.home_xyz_cm[0], tg.circle_centre_xy_cm[1] - geo.home_xyz_cm[1])
        if off + tg.circle_radius_cm > room:
            raise SpecError(f"targets.circle_radius_cm = {tg.circle_radius_cm:g} with the shaft {off:.1f} cm off home "
                            f"leaves the field: radius + offset must be at most {room:.1f} cm")


def make_tasks(spec: PlantSpec, protocol: dict, cal_task: dict, seed: int, motions, horizons, trials: int,
               estimator: str, latency, images: int | None = None, interval_s: float | None = None) -> list[dict]:
    """One task per (motion, horizon, trial), in Table 4.2's row order; each trial's seed
    derives from (seed, row name, trial index) alone."""
    n_images = int(protocol["images"] if images is None else images)
    dt = float(protocol["interval_s"] if interval_s is None else interval_s)
    if estimator not in ESTIMATORS:
        raise ValueError(f"unknown estimator {estimator!r}; choose from {', '.join(ESTIMATORS)}")
    if estimator.startswith("thesis") and n_images != 3:
        raise ValueError(f"the thesis's estimator takes exactly 3 images, not {n_images}")
    check_in_view(spec, protocol, motions, n_images, dt)
    spec_dict = spec.as_dict()
    tasks = []
    for motion in motions:
        for T in horizons:
            row = row_name(motion, T)
            for i in range(trials):
                tasks.append({**trial_task(spec_dict, cal_task, protocol, i, derive_seed(seed, EXPERIMENT, row, i),
                                           motion, T, estimator, latency, n_images, dt), "row": row})
    return tasks


def trial_task(spec_dict: dict, cal_task: dict, protocol: dict, trial: int, seed: int, motion: str, horizon_s: float,
               estimator: str, latency, images: int, interval_s: float) -> dict:
    """The task of one look-then-move trial (Table 4.2's and the timing experiment's)."""
    return {"spec": spec_dict, "calibration": cal_task, "trial": trial, "seed": seed, "motion": motion,
            "horizon_s": float(horizon_s), "images": int(images), "interval_s": float(interval_s),
            "latency_s": latency, "estimator": estimator, "sigma_px": float(protocol["sigma_px"]),
            "settle_s": float(protocol["settle_s"]), "start_box_cm": float(protocol["start_box_cm"])}


def summarise(trials: pd.DataFrame) -> pd.DataFrame:
    """Table 4.2: one line per row, mean and standard deviation of the absolute errors (the
    thesis's statistic), with the signed ones beside them."""
    lines = []
    for row, g in trials.groupby("row", sort=False):
        ok = g[g.status == "ok"]
        line = {"row": row, "motion": g.motion.iloc[0], "axis": g.axis.iloc[0], "horizon": g.horizon.iloc[0]}
        for a in ("x", "y"):
            e = ok[f"err_{a}"]
            line[f"mean_err_{a}"] = float(e.abs().mean()) if len(e) else math.nan
            line[f"std_{a}"] = float(e.abs().std(ddof=1)) if len(e) > 1 else math.nan
        for a in ("x", "y"):
            e = ok[f"err_{a}"]
            line[f"mean_signed_err_{a}"] = float(e.mean()) if len(e) else math.nan
            line[f"std_signed_{a}"] = float(e.std(ddof=1)) if len(e) > 1 else math.nan
        line.update(trials=len(g), ok=len(ok), lost=int((g.status == "lost").sum()),
                    unreachable=int((g.status == "unreachable").sum()),
                    **({"faults": int(g.status.str.startswith("fault:").sum())}
                       if g.status.str.startswith("fault:").any() else {}))
        lines.append(line)
    return pd.DataFrame(lines)
