"""The commands that run many experiments or film one: ``p5 sweep``, ``sensitivity``,
``identify``, ``reproduce``, ``record``."""

from __future__ import annotations

import os
import time
from pathlib import Path

import click

from ..experiment import Context
from ..plant.spec import load_spec
from ..protocols import optional
from ..record import FILMABLE
from ..runner import output_folder, RunOptions, UsageError
from .experiments import _echo_comparison, _progress
from .group import (DEFAULT_WORKERS, _FAULTS_HELP, _faults_option, _many_runs_options, _PLANT_HELP,
                    _scheduler_option, cli)


@cli.command()
@click.argument("spec_file", metavar="SPEC.toml", type=click.Path(dir_okay=False))
@click.option("--out", default=str(Path("results") / "sweep"), show_default=True, type=click.Path(file_okay=False),
              help="Folder for the cells (cell-NNN/), cells.csv and sweep.csv.")
@click.option("--workers", default=DEFAULT_WORKERS, show_default="this machine's CPU count",
              type=click.IntRange(1, 256), help="Processes per cell (the numbers do not depend on it).")
@click.option("--scheduler", callback=_scheduler_option, metavar="tcp://HOST:PORT",
              help="Run every cell's trials on this Dask cluster.")
@click.option("--force", is_flag=True, help="Start over in a folder that already holds a sweep.")
@click.option("--resume", is_flag=True, help="Keep finished cells and continue the interrupted one.")
@click.option("--faults", callback=_faults_option, metavar="KIND=P,...", help=_FAULTS_HELP)
def sweep(spec_file, out, workers, scheduler, force, resume, faults):
    """A grid over settings (horizon, estimator, latency, images, interval, any plant key) of
    the Table 4.2 trial: one folder per cell and a combined sweep.csv (see
    experiments/sweep-example.toml)."""
    from ..sweep import cells, load_sweep, run_sweep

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
    from ..sensitivity import load_sensitivity, run_sensitivity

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
@click.option("--rewrite-plant", is_flag=True,
              help="No fit: write the identified plant again from OUT/parameters.csv into the --plant as it is "
                   "now (after a plant change adds a parameter the fit has not seen; it keeps its documented value).")
@_many_runs_options("candidate's experiment", "finished candidates")
def identify(settings_file, out, plant_file, write_plant, rewrite_plant, workers, scheduler, force, resume):
    """Fit the open parameters (inside their admissible ranges) to the fixed training set of
    the thesis's numbers (Table 4.1's average sigmas, the repeatability sigmas, three Table
    4.2 rows), with Optuna's TPE on common random numbers; then run the documented and the
    identified plant on everything else, the predictions."""
    from ..identify import carry_fit, load_identify, run_identify

    cfg = load_identify(settings_file)
    base = load_spec(plant_file)
    if rewrite_plant:
        if not (Path(out) / "parameters.csv").exists():
            raise click.UsageError(f"--rewrite-plant needs a fit in --out: {out}/parameters.csv does not exist")
        try:
            carry_fit(cfg, Path(out), base, write_plant)
        except ValueError as exc:
            raise click.UsageError(str(exc)) from None
        click.echo(f"wrote {out}/plant-identified.toml" + (f" and {write_plant}" if write_plant else "")
                   + " (the committed fit's values, carried onto the current plant)")
        return
    out_dir = output_folder(out, force, resume)
    t0 = time.perf_counter()

    def done(i, total, loss, best, sampler):
        click.echo(f"{sampler} candidate {i + 1}/{total}: loss {loss:.4g}, best {best:.4g} "
                   f"[{time.perf_counter() - t0:.0f} s]", err=True)

    params = run_identify(cfg, out_dir, RunOptions(workers, scheduler, resume), base=base, on_candidate=done,
                          plant_out=write_plant)
    for r in params.itertuples():
        click.echo(f"  {r.name:<44} {r.fitted:10.4g}  in [{r.lower:g}, {r.upper:g}]  (documented {r.documented:g})"
                   + (f"  at its {r.bound} bound" if r.at_bound else ""))
    click.echo(f"wrote {out_dir} [{time.perf_counter() - t0:.0f} s]")


def _with_flag(exp) -> str:
    """The keyword of ``p5 reproduce --with-NAME`` for optional experiment ``exp``."""
    return "with_" + exp.name.replace("-", "_")


def _optional_experiments(cmd):
    """``--with-NAME`` on ``p5 reproduce`` for each experiment a plain reproduction leaves
    out (``Experiment.reproduced = False``), its help the experiment's own."""
    for exp in reversed(optional()):
        cmd = click.option(f"--with-{exp.name}", _with_flag(exp), is_flag=True,
                           help=f"Also run `p5 {exp.name}` into OUT/{exp.name} (never reduced): {exp.help}")(cmd)
    return cmd


