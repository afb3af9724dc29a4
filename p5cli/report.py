"""The output contract of DESIGN.md: trials.csv, summary.csv, comparison.csv, manifest.json.

``summary`` frames have a ``row`` column with the thesis's row names and one column per
quantity with the thesis's quantity names, so ``comparison.csv`` can set each simulated
number beside the thesis's (``p5cli/data/thesis_tables.csv``) with their ratio.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from .output import write_json_atomic, write_text_atomic
from .reference import thesis_tables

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
    ref = thesis_tables()
    sim = summary.set_index("row")
    ref = ref[(ref.table == table) & ref.row.isin(sim.index)]
    lines = []
    for r in ref.itertuples():
        val = float(sim.at[r.row, r.quantity]) if (r.row in sim.index and r.quantity in sim.columns) else np.nan
        lines.append({"experiment": experiment, "row": r.row, "quantity": r.quantity, "simulated": val,
                      "thesis": float(r.value), "ratio": val / r.value if r.value else np.nan})
    return pd.DataFrame(lines, columns=COMPARISON_COLUMNS)


def write_results(out: Path, experiment: str, table: str, trials: pd.DataFrame, summary: pd.DataFrame,
                  manifest: dict) -> pd.DataFrame:
    """Write the four files of the contract into ``out``; return the comparison frame."""
    write_csv(out / "trials.csv", trials)
    write_csv(out / "summary.csv", summary)
    comp = comparison(experiment, table, summary)
    write_csv(out / "comparison.csv", comp)
    write_json_atomic(out / "manifest.json", manifest)
    return comp


def status_counts(trials: pd.DataFrame) -> dict[str, int]:
    """Trials (or measurements) by status, for the manifest."""
    return {str(k): int(v) for k, v in trials["status"].value_counts().sort_index().items()}
