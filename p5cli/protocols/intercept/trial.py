"""One Table 4.2 trial and a row's chain of them: look, calculate, move, the final snap
(thesis ch. IV p. 72-75 and the listing)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ...calibration import Calibration
from ...estimation import catch_up_hold
from ...estimation.predictors import make_predictor
from ...estimation.thesis import catch_up, listing_estimate, listing_p
from ...names import Table42Row
from ...kinematics import fk, home_joints, UnreachableError, working_joints
from ...plant import Plant, PlantSpec
from ...plant.targets import thesis_circular, thesis_linear
from ...seeding import derive_seed
from ...vision import crosshairs_centre, zoomed_to_centred
from .look import check_change_threshold, check_in_view, row_name
from .records import Calculation, ChainRecord, InterceptRecord, LookOutcome
from .settings import imm_settings, LookSettings, MOTIONS, ORACLE


@dataclass(frozen=True)
class LookTask:
    """One look-then-move trial: the plant, calibration, its index and seed, its motion and
    horizon (its Table 4.2 row), and the look's settings it runs (``settings``: the images,
    their spacing, the estimator, ...; its rows and trial count are the experiment's)."""

    spec: PlantSpec
    calibration: Calibration
    trial: int
    seed: int
    motion: str
    horizon_s: float
    settings: LookSettings
    row: str = ""
    recorder: Any = field(default=None, compare=False, repr=False)  # p5 record's, filming the trial's plant


def look_task(spec: PlantSpec, cal: Calibration, look: LookSettings, trial: int, seed: int, motion: str,
              horizon_s: float, row: str = "") -> LookTask:
    """The task of one trial with ``look``'s settings."""
    return LookTask(spec, cal, trial, seed, motion, float(horizon_s), look, row)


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
    """The disk's cross-hairs centre in full-frame centred px, or None (``integer``: the listing's INTEGER one)."""
    c = crosshairs_centre(frame.binary, integer=integer)
    return None if c is None else zoomed_to_centred(np.array(c, dtype=float))


def listing_path(task: LookTask) -> bool:
    """Whether the trial runs the listing as it ran (estimator "thesis"): INTEGER zoomed
    centres end to end, the change test and the catch-up mode."""
    return task.settings.estimator == "thesis"


def calculate(frames, cal: Calibration, T_base_link5, task: LookTask, prev_xy_cm=None):
    """The images to joint angles (the timed part): centres, estimate, calibration, IK.

    Estimator "thesis" is the listing as it ran (``estimation.thesis.listing_estimate``):
    INTEGER zoomed centres, the change test, the estimate in zoomed px and only then the
    P vector's full-frame px; a still object goes to the catch-up mode (``catch_up``),
    whose PREV starts at home, the program's initial value.  The others work on the
    fractional centres' full-frame px with the frames' exposure times.  The prediction is
    for ``horizon_s`` after the last image.  ``prev_xy_cm``: the listing's PREV, where the
    program last sent the arm (base x, y cm; None: the pose of ``T_base_link5``, home,
    the program's initial value).  Returns a ``Calculation`` (q, predicted px, base target,
    status, branch, pbuf): branch "estimate" (the selector's: "estimate " and its
    ``choice``), "catch-up" (the arm sent to PREV, or where the object was last seen when
    that is outside PREV's box) or "catch-up hold" (that point is where the arm already
    is: it stays); pbuf the listing's INTEGER centres (None off the listing's path)."""
    look = task.settings
    pbuf = obs = None
    if listing_path(task):
        pbuf = [crosshairs_centre(f.binary, integer=True) for f in frames]
        if any(c is None for c in pbuf):
            return Calculation(None, None, None, "lost", "", pbuf)
        branch, eav = listing_estimate(pbuf, look.interval_s, task.horizon_s, look.change_px)
        pred = listing_p(eav)
        target = cal.pointer_target(pred, T_base_link5)
        if branch == "still":
            here = T_base_link5[:2, 3]
            prev = here if prev_xy_cm is None else np.asarray(prev_xy_cm, dtype=float)
            target, _prev = catch_up(target, prev)
            branch = "catch-up hold" if np.array_equal(target, here) else "catch-up"
    else:
        branch, obs = "estimate", [centre_px(f) for f in frames]
        if any(c is None for c in obs):
            return Calculation(None, None, None, "lost", "", pbuf, obs)
        t = np.array([f.t_s for f in frames]) - frames[-1].t_s
        predictor = make_predictor(look.estimator, sigma_px=look.sigma_px, dt_s=look.interval_s,
                                   noise=look.noise_px2, select=look.select_ratio, gate=look.gate_chi2,
                                   imm=imm_settings(look))
        pred, _cov = predictor.fit(t, np.array(obs)).predict(task.horizon_s)
        branch += f" {predictor.choice}" if predictor.choice else ""
        target = cal.pointer_target(pred, T_base_link5)
    try:
        q = working_joints(*target)
    except UnreachableError:
        return Calculation(None, pred, target, "unreachable", branch, pbuf, obs)
    return Calculation(q, pred, target, "ok", branch, pbuf, obs)


