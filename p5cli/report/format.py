"""REPORT.md's tables: cells, pivots of a comparison, a frame as Markdown, and the marks
for what was fitted.  Pure formatting of a run's files (the bottom of the presentation)."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..names import Statistic
from ..output import read_manifest


def fmt(v) -> str:
    """A table cell: 4 significant digits, empty for NaN."""
    return "" if pd.isna(v) else f"{v:.4g}"


#: How REPORT.md and the README mark a training statistic of the identification.
FIT_MARK = "*fit*"


FIT_LEGEND = (f"{FIT_MARK}: a training statistic of the identification (the plant was fitted to it); every "
              "other cell is a prediction.\n")


def pivot(comp: pd.DataFrame, fitted: frozenset = frozenset()) -> str:
    """Rows x quantities, each cell 'simulated / thesis (ratio)'; a cell whose statistic
    is in ``fitted`` (``fitted_statistics``) carries ``FIT_MARK``, and the
    table a legend saying what it means."""
    if comp.empty:
        return "_No thesis numbers to compare._\n"
    qs = list(dict.fromkeys(comp.quantity))
    lines = ["| row | " + " | ".join(qs) + " |", "|---|" + "---|" * len(qs)]
    marked = False
    for row, g in comp.groupby("row", sort=False):
        g = g.set_index("quantity")
        cells = []
        for q in qs:
            if q not in g.index:
                cells.append("")
                continue
            fit = "experiment" in g.columns and Statistic(g.at[q, "experiment"], row, q) in fitted
            marked |= fit
            cells.append(f"{fmt(g.at[q, 'simulated'])} / {fmt(g.at[q, 'thesis'])} ({fmt(g.at[q, 'ratio'])})"
                         + (f" {FIT_MARK}" if fit else ""))
        lines.append(f"| {row} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n" + ("\n" + FIT_LEGEND if marked else "")


def table(df: pd.DataFrame, drop=("seed",)) -> str:
    """A frame as a Markdown table, without the columns in ``drop``."""
    keep = [c for c in df.columns if c not in drop]
    return ("| " + " | ".join(keep) + " |\n|" + "---|" * len(keep) + "\n" + "\n".join(
        "| " + " | ".join(fmt(v) if isinstance(v, float) else str(v) for v in r) + " |"
        for r in df[keep].itertuples(index=False)) + "\n")


def counts_line(folder: Path) -> str:
    man = read_manifest(folder)
    counts = ", ".join(f"{k} {v}" for k, v in man["counts_by_status"].items())
    return f"\nTrials by status: {counts}. Sim {man['sim_seconds']:.0f} s, wall {man['wall_seconds']:.0f} s.\n"
