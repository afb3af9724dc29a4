"""What a Table 4.2 trial hands on, as types: the calculation's result, the look-and-move's
outcome, and the trial's record, whose fields are trials.csv's columns in order (thesis
ch. IV p. 72-75; docs/experiments.md describes each column)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

__all__ = ["Calculation", "LookOutcome", "InterceptRecord", "ChainRecord", "TRIAL_COLUMNS", "CHAIN_COLUMNS"]

NAN = math.nan


@dataclass(frozen=True)
class Calculation:
    """``calculate``'s result: the images to joint angles (the timed part)."""

    q: np.ndarray | None            # the joint angles the arm is sent to, rad (None unless ``status`` is ok)
    pred_px: np.ndarray | None      # the predicted centre, full-frame centred px (None when a frame lost the disk)
    target_cm: np.ndarray | None    # the base point the pointer is aimed at, cm
    status: str                     # "ok", "lost" or "unreachable"
    branch: str                     # "estimate" (the selector's: "estimate line", "estimate circle" or "estimate line
                                    # (circle misfit)"), "catch-up", "catch-up hold" or "truth" ("" when lost)
    pbuf: list | None               # the listing's INTEGER zoomed centres (None off the listing's path)
    found: list | None = None       # the fractional full-frame px centres it found, None per lost image (None on the
                                    # listing's path, which finds only its INTEGER ones)


@dataclass
class LookOutcome:
    """``look_and_move``'s account of one loop up to the end of the move."""

    status: str
    direction_px: float             # the motion's sign along its image axis (NaN on the circle)
    t_images_s: list                # the look's exposure times, sim s
    t3_s: float                     # the last image's exposure, sim s
    calc_wall_s: float              # this machine's wall time for ``calculate``, s
    latency_s: float                # the sim time the calculation took, s
    pred_x: float                   # the predicted centre, full-frame centred px
    pred_y: float
    true_x: float                   # the px the calibration maps onto the object's true place at t3 + horizon
    true_y: float                   # (pred - true: the prediction's own error, measured even when the snap loses it)
    target_x_cm: float              # where the pointer is aimed, base cm
    target_y_cm: float
    hold: bool                      # the catch-up guard kept the arm where it was
    move_s: float                   # the move's sim duration, s (0 held; NaN not moved)
    settled: bool
    branch: str
    d2_x: float                     # the look's INTEGER centres' second difference (``look_differences``)
    d2_y: float
    d13_x: float                    # ... and their displacement from the first image to the last
    d13_y: float
    prev_x_cm: float                # the listing's PREV the loop leaves: where the arm was sent, base cm
    prev_y_cm: float
    look_err_x: str = ""            # each look image's centre minus the calibrated px of the object's true place
    look_err_y: str = ""            # then, fractional centres (full-frame px, space-separated, first image first;
    look_err_int_x: str = ""        # "nan" where the image lost the disk) and the listing's INTEGER ones: the noise
    look_err_int_y: str = ""        # inside the look, against which compare-estimators' bound is computed
    look_correction: bool = False   # a hold correction of the drive began during the look (the CAMAC's own record:
                                    # its jolt and step of the held pose are the look's gross errors, p5 look-noise)


@dataclass(frozen=True)
class InterceptRecord:
    """One trial's line of trials.csv (the fields are the columns, in order): its row and
    seed, the final error err = object centre minus the laser's calibrated pixel
    (full-frame px), the look's settings, ``LookOutcome``'s fields but the image times,
    the final snap's time, the first image's, where the object ended, the trial's sim
    seconds, whether it was late (an ok trial whose calculation and move outlasted the
    horizon: its error is measured, at a later time than predicted, and in the statistics,
    as the thesis's program would have tabulated it) and whether a hold correction of the
    drive began during its look."""

    row: str
    trial: int
    seed: int
    motion: str
    axis: str
    horizon: float
    status: str  # "ok" (an error measured), "lost" or "unreachable"
    err_x: float
    err_y: float
    estimator: str
    images: int
    interval_s: float
    direction_px: float
    t3_s: float
    calc_wall_s: float
    latency_s: float
    pred_x: float
    pred_y: float
    true_x: float
    true_y: float
    target_x_cm: float
    target_y_cm: float
    hold: bool
    move_s: float
    settled: bool
    branch: str
    d2_x: float
    d2_y: float
    d13_x: float
    d13_y: float
    prev_x_cm: float
    prev_y_cm: float
    look_err_x: str
    look_err_y: str
    look_err_int_x: str
    look_err_int_y: str
    t_final_s: float = field(default=NAN)
    t1_s: float = NAN
    object_x_cm: float = NAN
    object_y_cm: float = NAN
    sim_s: float = NAN
    late: bool = False  # an ok trial whose final snap came more than a frame after t3 + horizon
    look_correction: bool = False  # a hold correction began during the look (``LookOutcome``)


@dataclass(frozen=True)
class ChainRecord(InterceptRecord):
    """A loop of a row's chain: its trial's line and the move home before it (sim s, 0 for
    the first loop) and the loop's start on the chain's clock."""

    home_s: float = NAN
    t_start_s: float = NAN


#: trials.csv's columns: a trial on a plant of its own, a loop of a chain.
TRIAL_COLUMNS = tuple(f.name for f in fields(InterceptRecord))
CHAIN_COLUMNS = tuple(f.name for f in fields(ChainRecord))