def truth_calculation(target_motion, t_s: float, cal: Calibration, T_base_link5) -> Calculation:
    """The oracle's calculation (estimator ``truth``): the link-5 target that puts the laser
    spot where the object truly is at ``t_s`` (PyBullet's position of it, base cm), by the
    calibration's laser pixel as every predictor's target is; the predicted px is the
    calibrated pixel of that place.  What its trials miss by is what no predictor removes."""
    xy = np.asarray(target_motion.xy_cm(t_s), dtype=float)
    T = np.asarray(T_base_link5, dtype=float)
    target = T[:2, 3] + xy - cal.table_point(cal.laser_px, T)
    pred = cal.pixel_of(xy, T)
    try:
        q = working_joints(*target)
    except UnreachableError:
        return Calculation(None, pred, target, "unreachable", "truth", None)
    return Calculation(q, pred, target, "ok", "truth", None)


def look_images(plant: Plant, look: LookSettings, given: list | None = None) -> tuple[list, list]:
    """The look: ``look.images`` snaps ``look.interval_s`` apart; (the frames, the clean
    images they exposed).  ``given``: the clean images of a run with the same seed
    (``Plant.snap_clean``), used instead of rendering."""
    frames, clean = [], []
    for k in range(look.images):
        if k:
            plant.step(look.interval_s)
        frame, image = plant.snap_clean(given[k] if given else None)
        frames.append(frame)
        clean.append(image)
    return frames, clean


def look_centres(frames, integer=None, fractional=None) -> tuple[list, list]:
    """The look's centres of both kinds, each image's found once: the listing's INTEGER
    zoomed ones (``integer``, the listing's pbuf when the calculation found them) and the
    fractional full-frame px ones (``fractional``, when it found those); None per lost
    image."""
    if integer is None:
        integer = [crosshairs_centre(f.binary, integer=True) for f in frames]
    if fractional is None:
        fractional = [centre_px(f) for f in frames]
    return list(integer), list(fractional)


def look_errors(frames, integer, fractional, cal: Calibration, T_base_link5, target_motion) -> dict:
    """Each look image's centre (``look_centres``: INTEGER zoomed, fractional full-frame px)
    minus the px the calibration maps onto the object's true place at its exposure
    (full-frame px), fractional and the listing's INTEGER centres, as ``LookOutcome``'s
    space-separated ``look_err_*`` strings ("nan" for a lost image)."""
    out = {k: [] for k in ("look_err_x", "look_err_y", "look_err_int_x", "look_err_int_y")}
    for f, ci, cf in zip(frames, integer, fractional):
        true = cal.pixel_of(target_motion.xy_cm(f.t_s), T_base_link5)
        for suffix, c in (("", cf), ("_int", None if ci is None else zoomed_to_centred(np.array(ci, dtype=float)))):
            e = (math.nan, math.nan) if c is None else (float(c[0] - true[0]), float(c[1] - true[1]))
            out[f"look_err{suffix}_x"].append(e[0])
            out[f"look_err{suffix}_y"].append(e[1])
    return {k: " ".join(f"{v:.4f}" for v in vals) for k, vals in out.items()}


@dataclass(frozen=True)
class Look:
    """A look as the calculation meets it: its frames, the clean images they exposed
    (``Plant.snap_clean``), the object's motion, the commanded pose ``T_base_link5`` and
    whether a hold correction of the drive began during it."""

    frames: list
    seen: list
    target_motion: Any
    T_base_link5: np.ndarray
    corrected: bool


