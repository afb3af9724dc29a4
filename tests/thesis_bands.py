"""CI's thesis checks: pooled statistics of a run's trials against the thesis, and the band
each must lie in on the quick reproduction (``p5 reproduce --quick``).

Each statistic is a ratio to the thesis's own number (a pooled one: the sum over a group
of rows of the simulated statistic over the sum of the thesis's), or a fraction where the
thesis gives none (the looks with an event).  The groups (thesis ch. IV, Table 4.2): on a
linear row the *active* axis is the one the disk moves along, the *inactive* the other;
the identification's training rows (``TRAINING_ROWS``, experiments/identify.toml) are
banded one by one and left out of the held-out groups.  An *event* is a look whose three
INTEGER centres have a non-zero second difference on either axis (the thesis's estimator
multiplies it by T/dT, so one pixel of flicker is tens of pixels of error); the
event-free looks are the rest, the looks the thesis mostly had.  Medians, event fractions
and the event-free statistics are robust to the events' heavy tail, so their bands are
narrow enough to catch a plant or a timing that is not the reference's (the tests in
tests/test_thesis_bands.py make such changes and assert a check fails).

Bands (``BANDS``): scripts/thesis_bands.py derives them from a reference run by one rule:
draw runs shaped like the quick run from the reference's trials (Table 4.2, the
repeatability and the timing: the quick count of trials per row without replacement, 2000
draws; Table 4.1, a series: every block of the quick count of consecutive measurements, a
start every 10), and band each statistic at the draws' mean +- Z = 4 of their standard
deviations, rounded outwards to 0.01.  A run on another plant or with a changed program
moves a statistic out; the bands hold the thesis's numbers as the reference reached them,
not the committed files, so regenerating results/ cannot widen them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from p5cli.reference import thesis_tables

#: The identification's training rows of Table 4.2 (experiments/identify.toml's training set).
TRAINING_ROWS = ("linear y T=5", "linear x T=5", "circular T=3")
#: The experiments whose trials the statistics read.
EXPERIMENTS = ("static-imaging", "repeatability", "timing", "intercept-linear", "intercept-circular")


def _thesis() -> pd.Series:
    return thesis_tables().set_index(["table", "row", "quantity"]).value


def read_trials(root: Path) -> dict[str, pd.DataFrame]:
    """The trials.csv of each experiment of ``EXPERIMENTS`` that ``root`` holds."""
    return {name: pd.read_csv(Path(root) / name / "trials.csv") for name in EXPERIMENTS
            if (Path(root) / name / "trials.csv").exists()}


def _events(t: pd.DataFrame) -> pd.Series:
    return (t.d2_x != 0) | (t.d2_y != 0)


def _role_axis(row: str, role: str) -> str:
    moving = row.split()[1]
    return moving if role == "active" else ("x" if moving == "y" else "y")


def linear_statistics(rows: dict[str, pd.DataFrame], th: pd.Series) -> dict[str, float]:
    """The linear rows' statistics from their ok trials, by row name."""
    out = {}
    held = [r for r in rows if r not in TRAINING_ROWS]
    for role in ("active", "inactive"):
        acc = {k: 0.0 for k in ("mean", "median", "std", "ef_mean", "ef_std", "th_mean", "th_std")}
        for row in held:
            g, a = rows[row], _role_axis(row, role)
            e = g[f"err_{a}"].abs()
            ef = e[~_events(g)]
            acc["mean"] += e.mean()
            acc["median"] += e.median()
            acc["std"] += e.std(ddof=1)
            acc["ef_mean"] += ef.mean()
            acc["ef_std"] += ef.std(ddof=1)
            acc["th_mean"] += th[("4.2", row, f"mean_err_{a}")]
            acc["th_std"] += th[("4.2", row, f"std_{a}")]
        def ratio(a, b):  # no held-out row with an ok trial: no statistic (NaN, which no band holds)
            return acc[a] / acc[b] if acc[b] else float("nan")

        out[f"4.2 linear {role}: mean |err| / thesis"] = ratio("mean", "th_mean")
        out[f"4.2 linear {role}: median |err| / thesis mean"] = ratio("median", "th_mean")
        out[f"4.2 linear {role}: std / thesis"] = ratio("std", "th_std")
        out[f"4.2 linear {role}, event-free looks: mean |err| / thesis"] = ratio("ef_mean", "th_mean")
        out[f"4.2 linear {role}, event-free looks: std / thesis"] = ratio("ef_std", "th_std")
    every = pd.concat(list(rows.values())) if rows else None
    out["4.2 linear: looks with an event (fraction)"] = float(_events(every).mean()) if rows else float("nan")
    for row in TRAINING_ROWS:
        if row in rows:
            for a in ("x", "y"):
                e = rows[row][f"err_{a}"].abs()
                out[f"training 4.2 {row}: mean_err_{a} / thesis"] = e.mean() / th[("4.2", row, f"mean_err_{a}")]
                out[f"training 4.2 {row}: std_{a} / thesis"] = e.std(ddof=1) / th[("4.2", row, f"std_{a}")]
    return out


