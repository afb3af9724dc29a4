"""Table 4.2's look settings (experiments/intercept.toml) and their checks."""

from __future__ import annotations

from dataclasses import dataclass

from ...estimation.predictors import PREDICTORS
from ...settings import SettingsError, flag, load_settings


#: Table 4.2's target motions (linear along base x or y, the circle): the one definition.
MOTIONS = ("linear-x", "linear-y", "circular")


#: The estimator that is no predictor: the arm sent to where the object truly is at T
#: (PyBullet's own position of it), so its error is what no predictor can remove (the
#: arm's positioning, the final snap's centre, the calibration's laser pixel).
ORACLE = "truth"
#: The predictors a look-then-move trial can use (``p5cli.estimation.predictors``), and the oracle.
ESTIMATORS = PREDICTORS + (ORACLE,)


MAX_HORIZON_S = 60.0


MAX_INTERVAL_S = 5.0


IMAGES_RANGE = (2, 100)


MAX_LATENCY_S = 10.0


def _horizon_value(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(horizon_error(repr(text.strip()))) from None


def _latency_value(text: str):
    """--latency's word: 'thesis' (None: the settings file's), 'measured' or seconds."""
    if text in ("thesis", "measured"):
        return None if text == "thesis" else text
    try:
        return float(text)
    except ValueError:
        raise ValueError(latency_error(repr(text))) from None


#: --axis: Table 4.2's linear blocks by the axis of the motion.
AXES = {"x": ("linear-x",), "y": ("linear-y",), "both": ("linear-y", "linear-x")}


@dataclass(frozen=True)
class LookSettings:
    """The look-then-move trial's settings (experiments/intercept.toml), checked here for
    every caller: the CLI, ``p5 sweep``, timing and compare-estimators.  The fields a
    command-line option sets carry its ``Flag``."""

    images: int = flag(name="--images", shown_range=IMAGES_RANGE,
                       help="Images before the prediction (default 3; the thesis's estimator takes exactly 3)")
    interval_s: float = flag(name="--interval", units="s", shown_range=(0, MAX_INTERVAL_S),
                             help="Wait between snaps (default 0.25 s, the thesis's)")
    latency_s: float | str = flag(  # sim s of the calculation, or "measured" (this machine's wall time)
        name="--latency", parse=_latency_value, metavar="thesis|measured|S", shown_default="thesis",
        help="Sim time the calculation takes: 'thesis' (experiments/intercept.toml's), 'measured' (this machine's "
             "wall time) or seconds", shown_range=(0, MAX_LATENCY_S), units="s")
    estimator: str = flag(name="--estimator", choices=tuple(ESTIMATORS),
                          help="thesis (default): the listing's arithmetic (which made Table 4.2); thesis-text: its "
                               "equations; cv, ca: Kalman filters; circle: a circle fit; select: a line unless the "
                               "circle explains the look significantly better; imm: an interacting-multiple-model "
                               "filter (constant velocity and a turn); truth: the arm sent to the object's true "
                               "place at T (the error no predictor removes)")
    sigma_px: float
    settle_s: float
    start_box_cm: float
    horizons_s: tuple[float, ...] = flag(name="--horizon", multiple=True, parse=_horizon_value, metavar="T[,T...]",
                                         units="s", shown_range=(0, MAX_HORIZON_S),
                                         help="Estimation time(s) T, the prediction's time after the third image, "
                                              "repeatable or comma-separated (default 3,5,7,9); a trial whose "
                                              "calculation and move outlast T is flagged late (about 1 s on the arm; "
                                              "its error stays in the statistics)")
    trials: int
    change_px: int                  # the listing's change test, INTEGER zoomed px (illegible in the scan; see the TOML)
    motions: tuple[str, ...] = flag(("linear-y", "linear-x"), name="--axis", choices=tuple(AXES), values=AXES,
                                    shown_default="both", help="Pure x motion, pure y motion, or both (Table 4.2's two "
                                                         "linear blocks)")
    loops: str = "chain"            # "chain": a row's loops in order on one plant, PREV carried (the thesis's run);
                                    # "independent": every trial on a plant of its own from home, PREV = home
    select_ratio: float = 25.0      # the selector's likelihood-ratio threshold (the TOML gives the reason)
    gate_chi2: float = 25.0         # every fitted predictor's validation gate for one gross image, chi-square drop
    gross_px: float = 3.0           # an image off the line through its look's other images' errors by more is gross (the
                                    # noise's measurement and the bound's oracle; the TOML gives the reason)
    imm_accel_px_s2: float = 0.5    # the IMM's line's and turn's white acceleration, px/s^2 (the TOML gives the reasons)
    imm_manoeuvre_px_s2: float = 10.0  # the IMM's manoeuvring line's white acceleration, px/s^2
    imm_turn_std: float = 0.01      # the IMM's turn-rate random walk, rad/s per sqrt(s)
    imm_switch: float = 0.01        # the IMM's probability per image of changing model
    imm_start_cv: float = 0.88      # the IMM's prior probability of the straight line
    imm_start_turn: float = 0.02    # the IMM's prior probability of the turn (the manoeuvre's is the rest)
    imm_turn_prior_std: float = 0.1  # the IMM's prior standard deviation of the turn rate, rad/s
    noise_px2: tuple | None = None  # the look's measured (Sx, Sy) noise matrices (p5 look-noise), px^2;
                                    # None: white sigma_px (compare-estimators sets it, no file does)

    def __post_init__(self):
        # times and lengths as floats, once (a TOML or a sweep grid may give 1 for 1.0)
        for name in ("interval_s", "sigma_px", "settle_s", "start_box_cm"):
            if isinstance(getattr(self, name), (int, float)) and not isinstance(getattr(self, name), bool):
                object.__setattr__(self, name, float(getattr(self, name)))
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
        if not (self.select_ratio > 0 and self.gate_chi2 > 0 and self.gross_px > 0):
            raise SettingsError(f"select_ratio, gate_chi2 and gross_px must be > 0, not {self.select_ratio}, "
                                f"{self.gate_chi2}, {self.gross_px}")
        if not (self.imm_accel_px_s2 > 0 and self.imm_manoeuvre_px_s2 > 0 and self.imm_turn_std > 0
                and self.imm_turn_prior_std > 0):
            raise SettingsError("imm_accel_px_s2, imm_manoeuvre_px_s2, imm_turn_std and imm_turn_prior_std must be "
                                f"> 0, not {self.imm_accel_px_s2}, {self.imm_manoeuvre_px_s2}, {self.imm_turn_std}, "
                                f"{self.imm_turn_prior_std}")
        if not (0 < self.imm_switch < 1 and self.imm_start_cv > 0 and self.imm_start_turn > 0
                and self.imm_start_cv + self.imm_start_turn < 1):
            raise SettingsError("imm_switch must be in (0, 1) and imm_start_cv, imm_start_turn > 0 with a sum under 1 "
                                f"(the manoeuvre's prior is the rest), not {self.imm_switch}, {self.imm_start_cv}, "
                                f"{self.imm_start_turn}")
        if self.loops not in LOOPS:
            raise SettingsError(f"loops must be one of {', '.join(LOOPS)}, not {self.loops!r}")


def imm_settings(look: LookSettings) -> dict:
    """The IMM's keyword settings (``estimation.imm.IMMPredictor``) from a look's."""
    return {"accel_std": look.imm_accel_px_s2, "manoeuvre_std": look.imm_manoeuvre_px_s2,
            "turn_std": look.imm_turn_std, "switch": look.imm_switch, "start_cv": look.imm_start_cv,
            "start_turn": look.imm_start_turn, "turn_prior_std": look.imm_turn_prior_std}


def intercept_look(spec=None) -> LookSettings:
    """intercept.toml's look settings, with the keys plant ``spec``'s ``[settings.intercept]``
    fixes: the trial settings of the experiments that take a look of their own
    (compare-estimators, look-noise)."""
    return load_settings(LookSettings, "intercept", fixed=spec.settings_for("intercept") if spec is not None else None)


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


def latency_error(shown: str) -> str:
    return (f"{shown}: use 'thesis' (experiments/intercept.toml's), 'measured' (this machine's wall time) or "
            f"seconds in [0, {MAX_LATENCY_S:g}]")


def check_latency(latency_s) -> None:
    if latency_s == "measured":
        return
    if isinstance(latency_s, bool) or not isinstance(latency_s, (int, float)) or not 0 <= latency_s <= MAX_LATENCY_S:
        raise SettingsError(latency_error(repr(latency_s)), "--latency")


def horizon_error(shown: str) -> str:
    return (f"{shown} is not an estimation time in seconds in (0, {MAX_HORIZON_S:g}]; e.g. --horizon 5 or "
            f"--horizon 3,5,7,9")


def check_horizons(horizons) -> None:
    if not horizons:
        raise SettingsError("give at least one estimation time", "--horizon")
    for h in horizons:
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not 0 < h <= MAX_HORIZON_S:
            raise SettingsError(horizon_error(repr(h)), "--horizon")
