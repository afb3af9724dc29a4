"""The ``p5`` command line: parse, call, print.  The work lives in the modules it calls."""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import click
import numpy as np

from . import __version__
from .kinematics import UnreachableError, check_joint_limits
from .calibration import CalibrationError
from .distributed import SchedulerError
from .estimation.predictors import PREDICTORS
from .runner import JournalError
from .plant.spec import SpecError, load_spec

#: Errors a user can cause; shown as one line, exit code 1, no traceback (unless --debug).
_USER_ERRORS = (UnreachableError, SpecError, CalibrationError, FileNotFoundError, PermissionError,
                IsADirectoryError, SchedulerError, JournalError)


class P5Group(click.Group):
    """A click group that turns the project's known errors into one-line messages."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except _USER_ERRORS as exc:
            if ctx.obj and ctx.obj.get("debug"):
                raise
            raise click.ClickException(str(exc)) from None


def _floats(text: str, n: int, what: str) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise click.BadParameter(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise click.BadParameter(f"{what} must be {n} comma-separated finite numbers, got {text!r}")
    return vals


def _xy_option(ctx, param, value):
    return None if value is None else tuple(_floats(value, 2, "X,Y (cm)"))


def _joints_option(ctx, param, value):
    if value is None:
        return None
    q = np.radians(_floats(value, 5, "TH1,...,TH5 (degrees)"))
    try:
        check_joint_limits(q)
    except UnreachableError as exc:
        raise click.BadParameter(str(exc)) from None
    return q


def _check_on_table(spec, xy, hint: str = "--object") -> None:
    """A usage error unless the disk at ``xy`` (base cm) lies wholly on the table."""
    if xy is None:
        return
    from .plant.spec import on_table, table_extent_cm

    g = spec.geometry
    ext = table_extent_cm(g.table_centre_xy_cm, g.table_size_cm, margin=spec.object.radius_cm)
    if not on_table(xy[0], xy[1], ext):
        raise click.BadParameter(f"the disk at ({xy[0]:g}, {xy[1]:g}) cm would be off the table: "
                                 f"x {ext[0]:g}..{ext[1]:g}, y {ext[2]:g}..{ext[3]:g} cm", param_hint=hint)


def _faults_option(ctx, param, value):
    from .faults import FaultSpecError, parse_faults

    try:
        return parse_faults(value)
    except FaultSpecError as exc:
        raise click.BadParameter(str(exc)) from None


_FAULTS_HELP = ("Inject faults, KIND=PROBABILITY,...: drop, burst, hide (per frame), stall (per drive tick), "
                "kill (per trial), e.g. drop=0.05,burst=0.01,stall=0.002. Touched trials get status fault:KIND "
                "and are left out of the statistics.")


def _out_dir(path: str, force: bool) -> Path:
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise click.BadParameter(f"{out} exists and is not a folder", param_hint="--out")
    if out.exists() and any(out.iterdir()) and not force:
        raise click.BadParameter(f"{out} already holds results; pass --force to overwrite them",
                                 param_hint="--out")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise click.BadParameter(f"cannot make the folder {out}: {exc.strerror or exc}", param_hint="--out") from None
    if not os.access(out, os.W_OK):
        raise click.BadParameter(f"{out} is not writable", param_hint="--out")
    return out


@click.group(cls=P5Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="p5")
@click.option("--debug", is_flag=True, help="Show full tracebacks for errors.")
@click.pass_context
def cli(ctx, debug):
    """p5: the 1985 vision-guided GE P-5 robot, rebuilt in PyBullet, and its experiments."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug


@cli.command()
@click.option("--out", "out", required=True, type=click.Path(file_okay=False), help="Folder for grey.png, binary.png, snapshot.json.")
@click.option("--joints", callback=_joints_option, metavar="TH1,...,TH5", help="Arm joint angles in degrees (default: the home pose over (90, 0) cm).")
@click.option("--object", "object_xy", callback=_xy_option, metavar="X,Y", help="Disk centre on the table, base cm (default: under the home pose).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Plant seed (noise and disturbances).")
@click.option("--settle", "settle_s", default=0.5, show_default=True, type=click.FloatRange(min=0.0, max=600.0), help="Sim seconds to hold the pose before the snap.")
@click.option("--plant", "plant_file", type=click.Path(dir_okay=False), help="Plant parameter file (default: experiments/plant.toml).")
@click.option("--force", is_flag=True, help="Overwrite an output folder that already holds files.")
def snapshot(out, joints, object_xy, seed, settle_s, plant_file, force):
    """Write what the wrist camera sees: the zoomed grey and binary frames as PNG."""
    from .suite import run_snapshot

    spec = load_spec(plant_file)
    _check_on_table(spec, object_xy)
    out_dir = _out_dir(out, force)
    info = run_snapshot(out_dir, spec, seed, joints, object_xy, settle_s)
    click.echo(f"wrote {out_dir}/grey.png, binary.png, snapshot.json "
               f"({info['object_pixels']} object pixels at t = {info['t_s']:.3f} s)")


@cli.command()
@click.option("--object", "object_xy", callback=_xy_option, metavar="X,Y", help="Where the operator puts the disk, base cm (default: under home, 90,0).")
@click.option("--out", default=str(Path("results") / "calibration"), show_default=True, type=click.Path(file_okay=False), help="Folder for calibration.json and manifest.json (where the other commands look).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Experiment seed; each point's plant seed derives from it.")
@click.option("--points", default=12, show_default=True, type=click.IntRange(3, 12), help="Use the first N of the 12 ring offsets (a reduced run).")
@click.option("--settle", "settle_s", default=1.0, show_default=True, type=click.FloatRange(0.0, 60.0), help="Sim seconds to wait after each move before the snap.")
@click.option("--plant", "plant_file", type=click.Path(dir_okay=False), help="Plant parameter file (default: experiments/plant.toml).")
@click.option("--force", is_flag=True, help="Start over even if the folder holds a calibration or partial data.")
def calibrate(object_xy, out, seed, points, settle_s, plant_file, force):
    """Calibrate camera pixels to link-5 cm with the thesis's 12-point procedure (App. A).

    Partial data is saved after every point; running the same command again after an
    interruption resumes from it.
    """
    from .calibration import CALIBRATION_FILE, PARTIAL_FILE, clear_calibration, run_calibration

    spec = load_spec(plant_file)
    _check_on_table(spec, object_xy)
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise click.BadParameter(f"{out_dir} exists and is not a folder", param_hint="--out")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise click.BadParameter(f"cannot make the folder {out_dir}: {exc.strerror or exc}", param_hint="--out") from None
    if force:
        clear_calibration(out_dir)
    elif (out_dir / CALIBRATION_FILE).exists():
        raise click.BadParameter(f"{out_dir / CALIBRATION_FILE} exists; pass --force to calibrate again",
                                 param_hint="--out")
    resuming = (out_dir / PARTIAL_FILE).exists()
    with click.progressbar(length=points, label="calibration points", file=sys.stderr) as bar:
        fit = run_calibration(out_dir, spec, seed=seed, object_xy=object_xy, settle_s=settle_s,
                              points=points, progress=bar.update)
    a, b, x0, c, d, y0 = fit.map.coefficients
    click.echo(("resumed; " if resuming else "") + f"wrote {out_dir / CALIBRATION_FILE}")
    click.echo(f"  x5 = {a:.6f} X + {b:.6f} Y + {x0:.4f}   y5 = {c:.6f} X + {d:.6f} Y + {y0:.4f}  (cm, px)")
    click.echo(f"  mean-square error: x {fit.mse_cm2[0]:.5f} cm^2, y {fit.mse_cm2[1]:.5f} cm^2")


