"""What one experiment is: the small interface every module under ``p5cli/protocols``
implements, and what the runner hands it.

An experiment is a name and a title, a frozen ``Settings`` dataclass read from
``experiments/NAME.toml``, ``tasks(ctx)`` (one frozen, picklable task per trial, each
carrying its own seed), ``trial(task) -> record`` (a module-level function, so any worker
can run it), ``summarise(ctx, records) -> Outcome`` (the thesis's table and any further
tables), ``plot``, the thesis table it sits beside, and ``why(folder)``: its difference
from the thesis in words computed from the run's own files.  The CLI's commands,
``p5 run NAME``, ``p5 reproduce --quick``'s counts and order, and REPORT.md's sections
are all generated from the registry of these (``p5cli.protocols.EXPERIMENTS``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, ClassVar, Sequence


from .lazy import lazy_module
from .plant import PlantSpec
from .settings import SettingsError, flag_changes, load_settings

pd = lazy_module("pandas", __name__, "pd")


@dataclass(frozen=True)
class Context:
    """What one run of an experiment knows: the plant, the experiment seed, its settings,
    the calibration (experiments that point the laser), and the folders of the other
    experiments' results it reads (``inputs``: experiment name -> folder)."""

    spec: PlantSpec
    seed: int
    settings: Any
    calibration: Any = None
    inputs: dict = field(default_factory=dict)

    def input(self, name: str) -> Path:
        """The folder of experiment ``name``'s results (FileNotFoundError when unset)."""
        if name not in self.inputs:
            raise FileNotFoundError(f"this run needs the results of `p5 {name}`")
        return Path(self.inputs[name])


@dataclass
class Outcome:
    """What ``summarise`` returns: trials.csv's and summary.csv's frames, further CSVs
    (file name -> frame), extra manifest fields, the counts by status (default: the
    trials' status column) and the sim seconds the trials used."""

    trials: pd.DataFrame
    summary: pd.DataFrame
    sim_s: float
    files: dict = field(default_factory=dict)
    manifest: dict = field(default_factory=dict)
    counts: dict | None = None


@dataclass(frozen=True)
class Input:
    """A folder of another experiment's results that this one reads: the CLI option
    (``--static``), the experiment that makes it and the files it needs there."""

    option: str
    experiment: str
    files: tuple[str, ...]
    help: str


