"""Every experiment's command, generated from its declarations (``make_command``), and ``p5
run``."""

from __future__ import annotations

from pathlib import Path

import typing

import click

from ..experiment import Context
from ..plant.spec import load_spec
from ..runner import is_complete, output_folder, RunOptions, UsageError
from ..settings import SettingsError, flags
from .progress import progress_factory
from .group import DEFAULT_WORKERS, _FAULTS_HELP, _faults_option, _PLANT_HELP, _scheduler_option, cli


def _input_dest(need) -> str:
    return "input_" + need.experiment.replace("-", "_")


def _common_options(exp, out_default: str) -> list:
    """The options every experiment command takes, from its declarations."""
    opts = [] if exp.count is None else [
        click.option("--trials", type=click.IntRange(min=1, max=MAX_TRIALS), default=None,
                     help=f"{exp.count_help} At most {MAX_TRIALS:,}.")]
    simulation = [
        click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0),
                     help="Experiment seed; every trial's seed derives from it and the trial's index."),
        click.option("--workers", default=DEFAULT_WORKERS, show_default="this machine's CPU count",
                     type=click.IntRange(1, 256), help="Run trials in this many processes (same numbers as 1)."),
        click.option("--scheduler", callback=_scheduler_option, metavar="tcp://HOST:PORT",
                     help="Run trials on this Dask cluster instead (same numbers as 1 worker)."),
        click.option("--plant", "plant_file", metavar="NAME|FILE", type=click.Path(dir_okay=False),
                     help=_PLANT_HELP),
        click.option("--faults", callback=_faults_option, metavar="KIND=P,...", help=_FAULTS_HELP),
    ]
    opts += (simulation[:1] if exp.simulates else []) + [
        click.option("--out", default=out_default, show_default=True, type=click.Path(file_okay=False),
                     help="Folder for the results."),
        *(simulation[1:4] if exp.simulates else []),
        click.option("--settings", "settings_file", type=click.Path(dir_okay=False),
                     help=f"Settings file (default: the package's {exp.settings_name}.toml, = "
                          f"experiments/{exp.settings_name}.toml)."),
        click.option("--force", is_flag=True, help="Start over in a folder that already holds results."),
        click.option("--resume", is_flag=True,
                     help="Continue an interrupted run in --out (same options) from its trial journal."),
        *(simulation[4:] if exp.simulates else []),
    ]
    if exp.calibration:
        opts.append(click.option("--calibration", "calibration_file", type=click.Path(dir_okay=False),
                                 help="calibration.json to use (default: results/calibration/calibration.json)."))
    for need in exp.inputs:
        opts.append(click.option(need.option, _input_dest(need),
                                 default=str(Path("results") / need.experiment), show_default=True,
                                 type=click.Path(file_okay=False), help=need.help))
    return opts + flag_options(exp) + exp.options()


def flag_options(exp) -> list:
    """The click options of the settings fields ``exp``'s command sets (``Flag``): each
    parses its text into the field's kind (a word of its choices, a number, or the flag's
    own parse) and nothing more; the settings' checks judge the value."""
    out = []
    for name, fl, hint in flags(exp.settings_class, exp.flags_off):
        kind = typing.get_args(hint)[0] if fl.multiple else hint

        def convert(text, fl=fl, kind=kind):
            text = text.strip()
            if fl.choices:
                if text not in fl.choices:
                    raise click.BadParameter(f"{text!r} is not one of {', '.join(map(repr, fl.choices))}")
                return text
            if fl.parse is not None:
                try:
                    return fl.parse(text)
                except ValueError as exc:
                    raise click.BadParameter(str(exc)) from None
            try:
                return int(text) if kind is int else float(text)
            except ValueError:
                raise click.BadParameter(f"{text!r} is not a {'whole ' if kind is int else ''}number") from None

        def callback(ctx, param, value, fl=fl, convert=convert):
            if value is None or value == ():
                return None
            if not fl.multiple:
                return convert(value)
            parts = [convert(part) for text in value for part in text.split(",")]
            return tuple(dict.fromkeys(parts) if fl.unique else parts)

        metavar = fl.metavar or ("[" + "|".join(fl.choices) + "]" if fl.choices
                                 else ("INTEGER" if kind is int else "FLOAT"))
        out.append(click.option(fl.name, name, multiple=fl.multiple, callback=callback, metavar=metavar,
                                help=fl.help_text()))
    return out


#: The largest ``--trials`` a command takes: far beyond any study here (the thesis's counts are
#: 100 to 1000), small enough that the task list fits in memory.
MAX_TRIALS = 1_000_000


def _progress(label: str):
    """A progress factory on stderr (``progress.progress_factory``: a bar on a terminal,
    moving lines in a pipe)."""
    return progress_factory(label)


def _echo_comparison(comp, summary=None, ran_column: str | None = None) -> None:
    """The comparison's lines; a row's label is the thesis's (its counts), so each line
    says how many this run's number comes from when the summary tells."""
    ran = {}
    if ran_column and summary is not None and {"row", ran_column} <= set(summary.columns):
        for row, n in zip(summary.row, summary[ran_column]):
            ran.setdefault(row, n)  # the first line of a row: the method the thesis tabulates
    for r in comp.itertuples():
        n = f" ({int(ran[r.row])} ran)" if r.row in ran else ""
        click.echo(f"  {r.row:>12} {r.quantity:<18} simulated {r.simulated:10.4g}{n:<11}  thesis {r.thesis:10.4g}"
                   f"   ratio {r.ratio:6.3g}")


def _inputs_spec(exp, o: dict):
    """The plant the first input run of ``exp`` ran on (its manifest's), else the default
    plant: a results-reading experiment records the plant its inputs ran on."""
    from ..output import read_manifest
    from ..plant.spec import PlantSpec

    for need in exp.inputs:
        man = Path(o[_input_dest(need)]) / "manifest.json"
        if man.exists():
            data = read_manifest(man.parent).get("spec")
            if isinstance(data, dict):
                return PlantSpec(data, str(man))
    return load_spec()


def run_command(exp, o: dict) -> None:
    """What every experiment command does: load the plant, settings and calibration, check
    the folder and the inputs, run, print the comparison."""
    from ..calibration import load_calibration
    from ..runner import check_inputs, run_experiment

    if exp.simulates:
        spec = load_spec(o["plant_file"]).with_faults(o["faults"])
    else:  # it reads its inputs alone: their plant is its plant, on one worker
        o = {"seed": 0, "workers": 1, "scheduler": None, **o}
        spec = _inputs_spec(exp, o)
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
    _echo_comparison(exp.headline(comp), summary, exp.ran_column)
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
    from ..protocols import EXPERIMENTS
    from ..protocols.intercept import CIRCULAR, LINEAR

    for exp in EXPERIMENTS.values():
        cmd = make_command(exp)
        cli.add_command(cmd)
        run_group.add_command(cmd)

    def by_motion(o):
        if o["out"] == str(Path("results") / "intercept-MOTION"):
            o["out"] = str(Path("results") / f"intercept-{o['motion']}")
        return CIRCULAR if o["motion"] == "circular" else LINEAR  # --axis: linear only (CIRCULAR.flags_off)

    run_group.add_command(make_command(
        LINEAR, "intercept", str(Path("results") / "intercept-MOTION"),
        extra=[click.option("--motion", type=click.Choice(["linear", "circular"]), required=True,
                            help="Which Table 4.2 block.")],
        before=by_motion))
    run_group.commands["intercept"].help = ("Table 4.2 by motion: `p5 run intercept --motion circular --horizon 5` "
                                            "(--axis applies to linear motion only).")


_REGISTERED = _register()
