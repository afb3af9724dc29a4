"""Robot repeatability (thesis ch. IV p. 71-72): from home, image, move over, image again.

As the thesis ran it, a loop: the arm moves home; a snap of the stationary disk; its
INTEGER cross-hairs centre (the listing's) carried by the calibration to the base target
that puts the laser on it; the move; a snap "when the move was completed"; the error =
disk centre (INTEGER) minus the laser's calibrated pixel (full-frame centred px, the
listing's camera unit); then the arm is moved back home, waits ``settle_s`` there (as
the first loop did after power-on) and the next loop begins.  So each loop's home is
where a real move to home stopped, not an exact one.  The loops run in chains of
``chain_loops`` on one plant each (the first loop of a chain starts from the plant's
power-on home), a chain seeded from (experiment seed, chain): chains run in parallel, a
chain's loops in order, so 1, N or Dask workers give the same numbers.  The scatter of
the error over the loops is the repeatability of arm plus imaging.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path


from ..calibration import Calibration
from ..experiment import Context, Experiment, Outcome
from ..kinematics import UnreachableError, fk, home_joints, working_joints
from ..lazy import lazy_module
from ..plant import Plant, PlantSpec, Static
from ..seeding import derive_seed
from ..settings import SettingsError
from .intercept import centre_px

pd = lazy_module("pandas", __name__, "pd")

NAN = math.nan
ROW = "100 trials"  # the thesis's row name, whatever the trial count (n is a column)


@dataclass(frozen=True)
class RepeatabilitySettings:
    """experiments/repeatability.toml."""

    trials: int
    object_xy_cm: tuple[float, float]
    settle_s: float
    post_move_s: float
    chain_loops: int = 10

    def __post_init__(self):
        if self.trials < 1:
            raise SettingsError(f"trials must be at least 1, not {self.trials}")
        if self.chain_loops < 1:
            raise SettingsError(f"chain_loops must be at least 1, not {self.chain_loops}")


@dataclass(frozen=True)
class RepeatTask:
    """One chain: loops ``first`` .. ``first + loops - 1`` on one plant seeded ``seed``."""

    spec: PlantSpec
    calibration: Calibration
    chain: int
    first: int
    loops: int
    seed: int
    settings: RepeatabilitySettings


@dataclass
class RepeatRecord:
    """One loop's line of trials.csv (the fields are the columns, in order): where it ran,
    its first snap's INTEGER centre (x0, y0), the second's (x, y) and the error
    err = centre minus the laser's calibrated pixel (full-frame centred px), the move home
    and the move over (sim s), and the plant's sim clock when the loop ended."""

    trial: int
    chain: int
    seed: int
    status: str = "ok"              # "ok", "lost" (a snap without the disk) or "unreachable"
    x0: float = NAN
    y0: float = NAN
    x: float = NAN
    y: float = NAN
    err_x: float = NAN
    err_y: float = NAN
    err_r: float = NAN
    home_s: float = NAN             # the move back home before the loop (0 for a chain's first)
    move_s: float = NAN
    settled: bool = False           # the move over ended inside the completion tolerance
    sim_s: float = NAN


def repeat_chain(task: RepeatTask) -> list[RepeatRecord]:
    """The chain's loops in order, one record each (``trial``: the loop's number in the run)."""
    cal, s = task.calibration, task.settings
    q_home = home_joints(task.spec.geometry.home_xyz_cm)
    T_base_link5 = fk(q_home)  # the pose the program commands for its first image
    records = []
    with Plant(seed=task.seed, spec=task.spec) as plant:
        plant.laser_on = False
        plant.step(s.settle_s)
        plant.place_object(Static(*s.object_xy_cm))
        for k in range(task.loops):
            rec = RepeatRecord(trial=task.first + k, chain=task.chain, seed=task.seed)
            if k:  # the loop starts at home: the last loop's arm is moved back, then waits as the first did
                rec.home_s = plant.move_to(q_home).duration_s
                plant.step(s.settle_s)
            else:
                rec.home_s = 0.0
            _loop(plant, cal, s, T_base_link5, rec)
            rec.sim_s = plant.now
            records.append(rec)
    return records