# ------------------------------------------------------------- experiments
def _scheduler_option(ctx, param, value):
    if value is None:
        return None
    if not value.startswith(("tcp://", "tls://", "inproc://")) or ":" not in value.split("://", 1)[1]:
        raise click.BadParameter(f"{value!r} is not a Dask scheduler address; use tcp://HOST:PORT")
    return value


def _experiment_options(name: str, trials_help: str | None, calibration: bool):
    """The options every experiment command shares (no --trials when ``trials_help`` is None)."""
    def deco(f):
        opts = [] if trials_help is None else [
            click.option("--trials", type=click.IntRange(min=1), default=None, help=trials_help)]
        opts += [
            click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0),
                         help="Experiment seed; every trial's seed derives from it and the trial's index."),
            click.option("--out", default=str(Path("results") / name), show_default=True,
                         type=click.Path(file_okay=False), help="Folder for the results."),
            click.option("--workers", default=1, show_default=True, type=click.IntRange(1, 256),
                         help="Run trials in this many processes (same numbers as 1)."),
            click.option("--scheduler", callback=_scheduler_option, metavar="tcp://HOST:PORT",
                         help="Run trials on this Dask cluster instead (same numbers as 1 worker)."),
            click.option("--plant", "plant_file", type=click.Path(dir_okay=False),
                         help="Plant parameter file (default: experiments/plant.toml)."),
            click.option("--force", is_flag=True, help="Start over in a folder that already holds results."),
            click.option("--resume", is_flag=True,
                         help="Continue an interrupted run in --out (same options) from its trial journal."),
            click.option("--faults", callback=_faults_option, metavar="KIND=P,...", help=_FAULTS_HELP),
        ]
        if calibration:
            opts.append(click.option("--calibration", "calibration_file", type=click.Path(dir_okay=False),
                                     help="calibration.json to use (default: results/calibration/calibration.json)."))
        for o in reversed(opts):
            f = o(f)
        return f
    return deco


def _progress(label: str):
    """A progress-bar factory for the suite: ``factory(total)`` -> click.progressbar."""
    return lambda total: click.progressbar(length=total, label=label, file=sys.stderr, show_pos=True)


def _echo_comparison(comp) -> None:
    for r in comp.itertuples():
        click.echo(f"  {r.row:>12} {r.quantity:<18} simulated {r.simulated:10.4g}   thesis {r.thesis:10.4g}"
                   f"   ratio {r.ratio:6.3g}")


def _headline(name: str, comp):
    """The comparison lines worth printing: Table 4.1's averages, Table 4.2's mean errors."""
    if name == "static-imaging":
        return comp[comp.row == "average"]
    if name.startswith("intercept"):
        return comp[comp.quantity.str.startswith("mean_err")]
    if name in ("compare-estimators", "shape-bias", "laser-depth", "servo", "grasp"):
        return comp.iloc[0:0]
    return comp


def _run_dir(path: str, force: bool, resume: bool) -> Path:
    """The output folder: refused when it holds results, unless --force (start over: the
    old journal is dropped) or --resume (continue from the journal)."""
    if force and resume:
        raise click.BadParameter("--force starts over and --resume continues: pass one of them", param_hint="--resume")
    return _out_dir(path, force or resume)


def _experiment(name: str, run_fn, o: dict, **kw):
    """Load the plant (and calibration), check the folder, run, print the comparison;
    returns the summary (None when there was nothing to resume)."""
    from .calibration import load_calibration
    from .suite import is_complete

    spec = load_spec(o["plant_file"]).with_faults(o["faults"])
    if "calibration_file" in o:
        kw["cal"] = load_calibration(o["calibration_file"])
    out_dir = _run_dir(o["out"], o["force"], o["resume"])
    if o["resume"] and is_complete(out_dir):
        click.echo(f"{out_dir} holds a complete run; nothing to resume")
        return None
    summary, comp = run_fn(out_dir, spec, seed=o["seed"], workers=o["workers"], scheduler=o["scheduler"],
                           resume=o["resume"], progress=_progress(name), **kw)
    click.echo(f"wrote {out_dir}")
    _echo_comparison(_headline(name, comp))
    return summary