def circular_statistics(rows: dict[str, pd.DataFrame], th: pd.Series) -> dict[str, float]:
    """The circular rows' statistics from their ok trials, by row name (the circle's
    curvature makes most of its looks events: its own motion, not flicker, so no
    event-free split)."""
    out = {}
    mean = median = std = th_mean = th_std = 0.0
    for row, g in rows.items():
        for a in ("x", "y"):
            e = g[f"err_{a}"].abs()
            if row in TRAINING_ROWS:
                out[f"training 4.2 {row}: mean_err_{a} / thesis"] = e.mean() / th[("4.2", row, f"mean_err_{a}")]
                continue
            mean, median, std = mean + e.mean(), median + e.median(), std + e.std(ddof=1)
            th_mean += th[("4.2", row, f"mean_err_{a}")]
            th_std += th[("4.2", row, f"std_{a}")]
    nan = float("nan")  # no held-out row with an ok trial: no statistic, which no band holds
    out["4.2 circular: mean |err| / thesis"] = mean / th_mean if th_mean else nan
    out["4.2 circular: median |err| / thesis mean"] = median / th_mean if th_mean else nan
    out["4.2 circular: std / thesis"] = std / th_std if th_std else nan
    return out


def static_statistics(rows: dict[str, pd.DataFrame], th: pd.Series) -> dict[str, float]:
    """Table 4.1's average sigmas (the mean over its runs of each run's standard deviation,
    the cross-hairs centres of ok measurements): x and y trained, R held out."""
    out = {}
    for q in ("x", "y", "R"):
        avg = float(np.mean([g[q].std(ddof=1) for g in rows.values()]))
        tag = "training " if q in ("x", "y") else ""
        out[f"{tag}4.1 average std_{q} / thesis"] = avg / th[("4.1", "average", f"std_{q}")]
    return out


def repeatability_statistics(t: pd.DataFrame, th: pd.Series) -> dict[str, float]:
    row = "100 trials"
    return {"training repeatability std_x / thesis": t.err_x.std(ddof=1) / th[("repeatability", row, "std_x")],
            "training repeatability std_y / thesis": t.err_y.std(ddof=1) / th[("repeatability", row, "std_y")],
            "repeatability std_r / thesis": t.err_r.std(ddof=1) / th[("repeatability", row, "std_r")]}


def timing_statistics(t: pd.DataFrame, th: pd.Series) -> dict[str, float]:
    moved = t[~t.hold.astype(bool)].robot_move_time_s
    return {"training timing robot_move_time / thesis": moved.mean() / th[("timing", "1000 runs", "robot_move_time")]}


def ok_rows(trials: pd.DataFrame, key: str = "row") -> dict[str, pd.DataFrame]:
    """A trials table's ok trials by row, in the table's order."""
    ok = trials[trials.status == "ok"]
    return {row: g for row, g in ok.groupby(key, sort=False)}


