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
from .experiment import Context
from .kinematics import UnreachableError, check_joint_limits
from .calibration import CalibrationError
from .distributed import SchedulerError
from .plant.spec import SpecError, load_spec
from .plant.world import GuiError
from .record import FILMABLE, RecordError
from .runner import JournalError, RunOptions, UsageError, is_complete, output_folder
from .settings import SettingsError

#: Errors a user can cause; shown as one line, exit code 1, no traceback (unless --debug).
_USER_ERRORS = (UnreachableError, SpecError, CalibrationError, FileNotFoundError, PermissionError,
                IsADirectoryError, SchedulerError, JournalError, RecordError, GuiError)


class P5Group(click.Group):
    """A click group that turns the project's known errors into one-line messages."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except UsageError as exc:
            raise click.BadParameter(str(exc), param_hint=exc.option) from None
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


_PLANT_HELP = ("The plant: identified (the default: the plant p5 identify fitted, which the committed results ran "
               "on; = experiments/plant-identified.toml), documented (plant.toml's documented values) or a plant "
               "FILE shaped like experiments/plant.toml.")


@click.group(cls=P5Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="p5")
@click.option("--debug", is_flag=True, help="Show full tracebacks for errors.")
@click.option("--gui", is_flag=True,
              help="Run the command with PyBullet's window showing the arm and the target (every trial in this "
                   "process; the camera renders as without it, so the numbers are the same). Needs a display.")
@click.pass_context
def cli(ctx, debug, gui):
    """p5: the 1985 vision-guided GE P-5 robot, rebuilt in PyBullet, and its experiments."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug
    if gui:
        if not has_display():
            raise click.ClickException("--gui needs a display (DISPLAY and WAYLAND_DISPLAY are not set): run the "
                                       "command without --gui, or under a desktop or xvfb-run")
        from .plant import world

        world.use_gui(True)


def has_display() -> bool:
    """Whether a window can be opened: always on Windows and macOS, else with DISPLAY or WAYLAND_DISPLAY."""
    return sys.platform in ("win32", "darwin") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@cli.command()
@click.option("--out", "out", required=True, type=click.Path(file_okay=False), help="Folder for grey.png, binary.png, snapshot.json.")
@click.option("--joints", callback=_joints_option, metavar="TH1,...,TH5", help="Arm joint angles in degrees (default: the home pose over (90, 0) cm).")
@click.option("--object", "object_xy", callback=_xy_option, metavar="X,Y", help="Disk centre on the table, base cm (default: under the home pose).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Plant seed (noise and disturbances).")
@click.option("--settle", "settle_s", default=0.5, show_default=True, type=click.FloatRange(min=0.0, max=600.0), help="Sim seconds to hold the pose before the snap.")
@click.option("--plant", "plant_file", metavar="NAME|FILE", type=click.Path(dir_okay=False), help=_PLANT_HELP)
@click.option("--force", is_flag=True, help="Overwrite an output folder that already holds files.")
def snapshot(out, joints, object_xy, seed, settle_s, plant_file, force):
    """Write what the wrist camera sees: the zoomed grey and binary frames as PNG."""
    from .reproduce import run_snapshot

    spec = load_spec(plant_file)
    _check_on_table(spec, object_xy)
    out_dir = output_folder(out, force)
    info = run_snapshot(out_dir, spec, seed, joints, object_xy, settle_s)
    click.echo(f"wrote {out_dir}/grey.png, binary.png, snapshot.json "
               f"({info['object_pixels']} object pixels at t = {info['t_s']:.3f} s)")


