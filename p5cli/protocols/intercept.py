"""Look-then-move interception: Table 4.2 (thesis ch. IV p. 72-75, the listing's MAIN loop).

One trial: the arm at home; the disk moving; ``images`` snaps ``interval_s`` apart (the
program snaps, waits, snaps: the field sync makes the real spacing 17/60 s); the
calculation (centres, estimate, calibration, kinematics; its wall time measured around
the real code); the sim clock advanced by the calculation's latency; the catch-up guard;
the move; a wait until ``horizon`` s after the last image; a last snap; the error =
object centre minus the laser spot's calibrated pixel, full-frame centred px.
``timing`` runs the same trial up to the move; ``compare-estimators`` and ``p5 sweep``
run it with other settings.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import click
import numpy as np
import pandas as pd

from ..calibration import Calibration
from ..estimation import catch_up_hold
from ..estimation.thesis import catch_up, listing_estimate, listing_p
from ..estimation.predictors import PREDICTORS, make_predictor
from ..experiment import Context, Experiment, Outcome
from ..kinematics import UnreachableError, fk, home_joints, working_joints
from ..plant import Plant, PlantSpec
from ..plant.spec import SpecError
from ..plant.targets import thesis_circular, thesis_linear
from ..seeding import derive_seed
from ..settings import SettingsError
from ..vision import crosshairs_centre, zoomed_to_centred

#: Table 4.2's target motions (linear along base x or y, the circle): the one definition.
MOTIONS = ("linear-x", "linear-y", "circular")
#: The predictors a look-then-move trial can use (``p5cli.estimation.predictors``).
ESTIMATORS = PREDICTORS
MAX_HORIZON_S = 60.0
MAX_INTERVAL_S = 5.0
IMAGES_RANGE = (2, 100)
MAX_LATENCY_S = 10.0


@dataclass(frozen=True)
class LookSettings:
    """The look-then-move trial's settings (experiments/intercept.toml), checked here for
    every caller: the CLI, ``p5 sweep``, timing and compare-estimators."""

    images: int
    interval_s: float
    latency_s: float | str          # sim s of the calculation, or "measured" (this machine's wall time)
    estimator: str
    sigma_px: float
    settle_s: float
    start_box_cm: float
    horizons_s: tuple[float, ...]
    trials: int
    change_px: int                  # the listing's change test, INTEGER zoomed px (illegible in the scan; see the TOML)
    motions: tuple[str, ...] = ("linear-y", "linear-x")
    loops: str = "chain"            # "chain": a row's loops in order on one plant, PREV carried (the thesis's run);
                                    # "independent": every trial on a plant of its own from home, PREV = home

    def __post_init__(self):
        check_estimator(self.estimator, self.images)
        if self.change_px < 0:
            raise SettingsError(f"change_px must be a whole number of pixels >= 0, not {self.change_px}")
        check_images(self.images)
        check_interval(self.interval_s)
        check_latency(self.latency_s)
        check_horizons(self.horizons_s)
        for m in self.motions:
            if m not in MOTIONS:
                raise SettingsError(f"unknown motion {m!r}; choose from {', '.join(MOTIONS)}")
        if self.trials < 1:
            raise SettingsError(f"trials must be at least 1, not {self.trials}")
        if self.loops not in LOOPS:
            raise SettingsError(f"loops must be one of {', '.join(LOOPS)}, not {self.loops!r}")


#: How a row's trials run (LookSettings.loops).
LOOPS = ("chain", "independent")


def check_estimator(estimator: str, images: int) -> None:
    if estimator not in ESTIMATORS:
        raise SettingsError(f"unknown estimator {estimator!r}; choose from {', '.join(ESTIMATORS)}", "--estimator")
    if estimator.startswith("thesis") and images != 3:
        raise SettingsError(f"the thesis's estimator takes exactly 3 images, not {images}; use --estimator cv, ca, "
                            f"circle or select for more", "--images")


def check_images(images) -> None:
    lo, hi = IMAGES_RANGE
    if isinstance(images, bool) or not isinstance(images, int) or not lo <= images <= hi:
        raise SettingsError(f"images must be a whole number in [{lo}, {hi}], not {images!r}", "--images")


def check_interval(interval_s) -> None:
    if isinstance(interval_s, bool) or not isinstance(interval_s, (int, float)) or not 0 < interval_s <= MAX_INTERVAL_S:
        raise SettingsError(f"the interval must be seconds in (0, {MAX_INTERVAL_S:g}], not {interval_s!r}", "--interval")


def check_latency(latency_s) -> None:
    if latency_s == "measured":
        return
    if isinstance(latency_s, bool) or not isinstance(latency_s, (int, float)) or not 0 <= latency_s <= MAX_LATENCY_S:
        raise SettingsError(f"{latency_s!r}: use 'thesis' (experiments/intercept.toml's), 'measured' (this machine's "
                            f"wall time) or seconds in [0, {MAX_LATENCY_S:g}]", "--latency")


def horizon_error(shown: str) -> str:
    return (f"{shown} is not an estimation time in seconds in (0, {MAX_HORIZON_S:g}]; e.g. --horizon 5 or "
            f"--horizon 3,5,7,9")


def check_horizons(horizons) -> None:
    if not horizons:
        raise SettingsError("give at least one estimation time", "--horizon")
    for h in horizons:
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not 0 < h <= MAX_HORIZON_S:
            raise SettingsError(horizon_error(repr(h)), "--horizon")


@dataclass(frozen=True)
class LookTask:
    """One look-then-move trial: the plant, calibration, seed and the settings it runs."""

    spec: PlantSpec
    calibration: Calibration
    trial: int
    seed: int
    motion: str
    horizon_s: float
    images: int
    interval_s: float
    latency_s: float | str
    estimator: str
    sigma_px: float
    settle_s: float
    start_box_cm: float
    change_px: int
    row: str = ""


def look_task(spec: PlantSpec, cal: Calibration, look: LookSettings, trial: int, seed: int, motion: str,
              horizon_s: float, row: str = "") -> LookTask:
    """The task of one trial with ``look``'s settings."""
    return LookTask(spec, cal, trial, seed, motion, float(horizon_s), int(look.images), float(look.interval_s),
                    look.latency_s, look.estimator, float(look.sigma_px), float(look.settle_s),
                    float(look.start_box_cm), int(look.change_px), row)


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