class Experiment:
    """The interface (class attributes are the declarations; see the module docstring)."""

    name: ClassVar[str]
    title: ClassVar[str]                    # REPORT.md's heading
    help: ClassVar[str]                     # the command's --help text
    settings_class: ClassVar[type]
    settings_name: ClassVar[str]            # experiments/NAME.toml (several experiments may share one)
    table: ClassVar[str] = "none"           # the thesis table in thesis_tables.csv, or "none"
    calibration: ClassVar[bool] = False     # needs a camera calibration
    simulates: ClassVar[bool] = True        # builds plants (False: reads its inputs' results alone, so its
                                            # command takes no --seed, --plant, --workers, --scheduler or --faults)
    count: ClassVar[str | None] = None      # the settings field `--trials` sets
    count_help: ClassVar[str] = ""
    ran_column: ClassVar[str | None] = None  # summary.csv's column of how many made each row's numbers
    quick: ClassVar[dict] = {}              # settings for `p5 reproduce --quick`
    studied: ClassVar[bool] = False         # run at every point of `p5 sensitivity` and `p5 identify`
    reproduced: ClassVar[bool] = True       # run by a plain `p5 reproduce` (else only with --with-NAME)
    filmable: ClassVar[bool] = False        # `p5 record` films its trials
    films: ClassVar[tuple[str, ...]] = ()   # the rows `p5 reproduce` films (trial 0 of each)
    quick_films: ClassVar[tuple[str, ...]] = ()  # ... and `p5 reproduce --quick`
    plots: ClassVar[tuple[str, ...]] = ()
    inputs: ClassVar[tuple[Input, ...]] = ()
    units: ClassVar[str] = ""
    why_label: ClassVar[str] = "Why it differs"
    flags_off: ClassVar[tuple[str, ...]] = ()  # settings fields whose Flag this command does not offer

    # ------------------------------------------------------------- settings
    def default_settings(self, path: str | Path | None = None, spec=None):
        """The settings from ``experiments/<settings_name>.toml`` (or ``path``), with the keys
        plant ``spec``'s ``[settings.<settings_name>]`` fixes when no ``path`` is given."""
        return load_settings(self.settings_class, self.settings_name, path,
                             spec.settings_for(self.settings_name) if spec is not None else None)

    def options(self) -> list[Callable]:
        """Further click options of this experiment's command."""
        return []

    def configure(self, settings, opts: dict):
        """The settings with the command's options applied: ``--trials`` and the settings
        fields' flags (``p5cli.settings.Flag``), all at once and checked by the settings
        themselves; an error names the option that set the value it is about."""
        if self.count and opts.get("trials") is not None:
            settings = replace(settings, {self.count: opts["trials"]}, "--trials")
        changes = flag_changes(self.settings_class, opts, self.flags_off)
        if changes:
            settings = replace(settings, {k: v for k, (v, _) in changes.items()}, next(iter(changes.values()))[1])
        return settings

    def quick_settings(self, settings):
        """The reduced settings of ``p5 reproduce --quick``."""
        return dataclasses.replace(settings, **self.quick) if self.quick else settings

    def thesis_rows(self, rows: pd.DataFrame) -> pd.DataFrame:
        """Which of the thesis's lines of ``table`` this experiment reproduces (default: all;
        Table 4.2's two experiments each take their motion's rows)."""
        return rows

    def film_key(self, task) -> tuple[str, int]:
        """(row, trial) of one of this experiment's tasks, as ``p5 record --row --trial``
        names it (default: the task's ``row`` and ``trial``)."""
        return task.row, int(task.trial)

    def study_settings(self, settings, counts: dict):
        """``settings`` at a study's reduced ``counts`` (the [counts] table of
        experiments/sensitivity.toml or identify.toml: static_measurements, static_runs,
        repeatability_trials, intercept_trials); only a ``studied`` experiment has them."""
        raise NotImplementedError(f"the studies do not run {self.name}")

    def study_statistics(self, comparison: pd.DataFrame, every_row: bool = False) -> pd.DataFrame:
        """The comparison lines a study takes as this experiment's statistics (default: all;
        ``every_row``: also the per-run lines an average summarises)."""
        return comparison

    # ------------------------------------------------------------------ run
    def check(self, ctx: Context) -> None:
        """What the inputs must hold beyond their files (UsageError, before the output folder
        is touched); default: nothing."""

    def tasks(self, ctx: Context) -> Sequence:
        raise NotImplementedError

    trial: ClassVar[Callable[[Any], Any]]

    def summarise(self, ctx: Context, records: list) -> Outcome:
        raise NotImplementedError

    def plot(self, ctx: Context, outcome: Outcome, out: Path) -> None:
        """Write ``plots`` into ``out`` (default: none)."""

    # --------------------------------------------------------------- output
    def headline(self, comparison: pd.DataFrame) -> pd.DataFrame:
        """The comparison lines the command prints (default: all)."""
        return comparison

    def echo(self, summary: pd.DataFrame) -> list[str]:
        """Further lines the command prints after the comparison."""
        return []


def record_rows(result):
    """A trial's result as the runner journals it and ``summarise`` reads it: a record
    dataclass (whose fields are its trials.csv columns, in order) as a dict of those
    fields in that order; a list of results item by item; anything else as it is."""
    if isinstance(result, list):
        return [record_rows(r) for r in result]
    if dataclasses.is_dataclass(result) and not isinstance(result, type):
        return {f.name: getattr(result, f.name) for f in dataclasses.fields(result)}
    return result


def replace(settings, changes: dict, option: str):
    """``dataclasses.replace`` whose SettingsError names a CLI option: the one the check
    itself named, else ``option``."""
    try:
        return dataclasses.replace(settings, **changes)
    except SettingsError as exc:
        raise SettingsError(str(exc), exc.option or option) from None

