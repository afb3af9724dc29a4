"""``p5 sweep SPEC.toml``: the Table 4.2 trial over a grid of settings.

A spec names the experiment (``intercept``), its motions, trials per row and seed, and a
``[grid]`` table whose keys are ``horizon``, ``estimator``, ``latency``, ``images``,
``interval`` or any plant key as ``plant.SECTION.KEY``, each with a list of values (a
cell with the thesis's estimator and images other than 3 is refused).  Every combination is a cell with
its own folder ``cell-NNN``: every cell's settings are checked by the trial's own
settings class (``LookSettings``) before any runs; the cell's plant is calibrated there first (a grid over the
camera or geometry changes the map), then the trials run and write the output contract.
``sweep.csv`` combines every cell's summary rows with the cell's settings as columns;
``cells.csv`` lists the cells.  Cells run one after another, each cell's trials in
parallel (``--workers``, ``--scheduler``); ``--resume`` keeps finished cells.
"""

from __future__ import annotations

import dataclasses
import itertools
from pathlib import Path


from .config import SpecError, read_toml
from .lazy import lazy_module
from .plant.spec import load_spec
from .protocols.intercept import LINEAR, MOTIONS, LookSettings, check_in_view
from .settings import SettingsError

pd = lazy_module("pandas", __name__, "pd")

#: grid keys of the trial's settings -> LookSettings fields (the plant's are plant.SECTION.KEY)
GRID_KEYS = {"horizon": "horizons_s", "estimator": "estimator", "latency": "latency_s", "images": "images",
             "interval": "interval_s"}


def cell_settings(base: LookSettings, cell: dict, motions) -> LookSettings:
    """The cell's trial settings: ``base`` with the cell's values (checked by LookSettings)."""
    changes = {"motions": tuple(motions)}
    for key, value in cell.items():
        if key in GRID_KEYS:
            changes[GRID_KEYS[key]] = (float(value),) if key == "horizon" else value
    changes = {k: v for k, v in changes.items() if not (k == "latency_s" and v == "thesis")}
    return dataclasses.replace(base, **changes)


def load_sweep(path: str | Path) -> dict:
    """Read and check a sweep spec; SpecError names what is wrong and what is allowed."""
    path = Path(path)
    data = read_toml(path, "sweep")
    known = {"experiment", "motions", "trials", "seed", "grid"}
    extra = set(data) - known
    if extra:
        raise SpecError(f"{path}: unknown key(s) {', '.join(sorted(extra))}; allowed: {', '.join(sorted(known))}")
    if data.get("experiment", "intercept") != "intercept":
        raise SpecError(f"{path}: experiment must be 'intercept' (the only sweepable one), not {data['experiment']!r}")
    motions = data.get("motions", ["linear-x"])
    if not isinstance(motions, list) or not motions or any(m not in MOTIONS for m in motions):
        raise SpecError(f"{path}: motions must be a list of {', '.join(MOTIONS)}")
    trials = data.get("trials", 100)
    if not isinstance(trials, int) or isinstance(trials, bool) or trials < 1:
        raise SpecError(f"{path}: trials must be a whole number >= 1")
    seed = data.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise SpecError(f"{path}: seed must be a whole number >= 0")
    grid = data.get("grid", {})
    if not isinstance(grid, dict) or not grid:
        raise SpecError(f"{path}: [grid] must give at least one key with a list of values")
    base = load_spec()
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise SpecError(f"{path}: grid key {key!r} must have a non-empty list of values")
        if key.startswith("plant."):
            parts = key.split(".")
            if len(parts) != 3:
                raise SpecError(f"{path}: grid key {key!r} must be plant.SECTION.KEY")
            base.with_overrides({parts[1]: {parts[2]: values[0]}})  # raises SpecError naming an unknown key
        elif key not in GRID_KEYS:
            raise SpecError(f"{path}: unknown grid key {key!r}; use {', '.join(GRID_KEYS)} or plant.SECTION.KEY")
    sweep = {"motions": motions, "trials": trials, "seed": seed, "grid": grid, "source": str(path)}
    look = dataclasses.replace(LINEAR.default_settings(), trials=trials)
    for cell in cells(sweep):
        try:
            cell_settings(look, cell, motions)
        except (SettingsError, TypeError) as exc:
            raise SpecError(f"{path}: cell {cell}: {exc}") from None
    return sweep


def cells(sweep: dict) -> list[dict]:
    """Every combination of the grid, in the spec's key order."""
    keys = list(sweep["grid"])
    return [dict(zip(keys, combo)) for combo in itertools.product(*(sweep["grid"][k] for k in keys))]


def _cell_spec(base, cell: dict):
    """The cell's plant: the base with the cell's plant.SECTION.KEY values."""
    overrides: dict[str, dict] = {}
    for key, value in cell.items():
        if key.startswith("plant."):
            _, section, name = key.split(".")
            overrides.setdefault(section, {})[name] = value
    return base.with_overrides(overrides) if overrides else base


def run_sweep(sweep: dict, out: Path, run=None, progress=None, on_cell=None, faults: dict | None = None) -> pd.DataFrame:
    """Run every cell into ``out/cell-NNN``; write cells.csv and sweep.csv; return sweep.csv's frame."""
    from .calibration import ensure_calibration
    from .experiment import Context
    from .output import write_csv
    from .runner import RunOptions, is_complete, run_experiment

    run = run or RunOptions()
    base = load_spec()
    look = dataclasses.replace(LINEAR.default_settings(), trials=sweep["trials"])
    grid_cells = cells(sweep)
    specs = [_cell_spec(base, cell) for cell in grid_cells]
    settings = [cell_settings(look, cell, sweep["motions"]) for cell in grid_cells]
    # every cell checked before any runs: a bad cell stops the sweep before it starts
    for spec, s in zip(specs, settings):
        check_in_view(spec, s, s.motions)
    write_csv(out / "cells.csv", pd.DataFrame([{"cell": f"cell-{i:03d}", **c} for i, c in enumerate(grid_cells)]))
    frames = []
    for i, (cell, spec, s) in enumerate(zip(grid_cells, specs, settings)):
        d = out / f"cell-{i:03d}"
        d.mkdir(parents=True, exist_ok=True)
        if not (run.resume and is_complete(d)):
            cal = ensure_calibration(d / "calibration", spec, sweep["seed"], run.resume)  # a setup step: run clean
            ctx = Context(spec.with_faults(faults or {}), sweep["seed"], s, cal)
            run_experiment(LINEAR, d, ctx, dataclasses.replace(run, progress=progress(f"cell-{i:03d}")
                                                               if progress else None), label="sweep-cell")
        summary = pd.read_csv(d / "summary.csv")
        frames.append(summary.assign(cell=f"cell-{i:03d}", **{k: v for k, v in cell.items()}))
        if on_cell:
            on_cell(i, len(grid_cells), cell)
    combined = pd.concat(frames, ignore_index=True)
    lead = ["cell", *grid_cells[0].keys()]
    combined = combined[lead + [c for c in combined.columns if c not in lead]]
    write_csv(out / "sweep.csv", combined)
    return combined