@cli.command("static-imaging")
@_experiment_options("static-imaging", "Measurements per run (default 1000, the thesis's).", calibration=False)
def static_imaging(**o):
    """Table 4.1: centre scatter of a still object at 5 field positions, runs A and B.

    Writes trials.csv (one row per measurement and centre method), summary.csv (Table
    4.1, cross-hairs, zoomed px), methods.csv (every method's scatter), comparison.csv,
    acf/allan CSV and PNG (the scatter's time scale) and manifest.json.
    """
    from .suite import run_static_imaging

    _experiment("static-imaging", run_static_imaging, o, measurements=o["trials"])


@cli.command()
@_experiment_options("repeatability", "Trials (default 100, the thesis's).", calibration=True)
def repeatability(**o):
    """Repeatability: image a still object from home, move the laser over it, image again
    (error = disk minus laser, full-frame px)."""
    from .suite import run_repeatability

    _experiment("repeatability", run_repeatability, o, trials_n=o["trials"])


@cli.command()
@_experiment_options("timing", "Runs (default 1000, the thesis's).", calibration=True)
def timing(**o):
    """Timing: wall time of the calculation (three frames to joint angles) on this machine,
    sim time of the robot moves."""
    from .suite import run_timing

    _experiment("timing", run_timing, o, runs=o["trials"])


MAX_HORIZON_S = 60.0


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
            if not (0.0 < h <= MAX_HORIZON_S):
                raise click.BadParameter(f"{part.strip()!r} is not an estimation time in seconds in (0, "
                                         f"{MAX_HORIZON_S:g}]; e.g. --horizon 5 or --horizon 3,5,7,9")
            out.append(h)
    return list(dict.fromkeys(out))


def _latency_option(ctx, param, value):
    if value in ("thesis", "measured"):
        return value
    try:
        v = float(value)
    except ValueError:
        v = math.nan
    if not (0.0 <= v <= 10.0):
        raise click.BadParameter(f"{value!r}: use 'thesis' (0.291 s), 'measured' (this machine's wall time) "
                                 f"or seconds in [0, 10]")
    return v


_ESTIMATORS = PREDICTORS
_AXES = {"x": ["linear-x"], "y": ["linear-y"], "both": ["linear-y", "linear-x"]}


def _intercept_options(f):
    f = click.option("--latency", default="thesis", show_default=True, callback=_latency_option,
                     help="Sim time the calculation takes: 'thesis' (experiments/intercept.toml), "
                          "'measured' (this machine's wall time) or seconds.")(f)
    f = click.option("--interval", "interval_s", type=click.FloatRange(0.0, 5.0, min_open=True), default=None,
                     help="Wait between snaps, s (default 0.25, the thesis's).")(f)
    f = click.option("--images", type=click.IntRange(2, 100), default=None,
                     help="Images before the prediction (default 3; the thesis's estimator takes exactly 3).")(f)
    f = click.option("--estimator", type=click.Choice(list(_ESTIMATORS)), default="thesis", show_default=True,
                     help="thesis: the listing's arithmetic (which made Table 4.2); thesis-text: its equations; "
                          "cv, ca: Kalman filters; circle: a circle fit; select: the better of cv and circle.")(f)
    f = click.option("--horizon", "horizons", multiple=True, callback=_horizons_option, metavar="T[,T...]",
                     help="Estimation time(s) T in s, repeatable or comma-separated (default 3,5,7,9).")(f)
    return f


