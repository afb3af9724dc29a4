"""Count what a run under injected faults did with its trials (the reliability figure).

    .venv/bin/python scripts/fault_census.py FAULTED_RESULTS [--against CLEAN_RESULTS]

For every experiment folder under FAULTED_RESULTS: rows of trials.csv, counts by status,
rows whose identity (trial, row, target, measurement, method, ...) appears twice, and
whether the manifest's counts add up to the rows.  With --against (the same command
without --faults) every experiment must hold the same trial identities: none lost, none
added.  Exit code 1 if anything is lost, duplicated or miscounted.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

#: Columns that name a trial or measurement (whichever an experiment has).
IDENTITY = ("experiment", "row", "trial", "target", "measurement", "method", "position", "run", "shape", "surface",
            "step", "x_cm", "estimator", "motion", "axis", "horizon", "images")
#: Experiments whose trials.csv has one row per frame of a run: the run is the trial.
PER_RUN = {"servo": ("target",)}


def identity(t: pd.DataFrame, name: str) -> list[str]:
    return list(PER_RUN[name]) if name in PER_RUN else [c for c in IDENTITY if c in t.columns]


def census(root: Path) -> dict[str, dict]:
    out = {}
    for trials in sorted(root.glob("*/trials.csv")):
        d = trials.parent
        t = pd.read_csv(trials)
        man = json.loads((d / "manifest.json").read_text())
        ids = identity(t, d.name)
        counts = t.status.value_counts().to_dict()
        out[d.name] = {"rows": len(t), "ids": ids, "duplicates": int(t.duplicated(ids).sum()) if ids and d.name not in PER_RUN else 0,
                       "by_status": counts,
                       # static imaging's manifest counts the cross-hairs rows, the servo's its runs
                       "manifest_ok": d.name in ("static-imaging", "servo")
                       or sum(man["counts_by_status"].values()) == len(t),
                       "keys": set(map(tuple, t[ids].astype(str).values)) if ids else set()}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("faulted", type=Path)
    ap.add_argument("--against", type=Path, default=None)
    a = ap.parse_args(argv)
    faulted = census(a.faulted)
    clean = census(a.against) if a.against else None
    bad = 0
    total = touched = 0
    kinds: dict[str, int] = {}
    print(f"{'experiment':<20} {'rows':>6} {'ok':>6} {'fault':>6} {'other':>6} {'dup':>4} {'lost':>5} {'added':>5}")
    for name, c in faulted.items():
        st = c["by_status"]
        n_fault = sum(v for k, v in st.items() if str(k).startswith("fault:"))
        for k, v in st.items():
            if str(k).startswith("fault:"):
                kinds[k] = kinds.get(k, 0) + v
        lost = added = 0
        if clean is not None and name in clean:
            lost = len(clean[name]["keys"] - c["keys"])
            added = len(c["keys"] - clean[name]["keys"])
        bad += c["duplicates"] + lost + added + (not c["manifest_ok"])
        total += len(c["keys"])
        touched += n_fault
        print(f"{name:<20} {c['rows']:>6} {st.get('ok', 0):>6} {n_fault:>6} {c['rows'] - st.get('ok', 0) - n_fault:>6} "
              f"{c['duplicates']:>4} {lost:>5} {added:>5}")
    print(f"\n{total} trials or measurements, {touched} rows touched by faults: " + ", ".join(f"{k} {v}" for k, v in sorted(kinds.items())))
    print("lost, duplicated or miscounted: " + str(bad))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
