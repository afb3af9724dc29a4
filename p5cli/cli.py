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
from .kinematics import UnreachableError, check_joint_limits, home_joints
from .calibration import CalibrationError
from .output import write_json_atomic
from .plant.spec import SpecError, load_spec

#: Errors a user can cause; shown as one line, exit code 1, no traceback (unless --debug).
_USER_ERRORS = (UnreachableError, SpecError, CalibrationError, FileNotFoundError, PermissionError,
                IsADirectoryError)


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


def _out_dir(path: str, force: bool) -> Path:
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise click.BadParameter(f"{out} exists and is not a folder", param_hint="--out")
    if out.exists() and any(out.iterdir()) and not force:
        raise click.BadParameter(f"{out} already holds results; pass --force to overwrite them",
                                 param_hint="--out")
    out.mkdir(parents=True, exist_ok=True)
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


def _snapshot(out: Path, joints, object_xy, seed: int, settle_s: float, plant_file) -> dict:
    from .plant import Plant, Static
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.image as mpimg

    spec = load_spec(plant_file)
    t_wall = time.perf_counter()
    with Plant(seed=seed, spec=spec) as plant:
        q = home_joints() if joints is None else joints
        plant.set_joints(q)
        xy = tuple(spec.geometry.home_xyz_cm[:2]) if object_xy is None else object_xy
        plant.place_object(Static(*xy))
        plant.step(settle_s)
        frame = plant.snap()
        mpimg.imsave(out / "grey.png", frame.grey, cmap="gray", vmin=0, vmax=255)
        mpimg.imsave(out / "binary.png", frame.binary.astype(np.uint8) * 255, cmap="gray", vmin=0, vmax=255)
        info = {
            "seed": seed,
            "t_s": frame.t_s,
            "joints_deg": np.degrees(plant.joints()).round(4).tolist(),
            "T_base_link5_cm": frame.T_base_link5.round(5).tolist(),
            "object_xy_cm": list(xy),
            "image_size_px": list(frame.grey.shape[::-1]),
            "object_pixels": int(frame.binary.sum()),
            "plant_file": spec.source,
            "wall_s": round(time.perf_counter() - t_wall, 3),
            "version": __version__,
        }
    write_json_atomic(out / "snapshot.json", info)
    return info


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
    out_dir = _out_dir(out, force)
    info = _snapshot(out_dir, joints, object_xy, seed, settle_s, plant_file)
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
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise click.BadParameter(f"{out_dir} exists and is not a folder", param_hint="--out")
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
def _experiment_options(name: str, trials_help: str, calibration: bool):
    """The options every experiment command shares."""
    def deco(f):
        opts = [
            click.option("--trials", type=click.IntRange(min=1), default=None, help=trials_help),
            click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0),
                         help="Experiment seed; every trial's seed derives from it and the trial's index."),
            click.option("--out", default=str(Path("results") / name), show_default=True,
                         type=click.Path(file_okay=False), help="Folder for the results."),
            click.option("--workers", default=1, show_default=True, type=click.IntRange(1, 256),
                         help="Run trials in this many processes (same numbers as 1)."),
            click.option("--plant", "plant_file", type=click.Path(dir_okay=False),
                         help="Plant parameter file (default: experiments/plant.toml)."),
            click.option("--force", is_flag=True, help="Overwrite a folder that already holds results."),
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
    return comp


def _experiment(name: str, run_fn, out, force, plant_file, calibration_file=False, **kw):
    """Load the plant (and calibration), check the folder, run, print the comparison."""
    from .calibration import load_calibration

    spec = load_spec(plant_file)
    if calibration_file is not False:
        kw["cal"] = load_calibration(calibration_file)
    out_dir = _out_dir(out, force)
    _, comp = run_fn(out_dir, spec, progress=_progress(name), **kw)
    click.echo(f"wrote {out_dir}")
    _echo_comparison(_headline(name, comp))


@cli.command("static-imaging")
@_experiment_options("static-imaging", "Measurements per run (default 1000, the thesis's).", calibration=False)
def static_imaging(trials, seed, out, workers, plant_file, force):
    """Table 4.1: centre scatter of a still object at 5 field positions, runs A and B.

    Writes trials.csv (one row per measurement and centre method), summary.csv (Table
    4.1, cross-hairs, zoomed px), methods.csv (every method's scatter), comparison.csv,
    acf/allan CSV and PNG (the scatter's time scale) and manifest.json.
    """
    from .suite import run_static_imaging

    _experiment("static-imaging", run_static_imaging, out, force, plant_file, seed=seed, measurements=trials,
                workers=workers)