def centre_px(frame, integer: bool = False):
    """The disk's cross-hairs centre in full-frame centred px (the listing's camera
    coordinates), or None; ``integer``: from the INTEGER zoomed centre the listing had."""
    c = crosshairs_centre(frame.binary, integer=integer)
    return None if c is None else zoomed_to_centred(np.array(c, dtype=float))


def listing_path(task: LookTask) -> bool:
    """Whether the trial runs the listing as it ran (estimator "thesis"): INTEGER zoomed
    centres end to end, the change test and the catch-up mode."""
    return task.estimator == "thesis"


def calculate(frames, cal: Calibration, T_base_link5, task: LookTask, prev_xy_cm=None):
    """The images to joint angles (the timed part): centres, estimate, calibration, IK.

    Estimator "thesis" is the listing as it ran (``estimation.thesis.listing_estimate``):
    INTEGER zoomed centres, the change test, the estimate in zoomed px and only then the
    P vector's full-frame px; a still object goes to the catch-up mode (``catch_up``),
    whose PREV starts at home, the program's initial value.  The others work on the
    fractional centres' full-frame px with the frames' exposure times.  The prediction is
    for ``horizon_s`` after the last image.  ``prev_xy_cm``: the listing's PREV, where the
    program last sent the arm (base x, y cm; None: the pose of ``T_base_link5``, home,
    the program's initial value).  Returns (q, predicted px, base target, status,
    branch, pbuf): branch "estimate", "catch-up" (the arm sent to PREV, or where the object
    was last seen when that is outside PREV's box) or "catch-up hold" (that point is where
    the arm already is: it stays); pbuf the listing's INTEGER centres (None off the
    listing's path)."""
    pbuf = None
    if listing_path(task):
        pbuf = [crosshairs_centre(f.binary, integer=True) for f in frames]
        if any(c is None for c in pbuf):
            return None, None, None, "lost", "", pbuf
        branch, eav = listing_estimate(pbuf, task.interval_s, task.horizon_s, task.change_px)
        pred = listing_p(eav)
        target = cal.pointer_target(pred, T_base_link5)
        if branch == "still":
            here = T_base_link5[:2, 3]
            prev = here if prev_xy_cm is None else np.asarray(prev_xy_cm, dtype=float)
            target, _prev = catch_up(target, prev)
            branch = "catch-up hold" if np.array_equal(target, here) else "catch-up"
    else:
        branch, obs = "estimate", []
        for f in frames:
            c = centre_px(f)
            if c is None:
                return None, None, None, "lost", "", pbuf
            obs.append(c)
        t = np.array([f.t_s for f in frames]) - frames[-1].t_s
        predictor = make_predictor(task.estimator, sigma_px=task.sigma_px, dt_s=task.interval_s)
        pred, _cov = predictor.fit(t, np.array(obs)).predict(task.horizon_s)
        target = cal.pointer_target(pred, T_base_link5)
    try:
        q = working_joints(*target)
    except UnreachableError:
        return None, pred, target, "unreachable", branch, pbuf
    return q, pred, target, "ok", branch, pbuf


