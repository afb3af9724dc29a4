"""The held-out Table 4.2 bands of tests/test_tables.py, derived from a reference run.

Rule (the one test_tables.py states): for each held-out row and axis, the reference's
100-trial mean |error| over the thesis's, +- 3 standard errors of a 10-trial mean drawn
from those 100 trials, s sqrt(1/10 - 1/100) with s the row's standard deviation, rounded
outwards to 0.01 and floored at 0; the pooled groups sum the means and the thesis's
values and add the rows' standard errors in quadrature.  Prints the two dicts to paste
into the test after a reference run on a new plant, so the bands come from the code's
numbers rather than from an edit.

    python scripts/heldout_bands.py [RESULTS]   (default results/)
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from p5cli.reference import thesis_tables  # noqa: E402

#: The identification's training rows: not held out.
TRAINING = {"linear y T=5", "linear x T=5", "circular T=3"}
Z, QUICK = 3.0, 10


def group(row: str, quantity: str) -> str:
    if row.startswith("circular"):
        return "circular"
    return "linear active" if row.split()[1] == quantity[-1] else "linear inactive"


def bands(results: Path) -> tuple[dict, dict]:
    th = thesis_tables().query("table == '4.2'").set_index(["row", "quantity"]).value
    rows, pooled = {}, {}
    for name in ("intercept-linear", "intercept-circular"):
        t = pd.read_csv(results / name / "trials.csv")
        t = t[t.status == "ok"]
        for row, g in t.groupby("row", sort=False):
            if row in TRAINING:
                continue
            n = len(g)
            for a in ("x", "y"):
                e = g[f"err_{a}"].abs()
                key = (row, f"mean_err_{a}")
                se = e.std(ddof=1) * math.sqrt(max(1.0 / QUICK - 1.0 / n, 0.0))
                rows[key] = (e.mean() / th[key], Z * se / th[key])
                p = pooled.setdefault(group(*key), [0.0, 0.0, 0.0])
                p[0] += e.mean()
                p[1] += th[key]
                p[2] += se ** 2
    row_bands = {k: (max(0.0, math.floor((r - w) * 100) / 100), math.ceil((r + w) * 100) / 100, r)
                 for k, (r, w) in rows.items()}
    group_bands = {}
    for g, (s, t, v) in pooled.items():
        r, w = s / t, Z * math.sqrt(v) / t
        group_bands[g] = (max(0.0, math.floor((r - w) * 100) / 100), math.ceil((r + w) * 100) / 100, r)
    return row_bands, group_bands


def main() -> None:
    results = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "results"
    rb, gb = bands(results)
    print("HELDOUT_BANDS = {")
    for (row, q), (lo, hi, r) in rb.items():
        print(f"    ({row!r}, {q!r}): ({lo:.2f}, {hi:.2f}),  # {r:.2f}".replace("'", '"'))
    print("}")
    print("HELDOUT_GROUPS = {")
    for g, (lo, hi, r) in gb.items():
        print(f"    {g!r}: ({lo:.2f}, {hi:.2f}),  # {r:.2f}".replace("'", '"'))
    print("}")


if __name__ == "__main__":
    main()