def statistics(trials: dict[str, pd.DataFrame]) -> dict[str, float]:
    """Every statistic the experiments in ``trials`` (``read_trials``) give."""
    th, out = _thesis(), {}
    if "intercept-linear" in trials:
        out |= linear_statistics(ok_rows(trials["intercept-linear"]), th)
    if "intercept-circular" in trials:
        out |= circular_statistics(ok_rows(trials["intercept-circular"]), th)
    if "static-imaging" in trials:
        t = trials["static-imaging"]
        out |= static_statistics(ok_rows(t[t.method == "crosshairs"]), th)
    if "repeatability" in trials:
        out |= repeatability_statistics(trials["repeatability"].query("status == 'ok'"), th)
    if "timing" in trials:
        out |= timing_statistics(trials["timing"].query("status == 'ok'"), th)
    return out


def failures(root: Path, bands: dict | None = None) -> list[str]:
    """One line per statistic of the run in ``root`` outside its band (``BANDS``), over the
    statistics its experiments give."""
    bands = BANDS if bands is None else bands
    got = statistics(read_trials(root))
    return [f"{name}: {got[name]:.4g} outside [{lo}, {hi}]" for name, (lo, hi, _) in bands.items()
            if name in got and not lo <= got[name] <= hi]


#: statistic: (lowest, highest, the reference's quick value), by the rule in the module's
#: docstring; printed by scripts/thesis_bands.py from the committed reference run.
BANDS: dict[str, tuple[float, float, float]] = {
    'training 4.1 average std_x / thesis': (1.03, 2.99, 1.8431),
    'training 4.1 average std_y / thesis': (0.45, 1.45, 1.0279),
    '4.1 average std_R / thesis': (0.98, 3.04, 1.8735),
    'training repeatability std_x / thesis': (0.34, 4.01, 2.4764),
    'training repeatability std_y / thesis': (0.37, 3.27, 2.3508),
    'repeatability std_r / thesis': (0.04, 5.49, 3.9278),
    'training timing robot_move_time / thesis': (0.47, 0.76, 0.6416),
    '4.2 linear active: mean |err| / thesis': (0.87, 1.53, 1.2186),
    '4.2 linear active: median |err| / thesis mean': (0.94, 1.18, 1.0611),
    '4.2 linear active: std / thesis': (0.00, 5.61, 3.1538),
    '4.2 linear active, event-free looks: mean |err| / thesis': (0.92, 1.11, 1.0292),
    '4.2 linear active, event-free looks: std / thesis': (0.14, 1.15, 0.7909),
    '4.2 linear inactive: mean |err| / thesis': (0.07, 5.63, 3.449),
    '4.2 linear inactive: median |err| / thesis mean': (0.00, 2.05, 0.9275),
    '4.2 linear inactive: std / thesis': (0.15, 12.17, 7.3267),
    '4.2 linear inactive, event-free looks: mean |err| / thesis': (0.39, 1.06, 0.7459),
    '4.2 linear inactive, event-free looks: std / thesis': (0.30, 1.02, 0.5515),
    '4.2 linear: looks with an event (fraction)': (0.16, 0.59, 0.3875),
    'training 4.2 linear y T=5: mean_err_x / thesis': (0.00, 26.13, 15.5191),
    'training 4.2 linear y T=5: std_x / thesis': (0.00, 48.89, 25.1474),
    'training 4.2 linear y T=5: mean_err_y / thesis': (0.38, 2.11, 1.4438),
    'training 4.2 linear y T=5: std_y / thesis': (0.00, 10.38, 4.3419),
    'training 4.2 linear x T=5: mean_err_x / thesis': (0.38, 2.38, 1.7388),
    'training 4.2 linear x T=5: std_x / thesis': (0.00, 18.04, 9.0757),
    'training 4.2 linear x T=5: mean_err_y / thesis': (0.00, 6.80, 1.7234),
    'training 4.2 linear x T=5: std_y / thesis': (0.00, 16.82, 5.5412),
    'training 4.2 circular T=3: mean_err_x / thesis': (0.00, 0.97, 0.5762),
    'training 4.2 circular T=3: mean_err_y / thesis': (0.04, 0.69, 0.5294),
    '4.2 circular: mean |err| / thesis': (0.61, 0.99, 0.8685),
    '4.2 circular: median |err| / thesis mean': (0.46, 1.06, 0.9034),
    '4.2 circular: std / thesis': (0.63, 1.28, 0.9638),
}