def look_and_move(task: LookTask, plant: Plant, rng: np.random.Generator, look_frames: list | None = None,
                  prev_xy_cm=None) -> dict:
    """Setup, images, calculation, latency, guard and move; leaves the plant after the move.
    The look's clean images are left in ``plant.frames_seen``; given ``look_frames`` (those
    of a run with the same seed), the look uses them instead of rendering again.
    ``prev_xy_cm``: the listing's PREV (None: home).  The record's ``prev_x_cm``,
    ``prev_y_cm`` are the PREV the loop leaves: where the arm was sent (unchanged when it
    was not sent anywhere)."""
    spec, cal = plant.spec, task.calibration
    plant.frames_seen, plant.frames_given = [], list(look_frames or [])
    plant.laser_on = False  # the pointer's pixel is known from the calibration
    q_home = home_joints()
    plant.step(task.settle_s)
    target_motion = draw_motion(spec, task.motion, rng, task.start_box_cm, plant.now)
    plant.place_object(target_motion)
    frames = []
    for k in range(int(task.images)):
        if k:
            plant.step(task.interval_s)
        frames.append(plant.snap())
    plant.frames_given = []
    t3 = frames[-1].t_s
    T05 = fk(q_home)  # the pose the program commanded
    t_wall = time.perf_counter()
    q, pred, target, status, branch, pbuf = calculate(frames, cal, T05, task, prev_xy_cm)
    calc_wall_s = time.perf_counter() - t_wall
    look = look_differences(frames if pbuf is None else None, pbuf)
    latency = calc_wall_s if task.latency_s == "measured" else float(task.latency_s)
    plant.step(latency)
    # the motion's sign in the image (camera x = base x, camera y = base -y); NaN on the circle
    if task.motion == "linear-x":
        direction = math.copysign(1.0, target_motion.vx_cm_s)
    elif task.motion == "linear-y":
        direction = -math.copysign(1.0, target_motion.vy_cm_s)
    else:
        direction = math.nan
    rec = {"status": status, "direction_px": direction, "t_images_s": [round(f.t_s, 6) for f in frames], "t3_s": t3,
           "calc_wall_s": calc_wall_s, "latency_s": latency,
           "pred_x": pred[0] if pred is not None else math.nan, "pred_y": pred[1] if pred is not None else math.nan,
           "target_x_cm": target[0] if target is not None else math.nan,
           "target_y_cm": target[1] if target is not None else math.nan,
           "hold": False, "move_s": math.nan, "settled": False, "branch": branch, **look}
    prev = T05[:2, 3] if prev_xy_cm is None else np.asarray(prev_xy_cm, dtype=float)
    rec.update(prev_x_cm=float(prev[0]), prev_y_cm=float(prev[1]))
    if status != "ok":
        return rec
    rec.update(prev_x_cm=float(target[0]), prev_y_cm=float(target[1]))  # UPDATE PREV VALUES: where the arm is sent
    if branch == "catch-up hold" or (not listing_path(task) and catch_up_hold(target, T05[:2, 3])):
        rec.update(hold=True, move_s=0.0, settled=True)
        return rec
    res = plant.move_to(q)
    rec.update(move_s=res.duration_s, settled=res.settled)
    return rec


def look_differences(frames, centres=None) -> dict:
    """The look's INTEGER cross-hairs centres (zoomed px, the listing's) as the estimator
    sees them: ``d2_x``, ``d2_y``, the second difference c_last - 2 c_mid + c_first of the
    last three images (non-zero: an "event", which the thesis's estimator multiplies by
    T/dT), and ``d13_x``, ``d13_y``, the displacement from the first image to the last;
    NaN when a frame lost the disk.  ``centres``: those centres already found (the
    listing's pbuf), else they are found in ``frames``."""
    if centres is None:
        centres = [crosshairs_centre(f.binary, integer=True) for f in frames[-3:]]
    cs = list(centres)[-3:]
    if len(cs) < 3 or any(c is None for c in cs):
        return {"d2_x": math.nan, "d2_y": math.nan, "d13_x": math.nan, "d13_y": math.nan}
    (x1, y1), (x2, y2), (x3, y3) = cs
    return {"d2_x": x3 - 2 * x2 + x1, "d2_y": y3 - 2 * y2 + y1, "d13_x": x3 - x1, "d13_y": y3 - y1}


