"""The output contract every experiment writes into its folder, written atomically:

- ``trials.csv``: one row per trial or measurement, with seed and status columns;
- ``summary.csv``: the thesis's table for that experiment, with a ``row`` column of the
  thesis's row names and one column per quantity with the thesis's quantity names;
- ``comparison.csv``: ``experiment,row,quantity,simulated,thesis,ratio``, each simulated
  number beside the thesis's (``p5cli/data/thesis_tables.csv``);
- ``manifest.json``: version, git commit, code digest and time made (``p5cli.provenance``), seed, settings, the full plant, counts by
  status, sim and wall seconds;
- PNG plots, with the numbers behind each in a CSV.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from .lazy import lazy_module
from .provenance import provenance

pd = lazy_module("pandas", __name__, "pd")

_UMASK = os.umask(0)
os.umask(_UMASK)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temp file in the same folder and a rename, so a
    reader (or a crash) never sees half a file."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp makes 0600; results are ordinary files
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def read_manifest(folder: str | Path) -> dict:
    """A finished experiment folder's manifest.json."""
    return json.loads((Path(folder) / "manifest.json").read_text())


def write_json_atomic(path: str | Path, data: Any) -> None:
    write_text_atomic(path, json.dumps(data, indent=2, sort_keys=False) + "\n")


def manifest(experiment: str, seed: int, spec: dict, counts: dict, sim_s: float, wall_s: float,
             **extra) -> dict:
    """The manifest.json every experiment writes."""
    return {
        "experiment": experiment,
        **provenance(),
        "seed": seed,
        "counts_by_status": counts,
        "sim_seconds": round(sim_s, 6),
        "wall_seconds": round(wall_s, 3),
        **extra,
        "spec": spec,
    }


COMPARISON_COLUMNS = ["experiment", "row", "quantity", "simulated", "thesis", "ratio"]


def write_csv(path: Path, df: pd.DataFrame) -> None:
    """A CSV written atomically, floats with 10 significant digits."""
    write_text_atomic(path, df.to_csv(index=False, float_format="%.10g", lineterminator="\n"))


def comparison(experiment: str, table: str, summary: pd.DataFrame) -> pd.DataFrame:
    """One line per (row, quantity) the thesis's ``table`` tabulates for the rows this run
    has, simulated beside thesis.

    A thesis quantity with no simulated counterpart gets an empty ``simulated``; simulated
    numbers the thesis does not give are left out (they stay in ``summary.csv``); rows the
    run did not make (a run of some horizons only) are left out.
    """
    from .reference import thesis_tables

    if "row" not in summary.columns or table == "none":
        return pd.DataFrame([], columns=COMPARISON_COLUMNS)
    ref = thesis_tables()
    sim = summary.set_index("row")
    ref = ref[(ref.table == table) & ref.row.isin(sim.index)]
    # the interception's summaries (those with a median |error|) carry BESIDE's columns
    beside = [c for c in BESIDE if any(f"{c}_{a}" in sim.columns for a in "xy")] if "median_err_x" in sim.columns else []
    lines = []
    for r in ref.itertuples():
        val = float(sim.at[r.row, r.quantity]) if (r.row in sim.index and r.quantity in sim.columns) else np.nan
        line = {"experiment": experiment, "row": r.row, "quantity": r.quantity, "simulated": val,
                "thesis": float(r.value), "ratio": val / r.value if r.value else np.nan}
        axis = r.quantity[-1] if r.quantity.startswith("mean_err_") else ""
        for c in beside:  # a mean |error|'s line also carries the same axis's median and event fraction
            line[BESIDE[c]] = float(sim.at[r.row, f"{c}_{axis}"]) if axis and f"{c}_{axis}" in sim.columns else np.nan
        lines.append(line)
    return pd.DataFrame(lines, columns=COMPARISON_COLUMNS + [BESIDE[c] for c in beside])


#: Summary columns (NAME_x, NAME_y) a comparison carries beside each axis's mean |error|:
#: summary name -> comparison column (the interception's; other experiments have none).
BESIDE = {"median_err": "median_simulated", "events": "event_fraction"}


def status_counts(trials: pd.DataFrame) -> dict[str, int]:
    """Trials (or measurements) by status, for the manifest."""
    return {str(k): int(v) for k, v in trials["status"].value_counts().sort_index().items()}
