"""The thesis bands of tests/thesis_bands.py (``BANDS``), derived from a reference run.

Rule (the one tests/thesis_bands.py states): draw runs shaped like the quick reproduction
from the reference's trials (Table 4.2, the repeatability and the timing: the quick count
of trials per row without replacement, 2000 draws; Table 4.1, a series: every block of
the quick count of consecutive measurements, a start every 10) and band each statistic at
the draws' mean +- Z = 4 standard deviations, rounded outwards to 0.01.  The third number
is the statistic of the reference's first trials: what the quick run gives.  Prints the
dict to paste into tests/thesis_bands.py after a reference run on a new plant, so the bands
come from the code's numbers rather than from an edit.

    .venv/bin/python scripts/thesis_bands.py [RESULTS]   (default results/)
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from p5cli.reproduce import quick_counts  # noqa: E402
from thesis_bands import read_trials, statistics  # noqa: E402

Z, DRAWS, STEP = 4.0, 2000, 10


def draws(trials: dict[str, pd.DataFrame]) -> tuple[pd.DataFrame, dict[str, float]]:
    """The statistics of every drawn quick-shaped run (a line each) and of the quick run itself."""
    q = quick_counts()
    n_of = {"intercept-linear": q["intercept-linear"]["trials"], "intercept-circular": q["intercept-circular"]["trials"],
            "repeatability": q["repeatability"]["trials"], "timing": q["timing"]["runs"],
            "static-imaging": q["static-imaging"]["measurements"]}
    keys = {"intercept-linear": ("trial", "row"), "intercept-circular": ("trial", "row"),
            "repeatability": ("trial", None), "timing": ("run", None), "static-imaging": ("measurement", "row")}
    rng = np.random.default_rng(0)
    lines, quick = [], {}
    for name, t in trials.items():
        n, (key, by) = n_of[name], keys[name]
        quick |= statistics({name: t[t[key] < n]})  # trial indices count from 0 in every row
        if name == "static-imaging":
            top = int(t[key].max()) + 1
            subsets = [t[(t[key] >= s) & (t[key] < s + n)] for s in range(0, top - n + 1, STEP)]
        else:
            groups = [g for _, g in t.groupby(by, sort=False)] if by else [t]
            subsets = [pd.concat([g.iloc[rng.choice(len(g), size=min(n, len(g)), replace=False)] for g in groups])
                       for _ in range(DRAWS)]
        per = pd.DataFrame([statistics({name: s}) for s in subsets])
        lines.append(per)
    return pd.concat(lines, axis=1), quick


def bands(results: Path) -> dict[str, tuple[float, float, float]]:
    per, quick = draws(read_trials(results))
    out = {}
    for name in per.columns:
        m, s = per[name].mean(), per[name].std(ddof=1)
        out[name] = (max(0.0, math.floor((m - Z * s) * 100) / 100), math.ceil((m + Z * s) * 100) / 100,
                     round(quick[name], 4))
    return out


def main() -> None:
    results = Path(sys.argv[1]) if len(sys.argv) > 1 else ROOT / "results"
    print("BANDS: dict[str, tuple[float, float, float]] = {")
    for name, (lo, hi, v) in bands(results).items():
        print(f"    {name!r}: ({lo:.2f}, {hi:.2f}, {v}),")
    print("}")


if __name__ == "__main__":
    main()