@cli.command()
@click.option("--object", "object_xy", callback=_xy_option, metavar="X,Y", help="Where the operator puts the disk, base cm (default: under home, 90,0).")
@click.option("--out", default=str(Path("results") / "calibration"), show_default=True, type=click.Path(file_okay=False), help="Folder for calibration.json and manifest.json (where the other commands look).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0), help="Experiment seed; each point's plant seed derives from it.")
@click.option("--points", default=12, show_default=True, type=click.IntRange(3, 12), help="Use the first N of the 12 ring offsets (a reduced run).")
@click.option("--settle", "settle_s", default=1.0, show_default=True, type=click.FloatRange(0.0, 60.0), help="Sim seconds to wait after each move before the snap.")
@click.option("--plant", "plant_file", metavar="NAME|FILE", type=click.Path(dir_okay=False), help=_PLANT_HELP)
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


def _many_runs_options(what: str, kept: str):
    """--workers, --scheduler, --force and --resume of a command that runs many experiments
    (``what``: what a worker count is per; ``kept``: what --resume keeps)."""
    opts = [
        click.option("--workers", default=os.cpu_count() or 1, show_default="this machine's CPU count",
                     type=click.IntRange(1, 256), help=f"Processes per {what} (the numbers do not depend on it)."),
        click.option("--scheduler", callback=_scheduler_option, metavar="tcp://HOST:PORT",
                     help="Run the trials on this Dask cluster instead."),
        click.option("--force", is_flag=True, help="Replace the results already in --out."),
        click.option("--resume", is_flag=True, help=f"Keep {kept} in --out and continue the interrupted one."),
    ]

    def apply(f):
        for opt in reversed(opts):
            f = opt(f)
        return f
    return apply


def _input_dest(need) -> str:
    return "input_" + need.experiment.replace("-", "_")


def _common_options(exp, out_default: str) -> list:
    """The options every experiment command takes, from its declarations."""
    opts = [] if exp.count is None else [
        click.option("--trials", type=click.IntRange(min=1), default=None, help=exp.count_help)]
    opts += [
        click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0),
                     help="Experiment seed; every trial's seed derives from it and the trial's index."),
        click.option("--out", default=out_default, show_default=True, type=click.Path(file_okay=False),
                     help="Folder for the results."),
        click.option("--workers", default=1, show_default=True, type=click.IntRange(1, 256),
                     help="Run trials in this many processes (same numbers as 1)."),
        click.option("--scheduler", callback=_scheduler_option, metavar="tcp://HOST:PORT",
                     help="Run trials on this Dask cluster instead (same numbers as 1 worker)."),
        click.option("--plant", "plant_file", metavar="NAME|FILE", type=click.Path(dir_okay=False),
                     help=_PLANT_HELP),
        click.option("--settings", "settings_file", type=click.Path(dir_okay=False),
                     help=f"Settings file (default: the package's {exp.settings_name}.toml, = "
                          f"experiments/{exp.settings_name}.toml)."),
        click.option("--force", is_flag=True, help="Start over in a folder that already holds results."),
        click.option("--resume", is_flag=True,
                     help="Continue an interrupted run in --out (same options) from its trial journal."),
        click.option("--faults", callback=_faults_option, metavar="KIND=P,...", help=_FAULTS_HELP),
    ]
    if exp.calibration:
        opts.append(click.option("--calibration", "calibration_file", type=click.Path(dir_okay=False),
                                 help="calibration.json to use (default: results/calibration/calibration.json)."))
    for need in exp.inputs:
        opts.append(click.option(need.option, _input_dest(need),
                                 default=str(Path("results") / need.experiment), show_default=True,
                                 type=click.Path(file_okay=False), help=need.help))
    return opts + exp.options()


def _progress(label: str):
    """A progress-bar factory: ``factory(total)`` -> click.progressbar on stderr."""
    return lambda total: click.progressbar(length=total, label=label, file=sys.stderr, show_pos=True)


def _echo_comparison(comp) -> None:
    for r in comp.itertuples():
        click.echo(f"  {r.row:>12} {r.quantity:<18} simulated {r.simulated:10.4g}   thesis {r.thesis:10.4g}"
                   f"   ratio {r.ratio:6.3g}")


def run_command(exp, o: dict) -> None:
    """What every experiment command does: load the plant, settings and calibration, check
    the folder and the inputs, run, print the comparison."""
    from .calibration import load_calibration
    from .runner import check_inputs, run_experiment

    spec = load_spec(o["plant_file"]).with_faults(o["faults"])
    try:
        settings = exp.configure(exp.default_settings(o["settings_file"], spec), o)
    except SettingsError as exc:
        if exc.option is None:
            raise
        raise UsageError(str(exc), exc.option) from None
    cal = load_calibration(o["calibration_file"], spec) if exp.calibration else None
    ctx = Context(spec, o["seed"], settings, cal, {need.experiment: Path(o[_input_dest(need)]) for need in exp.inputs})
    check_inputs(exp, ctx)  # before the output folder is touched
    out_dir = output_folder(o["out"], o["force"], o["resume"])
    if o["resume"] and is_complete(out_dir):
        click.echo(f"{out_dir} holds a complete run; nothing to resume")
        return
    run = RunOptions(o["workers"], o["scheduler"], o["resume"], _progress(exp.name))
    summary, comp = run_experiment(exp, out_dir, ctx, run)
    click.echo(f"wrote {out_dir}")
    _echo_comparison(exp.headline(comp))
    for line in exp.echo(summary):
        click.echo(line)