def intercept_trial(task: LookTask) -> dict:
    """One Table 4.2 trial: look, move, wait until ``horizon_s`` after the last image, snap;
    err = object centre minus the laser's calibrated pixel (full-frame px)."""
    return _intercept(task)[0]


@dataclass(frozen=True)
class RowTask:
    """A row's loops run as the thesis's modified program ran them (ch. IV): one after
    another on one plant, "the robot directed back to its home position" after each, the
    listing's PREV carried from loop to loop.  The plant is seeded with the first loop's
    seed, so the chain's first loop is that trial run alone."""

    loops: tuple[LookTask, ...]

    @property
    def spec(self) -> PlantSpec:
        return self.loops[0].spec

    @property
    def seed(self) -> int:
        return self.loops[0].seed


def row_tasks(tasks: list[LookTask], loops: str) -> list:
    """``tasks`` (in row order) as ``loops`` runs them: one RowTask per row ("chain") or
    the trials themselves ("independent")."""
    if loops == "independent":
        return list(tasks)
    rows: dict[str, list[LookTask]] = {}
    for t in tasks:
        rows.setdefault(t.row, []).append(t)
    return [RowTask(tuple(v)) for v in rows.values()]


def row_or_trial(task) -> list[dict] | dict:
    """A runner task of the Table 4.2 commands: a row's chain (its records) or one trial."""
    return row_chain(task) if isinstance(task, RowTask) else intercept_trial(task)


def row_chain(task: RowTask) -> list[dict]:
    """The row's records in loop order.  Between loops the arm moves home (a real move;
    ``home_s``) and the next loop's setup waits its ``settle_s`` there as the first did; each
    loop draws its own target motion from its own seed (the object set going again), so a
    loop differs from its trial run alone only by where the plant was left and by PREV."""
    q_home = home_joints()
    records, prev = [], None
    with Plant(seed=task.seed, spec=task.spec) as plant:
        for k, loop in enumerate(task.loops):
            home_s = plant.move_to(q_home).duration_s if k else 0.0
            t_start = plant.now
            rec, _seen = _loop(loop, plant, None, prev)
            prev = (rec["prev_x_cm"], rec["prev_y_cm"])
            records.append({**rec, "home_s": home_s, "t_start_s": t_start})
    return records


@dataclass(frozen=True)
class BranchTask:
    """One look and every estimator in ``estimators`` applied to it: ``look`` is the first
    estimator's trial; the others are the same trial with their own estimator."""

    look: LookTask
    estimators: tuple[str, ...]

    @property
    def spec(self) -> PlantSpec:
        return self.look.spec

    @property
    def seed(self) -> int:
        return self.look.seed


def branch_trial(task: BranchTask) -> list[dict]:
    """``intercept_trial`` for each estimator, the look rendered once: each later run of the
    same seed is given the first run's look images (``Plant.frames_given``), so every
    record is the one its own trial gives."""
    records, frames = [], None
    for est in task.estimators:
        rec, seen = _intercept(replace(task.look, estimator=est), frames)
        frames = seen if frames is None else frames
        records.append(rec)
    return records


def _intercept(task: LookTask, look_frames: list | None = None) -> tuple[dict, list]:
    """The trial's record, and the look's clean images: one loop on a plant of its own."""
    with Plant(seed=task.seed, spec=task.spec) as plant:
        return _loop(task, plant, look_frames)