def take_look(task: LookTask, plant: Plant, rng: np.random.Generator, look_frames: list | None = None) -> Look:
    """Setup and images, the arm at home: the laser off (the pointer's pixel is known from
    the calibration), the settle, the object placed and set moving, ``images`` snaps;
    given ``look_frames`` (the clean images of a run with the same seed), the look uses
    them instead of rendering again."""
    spec, look = plant.spec, task.settings
    plant.laser_on = False
    q_home = home_joints(spec.geometry.home_xyz_cm)
    plant.step(look.settle_s)
    target_motion = draw_motion(spec, task.motion, rng, look.start_box_cm, plant.now)
    plant.place_object(target_motion)
    before = len(plant.drive.correction_starts)
    frames, seen = look_images(plant, look, look_frames)
    corrected = len(plant.drive.correction_starts) > before  # the CAMAC drove a held joint back during the look
    return Look(frames, seen, target_motion, fk(q_home), corrected)  # fk(q_home): the pose the program commanded


def look_outcome(task: LookTask, look: Look, prev_xy_cm=None) -> tuple[LookOutcome, Calculation]:
    """The calculation on ``look`` with ``task``'s estimator (its wall time measured) and
    the loop's ``LookOutcome`` of it before any move (``hold``, ``move_s``, ``settled``
    unset); no plant time passes."""
    cal, settings, T05, frames = task.calibration, task.settings, look.T_base_link5, look.frames
    t3 = frames[-1].t_s
    t_wall = time.perf_counter()
    calc = (truth_calculation(look.target_motion, t3 + task.horizon_s, cal, T05) if settings.estimator == ORACLE
            else calculate(frames, cal, T05, task, prev_xy_cm))
    calc_wall_s = time.perf_counter() - t_wall
    integer, fractional = look_centres(frames, calc.pbuf, calc.found)
    latency = calc_wall_s if settings.latency_s == "measured" else float(settings.latency_s)
    # the motion's sign in the image (camera x = base x, camera y = base -y); NaN on the circle
    if task.motion == "linear-x":
        direction = math.copysign(1.0, look.target_motion.vx_cm_s)
    elif task.motion == "linear-y":
        direction = -math.copysign(1.0, look.target_motion.vy_cm_s)
    else:
        direction = math.nan
    pred, target = calc.pred_px, calc.target_cm
    true = cal.pixel_of(look.target_motion.xy_cm(t3 + task.horizon_s), T05)
    prev = T05[:2, 3] if prev_xy_cm is None else np.asarray(prev_xy_cm, dtype=float)
    out = LookOutcome(
        status=calc.status, direction_px=direction, t_images_s=[round(f.t_s, 6) for f in frames], t3_s=t3,
        calc_wall_s=calc_wall_s, latency_s=latency,
        pred_x=pred[0] if pred is not None else math.nan, pred_y=pred[1] if pred is not None else math.nan,
        true_x=float(true[0]), true_y=float(true[1]),
        target_x_cm=target[0] if target is not None else math.nan,
        target_y_cm=target[1] if target is not None else math.nan,
        hold=False, move_s=math.nan, settled=False, branch=calc.branch, **look_differences(integer),
        prev_x_cm=float(prev[0]), prev_y_cm=float(prev[1]),
        **look_errors(frames, integer, fractional, cal, T05, look.target_motion), look_correction=look.corrected)
    return out, calc


def look_and_move(task: LookTask, plant: Plant, rng: np.random.Generator, look_frames: list | None = None,
                  prev_xy_cm=None) -> tuple[LookOutcome, list]:
    """Setup, images, calculation, latency, guard and move; leaves the plant after the move.
    (the loop's ``LookOutcome``, the look's clean images); given ``look_frames`` (those of
    a run with the same seed), the look uses them instead of rendering again.
    ``prev_xy_cm``: the listing's PREV (None: home).  The outcome's ``prev_x_cm``,
    ``prev_y_cm`` are the PREV the loop leaves: where the arm was sent (unchanged when it
    was not sent anywhere)."""
    look = take_look(task, plant, rng, look_frames)
    out, calc = look_outcome(task, look, prev_xy_cm)
    plant.step(out.latency_s)
    if calc.status != "ok":
        return out, look.seen
    target = calc.target_cm
    out.prev_x_cm, out.prev_y_cm = float(target[0]), float(target[1])  # UPDATE PREV VALUES: where the arm is sent
    if calc.branch == "catch-up hold" or (not listing_path(task) and catch_up_hold(target, look.T_base_link5[:2, 3])):
        out.hold, out.move_s, out.settled = True, 0.0, True
        return out, look.seen
    res = plant.move_to(calc.q)
    out.move_s, out.settled = res.duration_s, res.settled
    return out, look.seen