def make_command(exp, name: str | None = None, out_default: str | None = None, extra=(), before=None):
    """The click command of experiment ``exp`` (its options from its declarations)."""
    def callback(**o):
        run_command(before(o) if before else exp, o)

    cmd = callback
    for option in reversed([*extra, *_common_options(exp, out_default or str(Path("results") / exp.name))]):
        cmd = option(cmd)
    return click.command(name or exp.name, help=exp.help)(cmd)


@cli.group("run")
def run_group():
    """Run a command by name: `p5 run NAME ...` is `p5 NAME ...` for every command (and `p5 run
    intercept --motion linear|circular` is the Table 4.2 commands by motion)."""


def _register() -> None:
    from .protocols import EXPERIMENTS
    from .protocols.intercept import CIRCULAR, LINEAR

    def grasp_folder(o):  # `p5 grasp --speed-sweep` writes beside the grasp run, not over it
        if o.get("speed_sweep") and o["out"] == str(Path("results") / "grasp"):
            o["out"] = str(Path("results") / "grasp-sweep")
        return EXPERIMENTS["grasp"]

    for exp in EXPERIMENTS.values():
        cmd = make_command(exp, before=grasp_folder if exp.name == "grasp" else None)
        cli.add_command(cmd)
        run_group.add_command(cmd)

    def by_motion(o):
        if o["out"] == str(Path("results") / "intercept-MOTION"):
            o["out"] = str(Path("results") / f"intercept-{o['motion']}")
        if o["motion"] == "circular":
            o["axis"] = None
        return CIRCULAR if o["motion"] == "circular" else LINEAR

    run_group.add_command(make_command(
        LINEAR, "intercept", str(Path("results") / "intercept-MOTION"),
        extra=[click.option("--motion", type=click.Choice(["linear", "circular"]), required=True,
                            help="Which Table 4.2 block.")],
        before=by_motion))
    run_group.commands["intercept"].help = ("Table 4.2 by motion: `p5 run intercept --motion circular --horizon 5` "
                                            "(--axis applies to linear motion only).")


_register()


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
    """A grid over settings (horizon, estimator, latency, images, interval, any plant key) of
    the Table 4.2 trial: one folder per cell and a combined sweep.csv (see
    experiments/sweep-example.toml)."""
    from .sweep import cells, load_sweep, run_sweep

    spec = load_sweep(spec_file)
    out_dir = output_folder(out, force, resume)
    n = len(cells(spec))

    def done(i, total, cell):
        click.echo(f"cell {i + 1}/{total}: " + ", ".join(f"{k}={v}" for k, v in cell.items()))

    combined = run_sweep(spec, out_dir, RunOptions(workers, scheduler, resume), progress=_progress, on_cell=done,
                         faults=faults)
    click.echo(f"wrote {out_dir}/sweep.csv ({n} cells, {len(combined)} rows)")


@cli.command()
@click.option("--settings", "settings_file", type=click.Path(dir_okay=False), default=None,
              help="The design's file (default experiments/sensitivity.toml: factors, ranges, counts).")
@click.option("--out", default=str(Path("results") / "sensitivity"), show_default=True,
              type=click.Path(file_okay=False), help="Folder for effects.csv, points.csv, values.csv, effects.png.")
@_many_runs_options("point's experiment", "finished points")
def sensitivity(settings_file, out, workers, scheduler, force, resume):
    """What moves what: Morris elementary effects (SALib) of every open parameter (the
    plant's unknowns, the illegible change threshold, the loosely stated target speeds)
    over its admissible range on every thesis statistic (Table 4.1 sigmas, repeatability,
    move time, Table 4.2), with common random numbers across points."""
    from .sensitivity import load_sensitivity, run_sensitivity

    cfg = load_sensitivity(settings_file)
    out_dir = output_folder(out, force, resume)
    t0 = time.perf_counter()

    def done(i, total):
        click.echo(f"point {i + 1}/{total} [{time.perf_counter() - t0:.0f} s]")

    effects = run_sensitivity(cfg, out_dir, RunOptions(workers, scheduler, resume), on_point=done)
    click.echo(f"wrote {out_dir}/effects.csv ({effects.statistic.nunique()} statistics x "
               f"{effects.parameter.nunique()} parameters, {cfg.points} points) [{time.perf_counter() - t0:.0f} s]")


@cli.command()
@click.option("--settings", "settings_file", type=click.Path(dir_okay=False), default=None,
              help="The fit's file (default experiments/identify.toml: training set, parameters, counts).")
@click.option("--out", default=str(Path("results") / "identify"), show_default=True,
              type=click.Path(file_okay=False),
              help="Folder for parameters.csv, train.csv, heldout.csv, claims.csv, convergence.png, "
                   "plant-identified.toml.")