def _loop(task: LookTask, plant: Plant, look_frames: list | None = None, prev_xy_cm=None) -> tuple[dict, list]:
    """One loop of the program on ``plant`` with the arm at home: look, move, wait until
    ``horizon_s`` after the last image, snap, the error; the record and the look's images."""
    cal = task.calibration
    rng = np.random.default_rng([task.seed, 1])
    t0 = plant.now
    rec = look_and_move(task, plant, rng, look_frames, prev_xy_cm)
    seen, plant.frames_seen = plant.frames_seen, None
    err = (math.nan, math.nan)
    if rec["status"] == "ok":
        plant.step(max(0.0, rec["t3_s"] + task.horizon_s - plant.now))
        frame = plant.snap()
        c = centre_px(frame, integer=listing_path(task))
        if c is None:
            rec["status"] = "lost"
        else:
            err = tuple(c - cal.laser_px)
        rec["t_final_s"] = frame.t_s
    ox, oy = plant.object_xy()
    sim_s = plant.now - t0
    motion = task.motion
    return {"row": task.row, "trial": task.trial, "seed": task.seed, "motion": motion.split("-")[0],
            "axis": motion.split("-")[1] if "-" in motion else "", "horizon": task.horizon_s,
            "status": rec["status"], "err_x": err[0], "err_y": err[1], "estimator": task.estimator,
            "images": task.images, "interval_s": task.interval_s,
            **{k: v for k, v in rec.items() if k not in ("status", "t_images_s")},
            "t1_s": rec["t_images_s"][0], "object_x_cm": ox, "object_y_cm": oy, "sim_s": sim_s}, seen


# ----------------------------------------------------------------- Table 4.2
SUMMARY_COLUMNS = {
    "mean_err_x": "mean of |err_x| over ok trials, full-frame px (the thesis's 'mean error': see docs/experiments.md)",
    "mean_err_y": "mean of |err_y|",
    "std_x": "standard deviation (ddof=1) of |err_x|",
    "std_y": "standard deviation of |err_y|",
    "mean_signed_err_x": "mean of err_x = object minus laser spot, signed",
    "mean_signed_err_y": "mean of signed err_y",
    "std_signed_x": "standard deviation of signed err_x",
    "std_signed_y": "standard deviation of signed err_y",
    "median_err_x": "median of |err_x| over ok trials (beside the mean: a few large errors move a mean, not a median)",
    "median_err_y": "median of |err_y|",
    "events_x": "fraction of ok trials whose look's INTEGER zoomed centres have a non-zero second difference in x "
                "(an 'event': the thesis's estimator multiplies it by T/dT)",
    "events_y": "the same in y",
    "catch_up": "fraction of trials whose look took the listing's catch-up branch (an object called still)",
    "trials": "trials run", "ok": "trials with an error measured",
    "lost": "object not found in a frame", "unreachable": "target outside the arm's reach",
}


def row_name(motion: str, horizon: float) -> str:
    """Table 4.2's row names: ``linear y T=5``, ``circular T=9``."""
    t = f"{horizon:g}"
    return f"circular T={t}" if motion == "circular" else f"linear {motion[-1]} T={t}"


def look_duration_s(spec: PlantSpec, look: LookSettings) -> float:
    """How long a look takes: the images' spacing, plus a frame of sync wait and readout
    before each."""
    return (look.images - 1) * look.interval_s + look.images * 2.0 / spec.camera.fps


def field_room_cm(spec: PlantSpec) -> float:
    """How far the disk's centre may go from home and keep the whole disk in view, cm."""
    cam = spec.camera
    return min(n / 2 / cam.px_per_cm_full for n in cam.full_size_px) - spec.object.radius_cm


def in_view_start_box_cm(spec: PlantSpec, look: LookSettings) -> float:
    """The largest start box (cm off home on each axis) from which a linear motion stays in
    view for the whole of ``look``, rounded down to a mm: a longer look must start nearer home."""
    v = spec.targets.linear_speed_px_s / spec.camera.px_per_cm_full
    return max(math.floor(10 * (field_room_cm(spec) - v * look_duration_s(spec, look))) / 10, 0.0)


