"""A study's design point: its plant and settings from the factors' values, its runs of
the thesis's experiments, and its statistics (what ``p5 sensitivity`` and ``p5 identify``
share).

A factor is an open number with its span: ``plant.SECTION.KEY`` (a vector key: every
element), ``plant.SECTION.KEY[i]`` or ``plant.SECTION.KEY[i:j]`` (those elements), or
``settings.FILE.KEY`` (an experiment settings file's key, e.g. settings.intercept.change_px),
its span inside the admissible range its file gives.  A point is the base plant with the
factors' values written in (``point_setup``); it is calibrated and runs experiments at a
study's reduced counts into a folder of its own (``run_plant_point``), and its statistics
are read back from those files (``point_statistics``).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

from .config import SpecError, read_toml
from .lazy import lazy_module
from .names import Address, Statistic
from .plant.spec import load_spec, reference_plant
from .protocols import EXPERIMENTS
from .protocols.intercept import LINEAR, largest_change_px
from .settings import settings_path

pd = lazy_module("pandas", __name__, "pd")

#: The experiments a point runs, in the registry's order (timing reads the interception
#: trials): every ``studied`` one.
POINT_EXPERIMENTS = tuple(name for name, exp in EXPERIMENTS.items() if exp.studied)
#: A factor: plant.SECTION.KEY (a vector key: every element), plant.SECTION.KEY[i] or
#: plant.SECTION.KEY[i:j] (those elements), or settings.FILE.KEY (an experiment settings
#: file's key, e.g. settings.intercept.change_px).
#: plant.toml sections of experiment conditions (the targets' motions), not plant unknowns:
#: no admissible range (a sweep may set any value); a factor's span there is the file's own.
CONDITIONS = ("targets",)


@dataclass(frozen=True)
class Factor:
    """One open parameter and the range the design spans (inside its admissible range)."""

    name: str
    lower: float
    upper: float
    integer: bool = False

    def value(self, x: float):
        return int(round(x)) if self.integer else float(x)

    @property
    def address(self) -> Address:
        """Where the parameter lives (plant.toml or a settings file)."""
        return Address.parse(self.name)


def _admissible(name: str, source: str) -> tuple[list | None, bool]:
    """(the admissible [lower, upper] of factor ``name`` (None for an experiment condition,
    ``CONDITIONS``), whether its key holds whole numbers)."""
    try:
        a = Address.parse(name)
    except ValueError as exc:
        raise SpecError(f"{source}: factor {exc}") from None
    if a.in_plant:
        sec, key = a.section, a.key
        plant = reference_plant()
        if sec not in plant or key not in plant[sec]:
            raise SpecError(f"{source}: factor {name!r}: plant.toml has no [{sec}] {key}")
        rng = plant.get("ranges", {}).get(key)
        value = plant[sec][key]
        if a.start is not None:
            if not isinstance(value, list):
                raise SpecError(f"{source}: factor {name!r}: [{sec}] {key} is not a list")
            i, j = a.start, a.stop
            if not 0 <= i < j <= len(value):
                raise SpecError(f"{source}: factor {name!r}: [{sec}] {key} has {len(value)} elements")
        sample = value[0] if isinstance(value, list) else value
    else:
        fname, key = a.section, a.key
        path = settings_path(fname)
        if not path.exists():
            raise SpecError(f"{source}: factor {name!r}: no experiment settings file {fname}.toml")
        data = read_toml(path, "settings")
        if key not in data:
            raise SpecError(f"{source}: factor {name!r}: {fname}.toml has no key {key}")
        rng = data.get("ranges", {}).get(key)
        sample = data[key]
    if rng is None and a.in_plant and a.section in CONDITIONS:
        return None, isinstance(sample, int)
    if rng is None:
        raise SpecError(f"{source}: factor {name!r} has no admissible range in its file's [ranges]: "
                        "give it one (with its reason) before it can be searched")
    if isinstance(sample, bool) or not isinstance(sample, (int, float)):
        raise SpecError(f"{source}: factor {name!r} is not a number")
    return rng, isinstance(sample, int)


def parse_factor(name: str, bounds, src: str, what: str = "factor", conditions: bool = True) -> Factor:
    """A ``[factors]`` (or ``[parameters]``) entry NAME = [lower, upper], checked: a known key,
    lower < upper, inside its admissible range; an experiment condition (no range) only when
    ``conditions``."""
    rng, integer = _admissible(name, src)
    if rng is None and not conditions:
        raise SpecError(f"{src}: {what} {name!r} is an experiment condition, not an unknown: it is not fitted")
    if (not isinstance(bounds, list) or len(bounds) != 2
            or not all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in bounds)
            or not bounds[0] < bounds[1]):
        raise SpecError(f"{src}: {what} {name!r} must be [lower, upper] with lower < upper, not {bounds!r}")
    if rng is not None and (bounds[0] < rng[0] or bounds[1] > rng[1]):
        raise SpecError(f"{src}: {what} {name!r} spans {bounds}, outside its admissible range {rng}")
    return Factor(name, float(bounds[0]), float(bounds[1]), integer)


def point_setup(factors, x, base=None) -> tuple:
    """(the point's plant, {settings file: {key: value}}) for the values ``x`` of ``factors``
    (a sequence of Factor) around plant ``base`` (default: the identified plant)."""
    base = load_spec() if base is None else base
    plant = base.as_dict()
    overrides: dict = {}
    settings: dict = {}
    for f, v in zip(factors, x):
        a = f.address
        value = f.value(v)
        if a.in_plant:
            sec, key = a.section, a.key
            current = plant[sec][key]
            if isinstance(current, list):
                i, j = a.span(len(current))
                current = list(overrides.get(sec, {}).get(key, current))
                current[i:j] = [value] * (j - i)
                value = current
            overrides.setdefault(sec, {})[key] = value
        else:
            settings.setdefault(a.section, {})[a.key] = value
    spec = base.with_overrides(overrides)
    return spec, _shaped(spec, settings)


def _shaped(spec, settings: dict) -> dict:
    """The point's settings with the listing's change threshold clipped to one below the
    point's own line displacement (``largest_change_px``): a design spans [1, 9], the top
    only where the line is fast enough, so no point the ranges admit is refused."""
    change = settings.get("intercept", {}).get("change_px")
    if change is None:
        return settings
    top = largest_change_px(spec, LINEAR.default_settings(spec=spec))
    return {**settings, "intercept": {**settings["intercept"], "change_px": min(int(change), top)}}


def point_settings(exp, counts: dict, changes: dict, spec=None):
    """An experiment's settings at a point: the defaults (with those plant ``spec`` fixes),
    the point's ``counts`` (a [counts] table), its factors' ``changes``."""
    s = exp.study_settings(exp.default_settings(spec=spec), counts)
    return dataclasses.replace(s, **changes.get(exp.settings_name, {}))


def point_statistics(folder: Path, experiments=POINT_EXPERIMENTS, static_rows: str = "average",
                     events: bool = False) -> pd.Series:
    """Every compared statistic of a point's runs of ``experiments``: "experiment | row |
    quantity" -> simulated value.  Table 4.1's means are left out (they are where the disk
    was put; its scatter is the statistic), and of its sigmas only the average's unless
    ``static_rows="all"`` (every run's too); wall-clock times too (they measure the machine).
    ``events``: also each summary row's ``EVENT_COLUMNS`` (Table 4.1's of its average alone
    unless ``static_rows="all"``), which the thesis does not report but a fit may bound."""
    out = {}
    for name in experiments:
        comp = pd.read_csv(Path(folder) / name / "comparison.csv")
        for r in EXPERIMENTS[name].study_statistics(comp, every_row=static_rows == "all").itertuples():
            out[str(Statistic(r.experiment, r.row, r.quantity))] = r.simulated
        if events:
            out.update(_event_statistics(Path(folder) / name, name, static_rows == "all"))
    return pd.Series(out, dtype=float)


def _event_statistics(folder: Path, name: str, every_row: bool) -> dict[str, float]:
    """The shares of ``EVENT_COLUMNS`` in experiment ``name``'s summary.csv, per row (of a
    Table 4.1 summary the thesis's method's rows, its average's alone unless ``every_row``)."""
    summary = pd.read_csv(folder / "summary.csv")
    if "method" in summary:
        summary = summary[summary.method == "crosshairs"]
    table_41 = EXPERIMENTS[name].table == "4.1"
    out = {}
    for col in EVENT_COLUMNS:
        if col in summary and "row" in summary:
            for row, v in zip(summary.row, summary[col]):
                if pd.notna(v) and (every_row or not table_41 or row == "average"):
                    out[str(Statistic(name, row, col))] = float(v)
    return out