@cli.command()
@_experiment_options("repeatability", "Trials (default 100, the thesis's).", calibration=True)
def repeatability(trials, seed, out, workers, plant_file, force, calibration_file):
    """Repeatability: image a still object from home, move the laser over it, image again
    (error = disk minus laser, full-frame px)."""
    from .suite import run_repeatability

    _experiment("repeatability", run_repeatability, out, force, plant_file, calibration_file, seed=seed,
                trials_n=trials, workers=workers)


@cli.command()
@_experiment_options("timing", "Runs (default 1000, the thesis's).", calibration=True)
def timing(trials, seed, out, workers, plant_file, force, calibration_file):
    """Timing: wall time of the calculation (three frames to joint angles) on this machine,
    sim time of the robot moves."""
    from .suite import run_timing

    _experiment("timing", run_timing, out, force, plant_file, calibration_file, seed=seed, runs=trials,
                workers=workers)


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


def _intercept_options(f):
    f = click.option("--latency", default="thesis", show_default=True, callback=_latency_option,
                     help="Sim time the calculation takes: 'thesis' (experiments/intercept.toml), "
                          "'measured' (this machine's wall time) or seconds.")(f)
    f = click.option("--estimator", type=click.Choice(sorted(_ESTIMATORS)), default="thesis", show_default=True,
                     help="thesis: the listing's arithmetic (which made Table 4.2); thesis-text: its equations.")(f)
    f = click.option("--horizon", "horizons", multiple=True, callback=_horizons_option, metavar="T[,T...]",
                     help="Estimation time(s) T in s, repeatable or comma-separated (default 3,5,7,9).")(f)
    return f


_ESTIMATORS = ("thesis", "thesis-text")
_AXES = {"x": ["linear-x"], "y": ["linear-y"], "both": ["linear-y", "linear-x"]}


def _intercept(name, motions, horizons, trials, seed, out, workers, plant_file, force, calibration_file,
               estimator, latency):
    from .protocols import load_protocol
    from .suite import run_intercept

    hs = horizons if horizons is not None else [float(h) for h in load_protocol("intercept")["horizons_s"]]
    _experiment(name, run_intercept, out, force, plant_file, calibration_file, seed=seed, motions=motions,
                horizons=hs, trials_n=trials, estimator=estimator, latency=latency, workers=workers,
                experiment=name)


@cli.command("intercept-linear")
@_experiment_options("intercept-linear", "Trials per row (default 100, the thesis's).", calibration=True)
@click.option("--axis", type=click.Choice(list(_AXES)), default="both", show_default=True,
              help="Pure x motion, pure y motion, or both (Table 4.2's two linear blocks).")
@_intercept_options
def intercept_linear(trials, seed, out, workers, plant_file, force, calibration_file, axis, horizons, estimator,
                     latency):
    """Table 4.2, linear motion: three images, predict T ahead, move, error at T (full-frame px)."""
    _intercept("intercept-linear", _AXES[axis], horizons, trials, seed, out, workers, plant_file, force,
               calibration_file, estimator, latency)


@cli.command("intercept-circular")
@_experiment_options("intercept-circular", "Trials per row (default 100, the thesis's).", calibration=True)
@_intercept_options
def intercept_circular(trials, seed, out, workers, plant_file, force, calibration_file, horizons, estimator,
                       latency):
    """Table 4.2, circular motion (10.16 cm at 1.5 rpm): the same look-then-move trials."""
    _intercept("intercept-circular", ["circular"], horizons, trials, seed, out, workers, plant_file, force,
               calibration_file, estimator, latency)


@click.command("intercept")
@click.option("--motion", type=click.Choice(["linear", "circular"]), required=True, help="Which Table 4.2 block.")
@click.option("--axis", type=click.Choice(list(_AXES)), default="both", show_default=True,
              help="Linear motion only: pure x, pure y or both.")
@_experiment_options("intercept-MOTION", "Trials per row (default 100, the thesis's).", calibration=True)
@_intercept_options
def run_intercept_cmd(motion, axis, trials, seed, out, workers, plant_file, force, calibration_file, horizons,
                      estimator, latency):
    """Table 4.2 by motion: `p5 run intercept --motion circular --horizon 5`."""
    name = f"intercept-{motion}"
    if out == str(Path("results") / "intercept-MOTION"):
        out = str(Path("results") / name)
    motions = ["circular"] if motion == "circular" else _AXES[axis]
    _intercept(name, motions, horizons, trials, seed, out, workers, plant_file, force, calibration_file,
               estimator, latency)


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
    from .suite import run_kalman

    spec = load_spec(plant_file)
    for path, command in ((Path(linear_dir) / "trials.csv", "intercept-linear"),
                          (Path(static_dir) / "summary.csv", "static-imaging")):
        if not path.exists():
            raise click.ClickException(f"{path} not found; make it with `p5 {command}` (or point to its folder)")
    out_dir = _out_dir(out, force)
    fig41, _ = run_kalman(out_dir, spec, seed, Path(linear_dir), Path(static_dir), progress=_progress("kalman"))
    click.echo(f"wrote {out_dir}: figure-4.1/2/3 .png and .csv")