@click.option("--plant", "plant_file", metavar="NAME|FILE", type=click.Path(dir_okay=False), default="documented",
              show_default=True, help="The plant whose open parameters are fitted: documented (plant.toml), "
                                      "identified or a plant FILE.")
@click.option("--write-plant", type=click.Path(dir_okay=False), default=None,
              help="Also write the identified plant file here (e.g. experiments/plant-identified.toml).")
@_many_runs_options("candidate's experiment", "finished candidates")
def identify(settings_file, out, plant_file, write_plant, workers, scheduler, force, resume):
    """Fit the open parameters (inside their admissible ranges) to the fixed training set of
    the thesis's numbers (Table 4.1's average sigmas, the repeatability sigmas, three Table
    4.2 rows), with Optuna's TPE on common random numbers; then run the documented and the
    identified plant on everything else, the predictions."""
    from .identify import load_identify, run_identify

    cfg = load_identify(settings_file)
    base = load_spec(plant_file)
    out_dir = output_folder(out, force, resume)
    t0 = time.perf_counter()

    def done(i, total, loss, best):
        click.echo(f"candidate {i + 1}/{total}: loss {loss:.4g}, best {best:.4g} [{time.perf_counter() - t0:.0f} s]",
                   err=True)

    params = run_identify(cfg, out_dir, RunOptions(workers, scheduler, resume), base=base, on_candidate=done,
                          plant_out=write_plant)
    for r in params.itertuples():
        click.echo(f"  {r.name:<44} {r.fitted:10.4g}  in [{r.lower:g}, {r.upper:g}]  (documented {r.documented:g})"
                   + (f"  at its {r.bound} bound" if r.at_bound else ""))
    click.echo(f"wrote {out_dir} [{time.perf_counter() - t0:.0f} s]")


def _quick_help() -> str:
    from .reproduce import quick_counts

    def value(v) -> str:
        return ",".join(f"{x:g}" for x in v) if isinstance(v, (tuple, list)) else f"{v:g}"

    return "Reduced counts instead of the thesis's: " + "; ".join(
        f"{n} " + ", ".join(f"{k}={value(v)}" for k, v in q.items()) for n, q in quick_counts().items()) + "."


@cli.command()
@click.option("--out", default="results", show_default=True, type=click.Path(file_okay=False),
              help="Folder for every experiment's results (one subfolder each) and REPORT.md.")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0))
@click.option("--quick", is_flag=True, help=_quick_help())
@_many_runs_options("experiment", "finished experiments")
@click.option("--faults", callback=_faults_option, metavar="KIND=P,...", help=_FAULTS_HELP)
@click.option("--with-sensitivity", is_flag=True,
              help="Also run `p5 sensitivity` into OUT/sensitivity before REPORT.md (costly: see "
                   "experiments/sensitivity.toml).")
@click.option("--with-grasp-sweep", is_flag=True,
              help="Also run `p5 grasp --speed-sweep` into OUT/grasp-sweep before REPORT.md (both laws at "
                   "experiments/grasp.toml's sweep_speeds: about 12 minutes on 2 workers).")
@click.option("--with-speed-curve", is_flag=True,
              help="Also run the linear rows at every speed of experiments/speed-curve.toml into OUT/speed-curve "
                   "(the event fraction, means and stds against the speed).")
@click.option("--plant", "plant_file", metavar="NAME|FILE", type=click.Path(dir_okay=False),
              help=_PLANT_HELP + " Its [settings.NAME] tables (an identified plant's) fix those settings too.")
@click.option("--quiet", is_flag=True,
              help="No progress on stderr (which step of how many, each one's bar and ETA); the results' lines "
                   "and the closing table still go to stdout.")
def reproduce(out, seed, quick, workers, scheduler, force, resume, faults, with_sensitivity, with_grasp_sweep,
              with_speed_curve, plant_file, quiet):
    """Run every experiment: snapshot, calibration, then each experiment of the registry
    (Table 4.1, repeatability, timing, Table 4.2 linear and circular, the Kalman figures,
    and the experiments beyond the thesis), at the thesis's counts unless --quick; then
    write REPORT.md."""
    from .protocols import EXPERIMENTS
    from .reproduce import reproduce_all, reproduce_steps

    load_spec(plant_file)  # a bad plant file stops the run before the folder is touched
    root = output_folder(out, force, resume)
    t0 = time.perf_counter()
    steps = reproduce_steps(with_sensitivity, with_grasp_sweep, speed_curve=with_speed_curve)

    def label(name):
        return step_label(steps, name)

    def announce(name):  # "[k/n] name" on stderr as each step starts (a plain line: no control characters)
        if not quiet:
            click.echo(label(name), err=True)

    def step(name, seconds, comp):
        click.echo(f"{name}: {root / name} [{seconds:.0f} s]")
        if comp is not None and name in EXPERIMENTS:
            _echo_comparison(EXPERIMENTS[name].headline(comp))

    report = reproduce_all(root, seed=seed, quick=quick, run=RunOptions(workers, scheduler, resume),
                           progress=None if quiet else (lambda name: _progress(label(name))), on_step=step,
                           on_start=announce, faults=faults, sensitivity=with_sensitivity, plant_file=plant_file,
                           grasp_sweep=with_grasp_sweep, speed_curve=with_speed_curve)
    click.echo(f"wrote {report} [{time.perf_counter() - t0:.0f} s wall]")
    from .report import run_table

    click.echo(run_table(root))