def check_in_view(spec: PlantSpec, look: LookSettings, motions) -> None:
    """SpecError unless the disk stays inside the camera's field for the whole look (the
    images a trial takes from home), wherever the settings may start it: a linear motion
    from start_box_cm off home moving away for the look; the circle about its centre."""
    cam, geo, tg = spec.camera, spec.geometry, spec.targets
    half = [n / 2 / cam.px_per_cm_full for n in cam.full_size_px]  # the field's half-width, half-height at the table
    room = field_room_cm(spec)
    look_s = look_duration_s(spec, look)
    if any(m.startswith("linear") for m in motions):
        v = tg.linear_speed_px_s / cam.px_per_cm_full
        reach = float(look.start_box_cm) + v * look_s
        if reach > room:
            v_max = max(room - float(look.start_box_cm), 0.0) / look_s * cam.px_per_cm_full
            raise SpecError(f"targets.linear_speed_px_s = {tg.linear_speed_px_s:g} takes the disk out of the "
                            f"{2 * half[0]:g} x {2 * half[1]:g} cm field during the {look_s:.2f} s look (it may start "
                            f"{look.start_box_cm:g} cm off home): at most {v_max:.0f} px/s is allowed here")
    if "circular" in motions:
        off = math.hypot(tg.circle_centre_xy_cm[0] - geo.home_xyz_cm[0], tg.circle_centre_xy_cm[1] - geo.home_xyz_cm[1])
        if off + tg.circle_radius_cm > room:
            raise SpecError(f"targets.circle_radius_cm = {tg.circle_radius_cm:g} with the shaft {off:.1f} cm off home "
                            f"leaves the field: radius + offset must be at most {room:.1f} cm")


def snap_spacing_s(spec: PlantSpec, interval_s: float) -> float:
    """The time from one snap of a look to the next: the frame's readout, the program's
    wait, then the next field sync (17/60 s for the thesis's 0.25 s)."""
    cam = spec.camera
    fields = (interval_s + max(1, int(cam.readout_frames)) / cam.fps) * cam.sync_hz
    return math.ceil(fields - 1e-9) / cam.sync_hz


def linear_displacement_px(spec: PlantSpec, look: LookSettings) -> float:
    """How far a linear motion moves from the look's first image to its last, zoomed px
    (the unit of the listing's change test)."""
    return spec.targets.linear_speed_px_s * (look.images - 1) * snap_spacing_s(spec, look.interval_s) / spec.camera.zoom


def circular_displacement_px(spec: PlantSpec, look: LookSettings) -> float:
    """The smallest larger component, max(|dx|, |dy|), of the circle's move from the look's
    first image to its last, zoomed px: its chord 2 r sin(w t / 2) where it runs at 45
    degrees to both axes (chord / sqrt 2); the listing's change test compares both."""
    tg, cam = spec.targets, spec.camera
    r_px = tg.circle_radius_cm * cam.px_per_cm_full / cam.zoom
    t = (look.images - 1) * snap_spacing_s(spec, look.interval_s)
    return 2 * r_px * math.sin(2 * math.pi * tg.circle_rpm / 60 * t / 2) / math.sqrt(2)


def check_change_threshold(spec: PlantSpec, look: LookSettings, motions) -> None:
    """SpecError when the listing's change test would call a moving object still: "still"
    is |DX| and |DY| both below the threshold, on INTEGER centres, so the threshold must be
    below the smallest whole-pixel displacement each motion shows from image 1 to image 3:
    floor of the linear motion's, floor of the circle's larger component where it is
    least (one pixel lower still when a centre flickers)."""
    if look.estimator != "thesis":
        return
    checks = []
    if any(m.startswith("linear") for m in motions):
        checks.append(("linear motion's", linear_displacement_px(spec, look),
                       f"targets.linear_speed_px_s = {spec.targets.linear_speed_px_s:g}"))
    if "circular" in motions:
        checks.append(("circle's larger component of", circular_displacement_px(spec, look),
                       f"a {spec.targets.circle_radius_cm:g} cm circle at {spec.targets.circle_rpm:g} rpm"))
    for what, d, why in checks:
        if look.change_px >= math.floor(d):
            raise SpecError(f"change_px = {look.change_px} is not below the {what} {d:.2f} zoomed px from image 1 to "
                            f"image 3 ({why}), {math.floor(d)} in whole pixels: the listing's change test would call "
                            f"the moving object still; use at most {math.floor(d) - 1}")


def look_tasks(spec: PlantSpec, cal: Calibration, look: LookSettings, seed: int, motions=None, horizons=None,
               trials: int | None = None) -> list[LookTask]:
    """One task per (motion, horizon, trial), in Table 4.2's row order; each trial's seed
    derives from (seed, row name, trial index) alone, so every estimator and look sees
    the same trials."""
    motions = look.motions if motions is None else motions
    horizons = look.horizons_s if horizons is None else horizons
    n = look.trials if trials is None else trials
    check_in_view(spec, look, motions)
    check_change_threshold(spec, look, motions)
    return [look_task(spec, cal, look, i, derive_seed(seed, "intercept", row_name(m, T), i), m, T, row_name(m, T))
            for m in motions for T in horizons for i in range(n)]