def _intercept(name: str, motions, o: dict) -> None:
    from .protocols import load_protocol
    from .suite import run_intercept

    hs = o["horizons"] if o["horizons"] is not None else [float(h) for h in load_protocol("intercept")["horizons_s"]]
    if o["estimator"].startswith("thesis") and o["images"] not in (None, 3):
        raise click.BadParameter(f"the thesis's estimator takes exactly 3 images, not {o['images']}; "
                                 f"use --estimator cv, ca, circle or select for more", param_hint="--images")
    _experiment(name, run_intercept, o, motions=motions, horizons=hs, trials_n=o["trials"],
                estimator=o["estimator"], latency=o["latency"], experiment=name, images=o["images"],
                interval_s=o["interval_s"])


@cli.command("intercept-linear")
@_experiment_options("intercept-linear", "Trials per row (default 100, the thesis's).", calibration=True)
@click.option("--axis", type=click.Choice(list(_AXES)), default="both", show_default=True,
              help="Pure x motion, pure y motion, or both (Table 4.2's two linear blocks).")
@_intercept_options
def intercept_linear(**o):
    """Table 4.2, linear motion: three images, predict T ahead, move, error at T (full-frame px)."""
    _intercept("intercept-linear", _AXES[o["axis"]], o)


@cli.command("intercept-circular")
@_experiment_options("intercept-circular", "Trials per row (default 100, the thesis's).", calibration=True)
@_intercept_options
def intercept_circular(**o):
    """Table 4.2, circular motion (10.16 cm at 1.5 rpm): the same look-then-move trials."""
    _intercept("intercept-circular", ["circular"], o)


@click.command("intercept")
@click.option("--motion", type=click.Choice(["linear", "circular"]), required=True, help="Which Table 4.2 block.")
@click.option("--axis", type=click.Choice(list(_AXES)), default="both", show_default=True,
              help="Linear motion only: pure x, pure y or both.")
@_experiment_options("intercept-MOTION", "Trials per row (default 100, the thesis's).", calibration=True)
@_intercept_options
def run_intercept_cmd(**o):
    """Table 4.2 by motion: `p5 run intercept --motion circular --horizon 5`."""
    name = f"intercept-{o['motion']}"
    if o["out"] == str(Path("results") / "intercept-MOTION"):
        o["out"] = str(Path("results") / name)
    _intercept(name, ["circular"] if o["motion"] == "circular" else _AXES[o["axis"]], o)


@cli.command()
@click.option("--linear", "linear_dir", default=str(Path("results") / "intercept-linear"), show_default=True,
              type=click.Path(file_okay=False), help="Folder of a `p5 intercept-linear` run (Fig 4.1's data).")
@click.option("--static", "static_dir", default=str(Path("results") / "static-imaging"), show_default=True,
              type=click.Path(file_okay=False), help="Folder of a `p5 static-imaging` run (the measurement noise).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0),
              help="Seed of the circular-motion observations of Figs 4.2-4.3.")
@click.option("--out", default=str(Path("results") / "kalman"), show_default=True, type=click.Path(file_okay=False))
@click.option("--plant", "plant_file", type=click.Path(dir_okay=False),
              help="Plant parameter file (default: experiments/plant.toml).")
@click.option("--force", is_flag=True, help="Overwrite a folder that already holds results.")
def kalman(linear_dir, static_dir, seed, out, plant_file, force):
    """Figs 4.1-4.3: the Kalman model's error variance against the linear runs, and the
    filter and the thesis's predictor on circular motion."""
    from .suite import require_results, run_kalman

    spec = load_spec(plant_file)
    require_results(Path(linear_dir) / "trials.csv", "intercept-linear")
    require_results(Path(static_dir) / "summary.csv", "static-imaging")
    out_dir = _out_dir(out, force)
    run_kalman(out_dir, spec, seed, Path(linear_dir), Path(static_dir), progress=_progress("kalman"))
    click.echo(f"wrote {out_dir}: figure-4.1/2/3 .png and .csv")


