"""Compare two results folders trial by trial: every CSV of each experiment and study
(trials.csv first), equal but for the wall-clock columns, or the columns that differ.

    python scripts/compare_results.py OLD NEW

``OLD`` and ``NEW`` are folders like results/ (e.g. a `git worktree` of the committed
reference and a fresh `make reproduce`).  Prints one line per CSV: ``same``, ``same but
wall-clock columns``, or the columns that differ with how many rows, each with the columns
NEW adds (compared on OLD's columns); exits 1 when any trials.csv differs beyond the wall
clock or lost a column or a row.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

#: Columns that measure the machine, not the plant (wall seconds of a calculation).
WALL_CLOCK = {"calc_wall_s", "calculation_time_s"}


def compare(old: Path, new: Path) -> tuple[list[str], bool]:
    """The lines to print and whether every trials.csv matched."""
    lines, ok = [], True
    for f in sorted(p.relative_to(old) for p in old.rglob("*.csv")):
        g = new / f
        if not g.exists():
            lines.append(f"{f}: missing in {new}")
            ok = ok and f.name != "trials.csv"
            continue
        a, b = pd.read_csv(old / f), pd.read_csv(g)
        added = [c for c in b.columns if c not in a.columns]
        if len(a) != len(b) or any(c not in b.columns for c in a.columns):
            lines.append(f"{f}: shape differs ({a.shape} vs {b.shape})")
            ok = ok and f.name != "trials.csv"
            continue
        b = b[list(a.columns)]
        plus = f" (and adds {', '.join(added)})" if added else ""
        differ = [c for c in a.columns if not a[c].equals(b[c])]
        beyond = [c for c in differ if c not in WALL_CLOCK]
        if not differ:
            lines.append(f"{f}: same{plus}")
        elif not beyond:
            lines.append(f"{f}: same but wall-clock columns ({', '.join(differ)}){plus}")
        else:
            rows = int((a[beyond].ne(b[beyond]) & ~(a[beyond].isna() & b[beyond].isna())).any(axis=1).sum())
            lines.append(f"{f}: differs in {', '.join(beyond)} ({rows} of {len(a)} rows){plus}")
            ok = ok and f.name != "trials.csv"
    return lines, ok


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: python scripts/compare_results.py OLD NEW", file=sys.stderr)
        return 2
    lines, ok = compare(Path(argv[0]), Path(argv[1]))
    print("\n".join(lines))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