def summarise_table(trials: pd.DataFrame) -> pd.DataFrame:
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
        for a in ("x", "y"):
            e = ok[f"err_{a}"]
            line[f"median_err_{a}"] = float(e.abs().median()) if len(e) else math.nan
            d2 = ok[f"d2_{a}"].dropna() if f"d2_{a}" in ok else pd.Series(dtype=float)
            line[f"events_{a}"] = float((d2 != 0).mean()) if len(d2) else math.nan
        branch = g.branch.fillna("") if "branch" in g else pd.Series([""] * len(g))
        line["catch_up"] = float(branch.astype(str).str.startswith("catch-up").mean()) if len(g) else math.nan
        line.update(trials=len(g), ok=len(ok), lost=int((g.status == "lost").sum()),
                    unreachable=int((g.status == "unreachable").sum()),
                    **({"faults": int(g.status.str.startswith("fault:").sum())}
                       if g.status.str.startswith("fault:").any() else {}))
        lines.append(line)
    return pd.DataFrame(lines)


def plot_table_42(summary: pd.DataFrame, path: Path) -> None:
    """Mean |error| against T per motion block, simulated (bars: sd) beside the thesis's."""
    from ..plots import pyplot, save
    from ..reference import thesis_tables

    ref = thesis_tables()
    ref = ref[ref.table == "4.2"]
    groups = [(m, a) for m, a in summary[["motion", "axis"]].drop_duplicates().itertuples(index=False)]
    plt = pyplot()
    fig, axes = plt.subplots(1, len(groups), figsize=(4.5 * len(groups), 4), squeeze=False)
    for ax, (motion, axis) in zip(axes[0], groups):
        g = summary[(summary.motion == motion) & (summary.axis == axis)].sort_values("horizon")
        for q, colour in (("x", "C0"), ("y", "C1")):
            ax.errorbar(g.horizon, g[f"mean_err_{q}"], yerr=g[f"std_{q}"], color=colour, marker="o", capsize=3,
                        label=f"simulated |err {q}|")
            th = ref[ref.row.isin(g.row) & (ref.quantity == f"mean_err_{q}")].set_index("row").reindex(g.row)
            ax.plot(g.horizon, th.value.to_numpy(), color=colour, ls="--", marker="s", mfc="none",
                    label=f"thesis {q}")
        ax.set(title=f"{motion} {axis}".strip(), xlabel="estimation time T (s)", ylabel="mean error (full-frame px)")
        ax.legend(fontsize=8)
    fig.suptitle("Table 4.2: overall system error, simulated (bars: sd) and thesis")
    save(fig, path)


# ----------------------------------------------------------------- CLI options
def _horizons_option(ctx, param, value):
    """--horizon 5, --horizon 3,5,7,9 or --horizon 3 --horizon 5 -> [floats] (None: the TOML's)."""
    if not value:
        return None
    out = []
    for text in value:
        for part in text.split(","):
            try:
                h = float(part)
            except ValueError:
                h = math.nan
            if not 0 < h <= MAX_HORIZON_S:
                raise click.BadParameter(horizon_error(repr(part.strip())))
            out.append(h)
    return tuple(dict.fromkeys(out))


def _latency_option(ctx, param, value):
    if value in ("thesis", "measured"):
        return value
    try:
        v = float(value)
    except ValueError:
        v = math.nan
    try:
        check_latency(v)
    except SettingsError:
        raise click.BadParameter(f"{value!r}: use 'thesis' (experiments/intercept.toml's), 'measured' (this "
                                 f"machine's wall time) or seconds in [0, {MAX_LATENCY_S:g}]") from None
    return v


def look_options() -> list:
    """The options every look-then-move command takes (Table 4.2's and the sweep's knobs)."""
    return [
        click.option("--horizon", "horizons", multiple=True, callback=_horizons_option, metavar="T[,T...]",
                     help="Estimation time(s) T in s, repeatable or comma-separated (default 3,5,7,9)."),
        click.option("--estimator", type=click.Choice(list(ESTIMATORS)), default=None,
                     help="thesis (default): the listing's arithmetic (which made Table 4.2); thesis-text: its "
                          "equations; cv, ca: Kalman filters; circle: a circle fit; select: the better of cv and "
                          "circle."),
        click.option("--images", type=click.IntRange(*IMAGES_RANGE), default=None,
                     help="Images before the prediction (default 3; the thesis's estimator takes exactly 3)."),
        click.option("--interval", "interval_s", type=click.FloatRange(0.0, MAX_INTERVAL_S, min_open=True),
                     default=None, help="Wait between snaps, s (default 0.25, the thesis's)."),
        click.option("--latency", default="thesis", show_default=True, callback=_latency_option,
                     help="Sim time the calculation takes: 'thesis' (experiments/intercept.toml), "
                          "'measured' (this machine's wall time) or seconds."),
    ]