@cli.command("compare-estimators")
@_experiment_options("compare-estimators", "Trials per cell (default 20).", calibration=True)
@click.option("--static", "static_dir", default=str(Path("results") / "static-imaging"), show_default=True,
              type=click.Path(file_okay=False), help="Folder of a `p5 static-imaging` run (sigma for the bound).")
def compare_estimators(**o):
    """Every predictor on the Table 4.2 trial: estimator x motion x horizon, with the
    thesis's three images and a 2 s look, beside the Cramer-Rao bound (estimators.csv)."""
    from .suite import require_results, run_compare_estimators

    require_results(Path(o["static_dir"]) / "summary.csv", "static-imaging")
    _experiment("compare-estimators", run_compare_estimators, o, static_dir=Path(o["static_dir"]),
                trials_n=o["trials"])


@cli.command("shape-bias")
@_experiment_options("shape-bias", "Frames per shape (default 100).", calibration=False)
def shape_bias(**o):
    """Centre bias of every method on the disk, a turned square and a turned rectangle
    (thesis ch. V: the turtle's true centroid where the cross-hairs are biased)."""
    from .suite import run_shape_bias

    _experiment("shape-bias", run_shape_bias, o, measurements=o["trials"])


@cli.command("laser-depth")
@_experiment_options("laser-depth", None, calibration=True)
def laser_depth(**o):
    """Hold a fixed height over a step and a ramp from the laser spot's image shift
    (thesis ch. V, Fig 5.2); height and standoff errors in cm."""
    from .suite import run_laser_depth

    _experiment("laser-depth", run_laser_depth, o)


@cli.command()
@click.option("--target", "targets", type=click.Choice(["static", "linear", "linear-y", "circular"]), multiple=True,
              help="Target motion(s), repeatable (default: all four; linear moves along x, linear-y along y).")
@click.option("--duration", "duration_s", type=click.FloatRange(1.0, 600.0), default=None,
              help="Sim seconds per run (default: experiments/servo.toml's).")
@_experiment_options("servo", None, calibration=True)
def servo(**o):
    """Closed-loop eye-in-hand servoing: the laser driven onto the disk frame by frame
    (eq 4.13 on the P-5's tx, ty with on-line depth); error, commands and depth over time."""
    from .suite import run_servo

    _experiment("servo", run_servo, o, targets=o["targets"] or ("static", "linear", "linear-y", "circular"),
                duration_s=o["duration_s"])


@cli.command()
@click.option("--target", "targets", type=click.Choice(["static", "linear", "circular"]), multiple=True,
              help="Target motion(s), repeatable (default: all three).")
@_experiment_options("grasp", "Attempts per target (default: experiments/grasp.toml's 100).", calibration=False)
def grasp(**o):
    """Grasp a static or moving object by visual servoing: align, coarse reach, fine
    features, fine reach, grasp, withdraw (the second source's Fig. 2); success rate, time
    to grasp and failures by class per target."""
    from .suite import run_grasp

    summary = _experiment("grasp", run_grasp, o, targets=o["targets"] or ("static", "linear", "circular"),
                          trials=o["trials"])
    for r in [] if summary is None else summary.itertuples():
        click.echo(f"  {r.target:>9}: {r.successes}/{r.trials} grasped ({r.success_rate:.0%}), mean time "
                   f"{r.mean_time_s:.2f} s" + (f"; failures: {r.failures}" if r.failures else ""))


@cli.command()
@click.argument("spec_file", metavar="SPEC.toml", type=click.Path(dir_okay=False))
@click.option("--out", default=str(Path("results") / "sweep"), show_default=True, type=click.Path(file_okay=False),
              help="Folder for the cells (cell-NNN/), cells.csv and sweep.csv.")
@click.option("--workers", default=1, show_default=True, type=click.IntRange(1, 256),
              help="Processes per cell (the numbers do not depend on it).")
@click.option("--scheduler", callback=_scheduler_option, metavar="tcp://HOST:PORT",
              help="Run every cell's trials on this Dask cluster.")