def look_differences(centres) -> dict:
    """The look's INTEGER cross-hairs centres (zoomed px, the listing's; ``look_centres``)
    as the estimator sees them: ``d2_x``, ``d2_y``, the second difference
    c_last - 2 c_mid + c_first of the last three images (non-zero: an "event", which the
    thesis's estimator multiplies by T/dT), and ``d13_x``, ``d13_y``, the displacement from
    the first image to the last; NaN when a frame lost the disk."""
    cs = list(centres)[-3:]
    if len(cs) < 3 or any(c is None for c in cs):
        return {"d2_x": math.nan, "d2_y": math.nan, "d13_x": math.nan, "d13_y": math.nan}
    (x1, y1), (x2, y2), (x3, y3) = cs
    return {"d2_x": x3 - 2 * x2 + x1, "d2_y": y3 - 2 * y2 + y1, "d13_x": x3 - x1, "d13_y": y3 - y1}


def intercept_trial(task: LookTask) -> InterceptRecord:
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
    recorder: Any = field(default=None, compare=False, repr=False)  # p5 record's, filming the row's plant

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


def row_or_trial(task) -> list[ChainRecord] | InterceptRecord:
    """A runner task of the Table 4.2 commands: a row's chain (its records) or one trial."""
    return row_chain(task) if isinstance(task, RowTask) else intercept_trial(task)


def row_chain(task: RowTask) -> list[ChainRecord]:
    """The row's records in loop order.  Between loops the arm moves home (a real move;
    ``home_s``) and the next loop's setup waits its ``settle_s`` there as the first did; each
    loop draws its own target motion from its own seed (the object set going again), so a
    loop differs from its trial run alone only by where the plant was left and by PREV."""
    q_home = home_joints(task.spec.geometry.home_xyz_cm)
    records, prev = [], None
    with Plant(seed=task.seed, spec=task.spec, recorder=task.recorder) as plant:
        for k, loop in enumerate(task.loops):
            home_s = plant.move_to(q_home).duration_s if k else 0.0
            t_start = plant.now
            rec, _seen = _loop(loop, plant, None, prev)
            prev = (rec.prev_x_cm, rec.prev_y_cm)
            records.append(ChainRecord(**vars(rec), home_s=home_s, t_start_s=t_start))
    return records


@dataclass(frozen=True)
class BranchTask:
    """One look and every estimator in ``estimators`` applied to it: ``look`` is the first
    estimator's trial; the others are the same trial with their own estimator."""

    look: LookTask
    estimators: tuple[str, ...]
    move: bool = True  # False: the look alone, each estimator's prediction and no move (``look_only_trial``)

    @property
    def spec(self) -> PlantSpec:
        return self.look.spec

    @property
    def seed(self) -> int:
        return self.look.seed


def branch_trial(task: BranchTask) -> list[InterceptRecord]:
    """``intercept_trial`` for each estimator, the look rendered once: each later run of the
    same seed is given the first run's look images (``Plant.snap_clean``), so every
    record is the one its own trial gives; a task that does not ``move`` is
    ``look_only_trial``'s."""
    if not task.move:
        return look_only_trial(task)
    records, frames = [], None
    for est in task.estimators:
        look = replace(task.look, settings=replace(task.look.settings, estimator=est))
        rec, seen = _intercept(look, frames)
        frames = seen if frames is None else frames
        records.append(rec)
    return records


def _intercept(task: LookTask, look_frames: list | None = None) -> tuple[InterceptRecord, list]:
    """The trial's record, and the look's clean images: one loop on a plant of its own."""
    with Plant(seed=task.seed, spec=task.spec, recorder=task.recorder) as plant:
        return _loop(task, plant, look_frames)