def _loop(plant: Plant, cal: Calibration, s: RepeatabilitySettings, T_base_link5, rec: RepeatRecord) -> None:
    """One loop from home: snap, target, move, snap when complete; fills ``rec``."""
    c0 = centre_px(plant.snap(), integer=True)
    if c0 is None:
        rec.status = "lost"
        return
    rec.x0, rec.y0 = c0[0], c0[1]
    target = cal.pointer_target(c0, T_base_link5)
    try:
        q = working_joints(*target)
    except UnreachableError:
        rec.status = "unreachable"
        return
    res = plant.move_to(q)
    rec.move_s, rec.settled = res.duration_s, res.settled
    plant.step(s.post_move_s)
    c1 = centre_px(plant.snap(), integer=True)
    if c1 is None:
        rec.status = "lost"
        return
    ex, ey = c1 - cal.laser_px
    rec.x, rec.y, rec.err_x, rec.err_y, rec.err_r = c1[0], c1[1], ex, ey, math.hypot(ex, ey)


def summarise_trials(trials: pd.DataFrame) -> pd.DataFrame:
    """Standard deviations of the final error in x, y and r = sqrt(x^2 + y^2) (ok trials),
    with the means beside them (full-frame px)."""
    ok = trials[trials.status == "ok"]
    line = {"row": ROW, "trials": len(trials), "ok": len(ok)}
    for q in ("x", "y", "r"):
        line[f"mean_err_{q}"] = float(ok[f"err_{q}"].mean()) if len(ok) else math.nan
        line[f"std_{q}"] = float(ok[f"err_{q}"].std(ddof=1)) if len(ok) > 1 else math.nan
    return pd.DataFrame([line])


class Repeatability(Experiment):
    name = "repeatability"
    title = "Repeatability (full-frame px)"
    help = ("Repeatability, as the thesis's loop: move home, image a still object, move the laser over it, image "
            "again when the move completes (INTEGER centres; error = disk minus laser, full-frame px).")
    settings_class = RepeatabilitySettings
    settings_name = "repeatability"
    table = "repeatability"
    calibration = True
    count = "trials"
    count_help = "Trials (default 100, the thesis's)."
    ran_column = "ok"
    quick = {"trials": 20}
    studied = True

    def study_settings(self, settings, counts):
        return replace(settings, trials=counts["repeatability_trials"])
    plots = ("repeatability.png",)
    units = "full-frame px (X = 2x - 256, Y = 2y - 240); std with ddof=1"

    def tasks(self, ctx: Context):
        s = ctx.settings
        n, k = int(s.trials), int(s.chain_loops)
        return [RepeatTask(ctx.spec, ctx.calibration, c, c * k, min(k, n - c * k),
                           derive_seed(ctx.seed, self.name, "chain", c), s) for c in range(-(-n // k))]

    trial = staticmethod(repeat_chain)

    def summarise(self, ctx, records):
        trials = pd.DataFrame([r for chain in records for r in chain])
        return Outcome(trials, summarise_trials(trials), float(trials.sim_s.sum()))

    def plot(self, ctx, outcome, out: Path) -> None:
        from ..plots import pyplot, save

        fig, ax = pyplot().subplots(figsize=(5, 5))
        ok = outcome.trials[outcome.trials.status == "ok"]
        ax.scatter(ok.err_x, ok.err_y, s=10)
        ax.axhline(0, color="k", lw=0.5)
        ax.axvline(0, color="k", lw=0.5)
        ax.set(xlabel="error x (full-frame px)", ylabel="error y (full-frame px)", aspect="equal",
               title=f"repeatability: disk minus laser after the move ({len(ok)} trials)")
        save(fig, out / "repeatability.png")


EXPERIMENT = Repeatability()