@cli.command()
@click.argument("experiment", type=click.Choice(list(FILMABLE)))
@click.option("--row", default=None,
              help="Which row: a Table 4.2 row (e.g. 'linear y T=5'), a servo run ('circular feedforward 1x') or a "
                   "grasp target ('bar'); default the experiment's first.")
@click.option("--trial", default=0, show_default=True, type=click.IntRange(min=0), help="The trial within the row.")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0),
              help="The run's seed (the trial's own seed derives from it, as in the run).")
@click.option("--out", "out_file", required=True, type=click.Path(dir_okay=False),
              help="FILE.gif, or FILE.mp4 with imageio's ffmpeg backend; FILE.trial.csv beside it holds the "
                   "trial's trials.csv rows.")
@click.option("--fps", default=15.0, show_default=True, type=click.FloatRange(1.0, 60.0),
              help="Film frames per sim second.")
@click.option("--plant", "plant_file", metavar="NAME|FILE", type=click.Path(dir_okay=False), help=_PLANT_HELP)
@click.option("--settings", "settings_file", type=click.Path(dir_okay=False),
              help="The experiment's settings file (default: the package's).")
@click.option("--calibration", "calibration_file", type=click.Path(dir_okay=False),
              help="calibration.json (default: results/calibration/calibration.json; intercept and servo).")
@click.option("--grey", is_flag=True, help="Show the wrist camera's grey frames (default: the binary ones, as "
                                           "the centre finders see them; a GIF of noise-free frames stays small).")
@click.option("--force", is_flag=True, help="Overwrite FILE if it exists.")
def record(experiment, row, trial, seed, out_file, fps, plant_file, settings_file, calibration_file, grey, force):
    """Film one trial: rerun it with its seed (the same numbers as its trials.csv row) and
    write the wrist camera's frames beside an outside view, at sim time."""
    from .calibration import load_calibration
    from .protocols import EXPERIMENTS
    from .record import check_backend, choose_task, film_trial, write_film

    out = Path(out_file)
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise UsageError(f"{out.name}: the film must be a .gif or an .mp4", "--out")
    check_backend(out)  # before anything is filmed in vain
    if out.exists() and not force:
        raise UsageError(f"{out} exists; pass --force to overwrite it", "--out")
    if not out.parent.exists():
        raise UsageError(f"no folder {out.parent} for {out.name}", "--out")
    exp = EXPERIMENTS[experiment]
    spec = load_spec(plant_file)
    settings = exp.default_settings(settings_file, spec)
    cal = load_calibration(calibration_file, spec) if exp.calibration else None
    ctx = Context(spec, seed, settings, cal, {})
    task = choose_task(experiment, exp.tasks(ctx), row, trial)
    t0 = time.perf_counter()
    record_, frames = film_trial(exp, task, fps, binary=not grey)
    trial_csv = out.with_name(out.stem + ".trial.csv")
    exp.summarise(ctx, [record_]).trials.to_csv(trial_csv, index=False)
    write_film(frames, out, fps)
    click.echo(f"wrote {out} ({len(frames)} frames at {fps:g}/s of sim time, {time.perf_counter() - t0:.0f} s) "
               f"and {trial_csv}")


def step_label(steps: list[str], name: str) -> str:
    """``[k/n] name`` of a reproduction's step, or of a part of one (``"speed-curve 31.7
    px/s"`` counts as its step, the first word)."""
    return f"[{steps.index(name.split(' ', 1)[0]) + 1}/{len(steps)}] {name}"


def _alias_every_command() -> None:
    """`p5 run NAME` for every command, not only the experiments."""
    for name, cmd in cli.commands.items():
        if name != "run" and name not in run_group.commands:
            run_group.add_command(cmd)


_alias_every_command()


def main(argv=None) -> None:
    """Console-script entry point."""
    cli.main(args=argv, prog_name="p5")


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv[1:])