def _loop(task: LookTask, plant: Plant, look_frames: list | None = None,
          prev_xy_cm=None) -> tuple[InterceptRecord, list]:
    """One loop of the program on ``plant`` with the arm at home: look, move, wait until
    ``horizon_s`` after the last image, snap, the error; the record and the look's images."""
    cal = task.calibration
    rng = np.random.default_rng([task.seed, 1])
    t0 = plant.now
    out, seen = look_and_move(task, plant, rng, look_frames, prev_xy_cm)
    status, err, t_final, late = out.status, (math.nan, math.nan), math.nan, False
    if status == "ok":
        plant.step(max(0.0, out.t3_s + task.horizon_s - plant.now))
        frame = plant.snap()
        c = centre_px(frame, integer=listing_path(task))
        if c is None:
            status = "lost"
        else:
            err = tuple(c - cal.laser_px)
        t_final = frame.t_s
        # the calculation and the move outlasted the horizon: the snap is not at the predicted time
        late = status == "ok" and t_final - (out.t3_s + task.horizon_s) > 1.0 / plant.spec.camera.fps
    return _record(task, out, status, err, t_final, plant.object_xy(), plant.now - t0, late), seen


def _record(task: LookTask, out: LookOutcome, status: str, err, t_final_s: float, object_xy_cm, sim_s: float,
            late: bool = False) -> InterceptRecord:
    """The trial's line of trials.csv from its look's outcome and its end."""
    row = Table42Row.of(task.motion, task.horizon_s)
    moved = {k: v for k, v in vars(out).items() if k not in ("status", "t_images_s")}
    return InterceptRecord(
        row=task.row, trial=task.trial, seed=task.seed, motion=row.motion, axis=row.axis or "",
        horizon=task.horizon_s, status=status, err_x=err[0], err_y=err[1], estimator=task.settings.estimator,
        images=task.settings.images, interval_s=task.settings.interval_s, **moved, t_final_s=t_final_s,
        t1_s=out.t_images_s[0], object_x_cm=object_xy_cm[0], object_y_cm=object_xy_cm[1], sim_s=sim_s, late=late)


#: The status of a look-only trial's records (``look_only_trial``): a prediction, no move.
LOOK_ONLY = "look-only"


def look_only_trial(task: BranchTask) -> list[InterceptRecord]:
    """Each estimator's prediction from one look, rendered once, and no move: the records
    of ``branch_trial`` up to the move (the same look, centres and predictions, since a
    branch's look is the first run's images), with status ``LOOK_ONLY`` (and no
    prediction where the look lost the disk), no final error and the sim time of the look
    alone.  The prediction's own error needs no arm, so a cell can score its predictors on
    more looks than it moves the arm for."""
    first = replace(task.look, settings=replace(task.look.settings, estimator=task.estimators[0]))
    with Plant(seed=first.seed, spec=first.spec, recorder=first.recorder) as plant:
        t0 = plant.now
        look = take_look(first, plant, np.random.default_rng([first.seed, 1]))
        records = []
        for est in task.estimators:
            sub = replace(task.look, settings=replace(task.look.settings, estimator=est))
            out, _ = look_outcome(sub, look)
            records.append(_record(sub, out, LOOK_ONLY, (math.nan, math.nan), math.nan, plant.object_xy(),
                                   plant.now - t0))
        return records


def look_tasks(spec: PlantSpec, cal: Calibration, look: LookSettings, seed: int, motions=None, horizons=None,
               trials=None) -> list[LookTask]:
    """One task per (motion, horizon, trial), in Table 4.2's row order; each trial's seed
    derives from (seed, row name, trial index) alone, so every estimator and look sees
    the same trials.  ``trials``: how many (indices 0 .. trials - 1; None: the look's
    ``trials``) or the trial indices themselves."""
    motions = look.motions if motions is None else motions
    horizons = look.horizons_s if horizons is None else horizons
    n = look.trials if trials is None else trials
    indices = range(n) if isinstance(n, int) else list(n)
    check_in_view(spec, look, motions)
    check_change_threshold(spec, look, motions)
    return [look_task(spec, cal, look, i, derive_seed(seed, "intercept", row_name(m, T), i), m, T, row_name(m, T))
            for m in motions for T in horizons for i in indices]