@click.option("--force", is_flag=True, help="Start over in a folder that already holds a sweep.")
@click.option("--resume", is_flag=True, help="Keep finished cells and continue the interrupted one.")
@click.option("--faults", callback=_faults_option, metavar="KIND=P,...", help=_FAULTS_HELP)
def sweep(spec_file, out, workers, scheduler, force, resume, faults):
    """A grid over settings (horizon, estimator, latency, any plant key) of the Table 4.2
    trial: one folder per cell and a combined sweep.csv (see experiments/sweep-example.toml)."""
    from .sweep import cells, load_sweep, run_sweep

    spec = load_sweep(spec_file)
    out_dir = _run_dir(out, force, resume)
    n = len(cells(spec))

    def done(i, total, cell):
        click.echo(f"cell {i + 1}/{total}: " + ", ".join(f"{k}={v}" for k, v in cell.items()))

    combined = run_sweep(spec, out_dir, resume=resume, progress=_progress, on_cell=done, workers=workers,
                         scheduler=scheduler, faults=faults)
    click.echo(f"wrote {out_dir}/sweep.csv ({n} cells, {len(combined)} rows)")


@cli.group("run")
def run_group():
    """Run an experiment by name: `p5 run NAME ...` is `p5 NAME ...`."""


for _cmd in (static_imaging, repeatability, timing, intercept_linear, intercept_circular, kalman, compare_estimators,
             shape_bias, laser_depth, servo, grasp):
    run_group.add_command(_cmd)
run_group.add_command(run_intercept_cmd)


#: Reduced counts for `p5 reproduce --quick` (a look in a minute or two, not the thesis's statistics).
QUICK = {"static-imaging": 50, "repeatability": 20, "timing": 60, "intercept": 10, "compare-estimators": 2,
         "shape-bias": 10, "servo": 6.0, "grasp": 2}


@cli.command()
@click.option("--out", default="results", show_default=True, type=click.Path(file_okay=False),
              help="Folder for every experiment's results (one subfolder each) and REPORT.md.")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0))
@click.option("--quick", is_flag=True, help=f"Reduced trial counts {QUICK} instead of the thesis's.")
@click.option("--workers", default=os.cpu_count() or 1, show_default="this machine's CPU count",
              type=click.IntRange(1, 256), help="Processes per experiment (the numbers do not depend on it).")
@click.option("--scheduler", callback=_scheduler_option, metavar="tcp://HOST:PORT",
              help="Run the trials on this Dask cluster instead.")
@click.option("--force", is_flag=True, help="Replace the results already in --out.")
@click.option("--resume", is_flag=True, help="Keep finished experiments in --out and continue the interrupted one.")
@click.option("--faults", callback=_faults_option, metavar="KIND=P,...", help=_FAULTS_HELP)
def reproduce(out, seed, quick, workers, scheduler, force, resume, faults):
    """Run every experiment: snapshot, calibration, Table 4.1 (static imaging),
    repeatability, timing, Table 4.2 (linear and circular), the Kalman figures, and the
    experiments beyond the thesis (predictors, shape bias, laser depth, servo, grasp), at
    the thesis's counts unless --quick; then write REPORT.md."""
    from .suite import reproduce_all

    root = _run_dir(out, force, resume)
    t0 = time.perf_counter()

    def step(name, seconds, comp):
        click.echo(f"{name}: {root / name} [{seconds:.0f} s]")
        if comp is not None:
            _echo_comparison(_headline(name, comp))

    report = reproduce_all(root, seed=seed, quick=QUICK if quick else None, workers=workers, scheduler=scheduler,
                           resume=resume, progress=_progress, on_step=step, faults=faults)
    click.echo(f"wrote {report} [{time.perf_counter() - t0:.0f} s wall]")


def main(argv=None) -> None:
    """Console-script entry point."""
    cli.main(args=argv, prog_name="p5")


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv[1:])