def configure_look(look: LookSettings, opts: dict) -> LookSettings:
    """``look`` with the look options applied (each checked by LookSettings itself)."""
    changes = {}
    if opts.get("horizons"):
        changes["horizons_s"] = tuple(opts["horizons"])
    for key, field in (("estimator", "estimator"), ("images", "images"), ("interval_s", "interval_s")):
        if opts.get(key) is not None:
            changes[field] = opts[key]
    if opts.get("latency") not in (None, "thesis"):
        changes["latency_s"] = opts["latency"]
    if opts.get("trials") is not None:
        changes["trials"] = opts["trials"]
    return replace(look, **changes)


# ----------------------------------------------------------------- the experiments
AXES = {"x": ("linear-x",), "y": ("linear-y",), "both": ("linear-y", "linear-x")}


class Intercept(Experiment):
    """Table 4.2 for some motions: trials.csv, summary.csv, comparison.csv, table-4.2.png."""

    settings_class = LookSettings
    settings_name = "intercept"
    table = "4.2"
    calibration = True
    count = "trials"
    count_help = "Trials per row (default 100, the thesis's)."
    quick = {"trials": 10}
    studied = True
    filmable = True
    plots = ("table-4.2.png",)
    units = "full-frame px (X = 2x - 256, Y = 2y - 240); err = object centre minus laser spot"

    def __init__(self, name: str, motions: tuple[str, ...], title: str, help: str, axis_option: bool,
                 films: tuple[str, ...] = (), quick_films: tuple[str, ...] = ()):
        self.name, self.motions, self.title, self.help, self.axis_option = name, motions, title, help, axis_option
        self.films, self.quick_films = films, quick_films

    def default_settings(self, path=None, spec=None):
        return replace(super().default_settings(path, spec), motions=self.motions)

    def study_settings(self, settings, counts):
        return replace(settings, trials=counts["intercept_trials"])

    def rows(self, settings) -> int:
        """How many Table 4.2 rows ``settings`` run (motion x horizon)."""
        return len(settings.motions) * len(settings.horizons_s)

    def options(self):
        axis = [click.option("--axis", type=click.Choice(list(AXES)), default="both", show_default=True,
                             help="Pure x motion, pure y motion, or both (Table 4.2's two linear blocks).")]
        return (axis if self.axis_option else []) + look_options()

    def configure(self, settings, opts):
        if self.axis_option and opts.get("axis"):
            settings = replace(settings, motions=AXES[opts["axis"]])
        return configure_look(settings, opts)

    def tasks(self, ctx: Context):
        return row_tasks(look_tasks(ctx.spec, ctx.calibration, ctx.settings, ctx.seed), ctx.settings.loops)

    trial = staticmethod(row_or_trial)

    def summarise(self, ctx: Context, records: list) -> Outcome:
        trials = pd.DataFrame([r for rec in records for r in (rec if isinstance(rec, list) else [rec])])
        return Outcome(trials, summarise_table(trials), float(trials.sim_s.sum()),
                       manifest={"summary_columns": SUMMARY_COLUMNS})

    def plot(self, ctx, outcome, out: Path) -> None:
        plot_table_42(outcome.summary, out / "table-4.2.png")

    def headline(self, comparison):
        return comparison[comparison.quantity.str.startswith("mean_err")]


LINEAR = Intercept("intercept-linear", AXES["both"],
                   "Table 4.2: overall system error, linear motion (full-frame px, mean |error|)",
                   "Table 4.2, linear motion: three images, predict T ahead, move, error at T (full-frame px).",
                   axis_option=True, films=("linear x T=5", "linear y T=5"), quick_films=("linear x T=5",))
CIRCULAR = Intercept("intercept-circular", ("circular",),
                     "Table 4.2: overall system error, circular motion (full-frame px, mean |error|)",
                     "Table 4.2, circular motion (10.16 cm at 1.5 rpm): the same look-then-move trials.",
                     axis_option=False, films=("circular T=5",))