#: The summaries' shares of looks (of still-disk bursts, of Table 4.2's trials) a point's
#: statistics carry beside the thesis's: the INTEGER centres' non-zero second differences per
#: axis and the listing's catch-up branch.
EVENT_COLUMNS = ("events_x", "events_y", "catch_up")


def run_plant_point(factors, x, counts: dict, experiments: dict, seed: int, folder: Path, run,
                    base=None) -> Path:
    """One plant (``factors`` at ``x`` around ``base``) calibrated, then ``experiments``
    ({name: settings changes beyond the point's counts}) at ``counts`` with ``seed``, into
    ``folder`` (its statistics: ``point_statistics``).  On resume a finished experiment is
    kept when the same plant made it."""
    from .calibration import ensure_calibration
    from .experiment import Context
    from .runner import is_complete, made_by, run_experiment

    spec, changes = point_setup(factors, x, base)
    folder.mkdir(parents=True, exist_ok=True)
    cal = ensure_calibration(folder / "calibration", spec, seed, run.resume)
    for name, extra in experiments.items():
        exp = EXPERIMENTS[name]
        d = folder / name
        d.mkdir(exist_ok=True)
        if run.resume and is_complete(d) and made_by(d, spec):
            continue
        settings = dataclasses.replace(point_settings(exp, counts, changes, spec), **extra)
        ctx = Context(spec, seed, settings, cal if exp.calibration else None,
                      {i.experiment: folder / i.experiment for i in exp.inputs})
        run_experiment(exp, d, ctx, dataclasses.replace(run, progress=None), plots=False)
    return folder


def points_wall_s(folder: Path) -> float:
    """The wall seconds a point took: its calibration's and its experiments' (their manifests)."""
    from .output import read_manifest

    return float(sum(read_manifest(Path(folder) / name)["wall_seconds"] for name in ("calibration", *POINT_EXPERIMENTS)))
