"""REPORT.md's tables: cells, pivots of a comparison, a frame as Markdown, and the marks
for what was fitted.  Pure formatting of a run's files (the bottom of the presentation)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..lazy import lazy_module
from ..names import Statistic
from ..output import read_manifest

pd = lazy_module("pandas", __name__, "pd")


def fmt(v) -> str:
    """A table cell: 4 significant digits, empty for NaN."""
    return "" if pd.isna(v) else f"{v:.4g}"


def num(v: float) -> str:
    """A number in running text: 2 significant digits, a whole number below 10 with its
    tenth ("1.0 times", never "1 times"; zero as "0"), large ones in plain digits (12000, not 1.2e+04)."""
    if not np.isfinite(v):
        return "n/a"
    if v == 0:
        return "0"
    text = f"{v:.2g}"
    if "e" in text:
        return f"{float(text):.0f}" if abs(v) >= 1 else text
    return f"{v:.1f}" if "." not in text and abs(v) < 10 else text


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
    sim = f"Sim {man['sim_seconds']:.0f} s, wall" if man["sim_seconds"] >= 0.5 else "Wall (no sim time)"
    return f"\nTrials by status: {counts}. {sim} {man['wall_seconds']:.0f} s.\n"


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v) if np.isfinite(v) else ("nan" if v != v else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"no TOML form for {type(v).__name__}")


def toml_text(data: dict, prefix: str = "") -> str:
    """``data`` (sections of keys, tables inside them) as TOML that reads back to it."""
    out = []
    for name, table in data.items():
        header = f"{prefix}{name}"
        plain = {k: v for k, v in table.items() if not isinstance(v, dict)}
        out.append(f"[{header}]\n" + "".join(f"{k} = {_toml_value(v)}\n" for k, v in plain.items()))
        nested = {k: v for k, v in table.items() if isinstance(v, dict)}
        if nested:
            out.append(toml_text(nested, header + "."))
    return "\n".join(out)
