"""The thesis's own numbers (``p5cli/data/thesis_tables.csv``), for comparison only.

Copied unchanged from the project's shared reference file; columns
``table,row,quantity,value,unit,note``, with row and quantity names as every
``comparison.csv`` uses them (e.g. table ``4.2``, row ``linear y T=5``, quantity
``mean_err_y``).  Simulated results never read from here.
"""

from __future__ import annotations

from importlib import resources

from .lazy import lazy_module

pd = lazy_module("pandas", __name__, "pd")


#: How this project reads a scanned number the scan cannot have right: (table, row,
#: quantity) -> (the value used, why).  thesis_tables.csv keeps the number as scanned.
READINGS = {
    ("repeatability", "100 trials", "std_r"): (
        3.5, "the scan's 35 read as 3.5, a lost decimal point: 35 cannot be the spread of r = sqrt(x^2 + y^2) with "
             "sigma_x 1.98 and sigma_y 6.12 (at most 6.4 px); 3.5 is that spread for a mean error about 30 degrees "
             "from x, sqrt(cos^2 30 x 1.98^2 + sin^2 30 x 6.12^2) = 3.5"),
}


def thesis_tables() -> pd.DataFrame:
    """All of the thesis's tabulated numbers as a DataFrame (``table`` as a string), each
    scanned number as this project reads it (``READINGS``; its note says so)."""
    with resources.files("p5cli.data").joinpath("thesis_tables.csv").open() as fh:
        df = pd.read_csv(fh, dtype={"table": str})
    for (table, row, quantity), (value, why) in READINGS.items():
        hit = (df.table == table) & (df.row == row) & (df.quantity == quantity)
        df.loc[hit, "value"] = value
        df.loc[hit, "note"] = why
    return df


def thesis_value(table: str, row: str, quantity: str) -> float:
    """One number, e.g. ``thesis_value("4.1", "average", "std_x")``; KeyError if absent."""
    df = thesis_tables()
    hit = df[(df.table == table) & (df.row == row) & (df.quantity == quantity)]
    if hit.empty:
        raise KeyError(f"no thesis value for table {table}, row {row!r}, quantity {quantity!r}")
    return float(hit.value.iloc[0])