def _quick_help() -> str:
    from ..reproduce import quick_counts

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
@_optional_experiments
@click.option("--with-speed-curve", is_flag=True,
              help="Also run the linear rows at every speed of experiments/speed-curve.toml into OUT/speed-curve "
                   "(the event fraction, means and stds against the speed).")
@click.option("--plant", "plant_file", metavar="NAME|FILE", type=click.Path(dir_okay=False),
              help=_PLANT_HELP + " Its [settings.NAME] tables (an identified plant's) fix those settings too.")
@click.option("--rerun-studies", is_flag=True,
              help="Run the studies asked for with --with-... again even where OUT holds one this code made on this plant (by default such a study is kept, "
                   "and REPORT.md says which commit made it and when; a stale one is always run again).")
@click.option("--quiet", is_flag=True,
              help="No progress on stderr (which step of how many, each one's bar and ETA); the results' lines "
                   "and the closing table still go to stdout.")
def reproduce(out, seed, quick, workers, scheduler, force, resume, faults, with_sensitivity, with_speed_curve,
              rerun_studies, plant_file, quiet, **with_optional):
    """Run every experiment: snapshot, calibration, then each experiment of the registry
    (Table 4.1, repeatability, timing, Table 4.2 linear and circular, the Kalman figures,
    and the experiments beyond the thesis), at the thesis's counts unless --quick; then
    write REPORT.md."""
    from ..protocols import EXPERIMENTS
    from ..reproduce import reproduce_all, reproduce_steps

    load_spec(plant_file)  # a bad plant file stops the run before the folder is touched
    root = output_folder(out, force, resume)
    t0 = time.perf_counter()
    also = tuple(e.name for e in optional() if with_optional[_with_flag(e)])
    steps = reproduce_steps(with_sensitivity, also, speed_curve=with_speed_curve)

    def label(name):
        return step_label(steps, name)

    def announce(name):  # "[k/n] name" on stderr as each step starts (a plain line: no control characters)
        if not quiet:
            click.echo(label(name), err=True)

    def step(name, seconds, comp):
        click.echo(f"{name}: {root / name} [{seconds:.0f} s]")
        if comp is not None and name in EXPERIMENTS:
            _echo_comparison(EXPERIMENTS[name].headline(comp))

    def reuse(name, state):
        click.echo(f"{name}: {root / name} kept: this code made it on this plant "
                   f"(commit {(state.git_commit or 'unknown')[:10]}, {state.made_utc}, {state.wall_s:.0f} s then)")

    report = reproduce_all(root, seed=seed, quick=quick, run=RunOptions(workers, scheduler, resume),
                           progress=None if quiet else (lambda name: _progress(label(name))), on_step=step,
                           on_start=announce, faults=faults, sensitivity=with_sensitivity, plant_file=plant_file,
                           also=also, speed_curve=with_speed_curve, rerun_studies=rerun_studies,
                           on_reuse=reuse)
    click.echo(f"wrote {report} [{time.perf_counter() - t0:.0f} s wall]")
    from ..report import run_table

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
    from ..calibration import load_calibration
    from ..protocols import EXPERIMENTS
    from ..record import check_backend, choose_task, film_trial, write_film

    out = Path(out_file)
    if out.suffix.lower() not in (".gif", ".mp4"):
        raise UsageError(f"{out.name}: the film must be a .gif or an .mp4", "--out")
    check_backend(out)  # before anything is filmed in vain
    if out.exists() and not force:
        raise UsageError(f"{out} exists; pass --force to overwrite it", "--out")
    if not out.parent.exists():
        raise UsageError(f"no folder {out.parent} for {out.name}", "--out")
    if not os.access(out.parent, os.W_OK):  # said before the trial is rerun, not after
        raise UsageError(f"{out.parent} is not writable: the film cannot be written there", "--out")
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
    click.echo(f"wrote {out}: {len(frames)} frames at {fps:g} a sim second ({len(frames) / fps:.1f} s of sim time; "
               f"made in {time.perf_counter() - t0:.0f} s of wall time) and {trial_csv}")


def step_label(steps: list[str], name: str) -> str:
    """``[k/n] name`` of a reproduction's step, or of a part of one (``"speed-curve 31.7
    px/s"`` counts as its step, the first word)."""
    return f"[{steps.index(name.split(' ', 1)[0]) + 1}/{len(steps)}] {name}"