@cli.group("run")
def run_group():
    """Run an experiment by name: `p5 run NAME ...` is `p5 NAME ...`."""


for _cmd in (static_imaging, repeatability, timing, intercept_linear, intercept_circular, kalman):
    run_group.add_command(_cmd)
run_group.add_command(run_intercept_cmd)


#: Reduced counts for `p5 reproduce --quick` (a look in a minute or two, not the thesis's statistics).
QUICK = {"static-imaging": 50, "repeatability": 20, "timing": 60, "intercept": 10}


@cli.command()
@click.option("--out", default="results", show_default=True, type=click.Path(file_okay=False),
              help="Folder for every experiment's results (one subfolder each; they are replaced).")
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0))
@click.option("--quick", is_flag=True, help=f"Reduced trial counts {QUICK} instead of the thesis's.")
@click.option("--workers", default=os.cpu_count() or 1, show_default="this machine's CPU count",
              type=click.IntRange(1, 256), help="Processes per experiment (the numbers do not depend on it).")
def reproduce(out, seed, quick, workers):
    """Run every experiment: snapshot, calibration, Table 4.1 (static imaging),
    repeatability, timing, Table 4.2 (linear and circular) and the Kalman figures, at the
    thesis's counts unless --quick."""
    from .calibration import CALIBRATION_FILE, clear_calibration, load_calibration, run_calibration
    from .protocols import load_protocol
    from .suite import run_intercept, run_kalman, run_repeatability, run_static_imaging, run_timing

    root = Path(out)
    root.mkdir(parents=True, exist_ok=True)
    spec = load_spec()
    horizons = [float(h) for h in load_protocol("intercept")["horizons_s"]]
    t0 = time.perf_counter()
    snap_dir = _out_dir(str(root / "snapshot"), force=True)
    info = _snapshot(snap_dir, None, None, seed, 0.5, None)
    click.echo(f"snapshot: {snap_dir} ({info['object_pixels']} object pixels)")
    cal_dir = root / "calibration"
    clear_calibration(cal_dir)
    fit = run_calibration(cal_dir, spec, seed=seed)
    cal = load_calibration(cal_dir / CALIBRATION_FILE)
    click.echo(f"calibration: {cal_dir} (mean-square error x {fit.mse_cm2[0]:.5f}, y {fit.mse_cm2[1]:.5f} cm^2)"
               f" [{time.perf_counter() - t0:.0f} s]")
    steps = [
        ("static-imaging", run_static_imaging, {"measurements": QUICK["static-imaging"] if quick else None}),
        ("repeatability", run_repeatability, {"cal": cal, "trials_n": QUICK["repeatability"] if quick else None}),
        ("timing", run_timing, {"cal": cal, "runs": QUICK["timing"] if quick else None}),
        ("intercept-linear", run_intercept, {"cal": cal, "motions": ["linear-y", "linear-x"], "horizons": horizons,
                                             "trials_n": QUICK["intercept"] if quick else None,
                                             "experiment": "intercept-linear"}),
        ("intercept-circular", run_intercept, {"cal": cal, "motions": ["circular"], "horizons": horizons,
                                               "trials_n": QUICK["intercept"] if quick else None,
                                               "experiment": "intercept-circular"}),
    ]
    for name, fn, kw in steps:
        t_step = time.perf_counter()
        d = _out_dir(str(root / name), force=True)
        _, comp = fn(d, spec, seed=seed, workers=workers, progress=_progress(name), **kw)
        click.echo(f"{name}: {d} [{time.perf_counter() - t_step:.0f} s]")
        _echo_comparison(_headline(name, comp))
    t_step = time.perf_counter()
    d = _out_dir(str(root / "kalman"), force=True)
    run_kalman(d, spec, seed, root / "intercept-linear", root / "static-imaging", progress=_progress("kalman"))
    click.echo(f"kalman: {d} [{time.perf_counter() - t_step:.0f} s]")
    click.echo(f"done in {time.perf_counter() - t0:.0f} s wall")


def main(argv=None) -> None:
    """Console-script entry point."""
    cli.main(args=argv, prog_name="p5")


if __name__ == "__main__":  # pragma: no cover
    main(sys.argv[1:])
