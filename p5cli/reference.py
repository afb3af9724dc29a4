"""The thesis's own numbers (``p5cli/data/thesis_tables.csv``), for comparison only.

Copied unchanged from the project's shared reference file; columns
``table,row,quantity,value,unit,note``, with row and quantity names as every
``comparison.csv`` uses them (e.g. table ``4.2``, row ``linear y T=5``, quantity
``mean_err_y``).  Simulated results never read from here.
"""

from __future__ import annotations

from importlib import resources

import pandas as pd


def thesis_tables() -> pd.DataFrame:
    """All of the thesis's tabulated numbers as a DataFrame (``table`` as a string)."""
    with resources.files("p5cli.data").joinpath("thesis_tables.csv").open() as fh:
        return pd.read_csv(fh, dtype={"table": str})


def thesis_value(table: str, row: str, quantity: str) -> float:
    """One number, e.g. ``thesis_value("4.1", "average", "std_x")``; KeyError if absent."""
    df = thesis_tables()
    hit = df[(df.table == table) & (df.row == row) & (df.quantity == quantity)]
    if hit.empty:
        raise KeyError(f"no thesis value for table {table}, row {row!r}, quantity {quantity!r}")
    return float(hit.value.iloc[0])
