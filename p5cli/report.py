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
#: The trial journal an unfinished run leaves in its folder (``p5cli.runner``).
JOURNAL = "trials.partial.jsonl"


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
    if "row" not in summary.columns:  # an experiment beyond the thesis (grasp): nothing to compare
        return pd.DataFrame([], columns=COMPARISON_COLUMNS)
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
    (out / JOURNAL).unlink(missing_ok=True)  # the run is complete: nothing left to resume
    return comp


def status_counts(trials: pd.DataFrame) -> dict[str, int]:
    """Trials (or measurements) by status, for the manifest."""
    return {str(k): int(v) for k, v in trials["status"].value_counts().sort_index().items()}


# ------------------------------------------------------------------ REPORT.md
#: What each section says about why the simulation differs (prose only: every number on
#: the page is read from the run's files).
_WHY = {
    "static-imaging": (
        "The plant's held-pose disturbances (tachometer-offset hunting, mount drift, motor vibration; "
        "experiments/plant.toml) are set from physical reasoning, not fitted, and give less scatter than "
        "the thesis's P-5 over a 100 s run. The autocorrelation and Allan plots show its time scale: mostly "
        "seconds, but with enough sub-second motion to matter in Table 4.2 (see there). The turtle is the "
        "noisiest method, the reason the thesis dropped it."),
    "repeatability": (
        "The simulated arm settles inside the CAMAC's 10-count tolerance and its mount's ring-down is short; "
        "the thesis blames the P-5's end-of-move dynamics. Its sigma_r (a scan reading of 35) cannot be the "
        "spread of r given its sigma_x and sigma_y."),
    "timing": (
        "The calculation is wall time of this machine's Python against a PDP-11/60's Fortran; the interception "
        "runs let the sim clock advance by the thesis's measured time instead. Moves include the drive's slow-down "
        "zone, which the ratio law needs to settle at all."),
    "intercept-linear": (
        "The active axis follows from the video timing: a snap, a 0.25 s wait and a snap are 17/60 s apart at "
        "the field sync, so the estimator (dividing by 0.25 s) overestimates speed by 13%: the laser leads the "
        "disk by 13% of the distance travelled. The inactive axis and every standard deviation are larger than "
        "the thesis's because the estimator multiplies the second difference of the three centres by T/dT (12 "
        "to 36) and this plant's held camera moves enough at the 0.3 s scale to make that difference non-zero "
        "(scripts/second_difference.py measures it per disturbance); the listing's ATAN adds a +x push."),
    "intercept-circular": (
        "A linear predictor on the circle misses by the circle's geometry plus the 13% speed error; the "
        "thesis's larger errors at short T exceed that geometry at this plant's 16 px/cm scale."),
    "compare-estimators": (
        "Not a thesis table: every predictor on the same trials, with the thesis's three images and with a 2 s "
        "look, beside the Cramer-Rao bound for white centre noise (bound: Table 4.1's scatter; bound_short: its "
        "fast part, the Allan deviation at the image spacing). Efficiencies below 1 against `bound` mean the "
        "scatter is not white: its slow part is common to a look. Uniform circular motion with five unknowns "
        "seen for 2 s has a bound of tens of pixels at T = 9 s: no unbiased predictor can do better."),
    "shape-bias": (
        "The thesis's ch. V: the cross-hairs take chord midpoints, the centre only of shapes symmetric about "
        "the chords; on a turned rectangle they are pulled off, while the turtle's boundary centroid (and the "
        "3 x 3 filtered turtle) stay on the area centroid. The common offset of all methods from the pinhole "
        "truth is the camera's pose, not the methods."),
    "laser-depth": (
        "The thesis's ch. V, Fig 5.2: the spot's image column shifts as f b / Z with the range Z; two snaps at "
        "known heights calibrate it; the spot maps the surface 4 cm ahead of the camera, and each move "
        "commands the standoff above the mapped height. The error comes from the spot's sub-pixel centre "
        "(about 0.6 zoomed px per cm of height at this baseline) and from the spot straddling an edge."),
    "servo": (
        "The second source's closed loop on the same plant and motions: the laser follows the disk frame by "
        "frame, so the error is the loop's steady lag (a proportional law on a moving target), not a "
        "prediction T seconds ahead. The look-then-move columns are Table 4.2's mean |error| at T = 5 s "
        "(the pure x row for 'linear', the pure y row for 'linear-y', both along the motion; the vector "
        "magnitude of the x and y means for the circle)."),
    "grasp": (
        "The second source's phases on the grasp plant (a two-finger hand on link 5, the object a 3 cm puck "
        "riding a carriage or turntable plate): align on the centroid, reach on SSD features with the depth "
        "estimated on line from the outline's expansion and the encoders' approach, fine features in a central "
        "window once the object fills the frame, close on contact, lift and hold for a second. A moving object "
        "is grasped because the law keeps centring it while the fingers close; the look-then-move of Table 4.2 "
        "would have to predict its place seconds ahead."),
    "kalman": (
        "Fig 4.1's filter is the best linear estimate from the same three images and the static scatter; the "
        "system's variance sits above it by the second-difference noise of Table 4.2 and grows like it."),
}

_TITLES = {
    "static-imaging": ("Table 4.1: static image-processing error (zoomed px)", ["acf.png", "allan.png"]),
    "repeatability": ("Repeatability (full-frame px)", ["repeatability.png"]),
    "timing": ("Timing (calculation: wall s on this machine; move: sim s)", ["timing.png"]),
    "intercept-linear": ("Table 4.2: overall system error, linear motion (full-frame px, mean |error|)",
                         ["table-4.2.png"]),
    "intercept-circular": ("Table 4.2: overall system error, circular motion (full-frame px, mean |error|)",
                           ["table-4.2.png"]),
    "kalman": ("Figs 4.1-4.3: the Kalman model", ["figure-4.1.png", "figure-4.2.png", "figure-4.3.png"]),
    "compare-estimators": ("Beyond the thesis: predictors compared (full-frame px, |error| per trial)",
                           ["estimators.png"]),
    "shape-bias": ("Beyond the thesis: centre bias on non-symmetric objects (zoomed px)", ["shapes.png"]),
    "laser-depth": ("Beyond the thesis: holding a height with the laser (cm)", ["laser-depth.png"]),
    "servo": ("Beyond the thesis: closed-loop servoing against look-then-move (full-frame px)", ["servo.png"]),
    "grasp": ("Beyond the thesis: grasping static and moving objects by visual servoing", ["grasp.png"]),
}


def _fmt(v: float) -> str:
    return "" if pd.isna(v) else f"{v:.4g}"


def _pivot(comp: pd.DataFrame) -> str:
    """Rows x quantities, each cell 'simulated / thesis (ratio)'."""
    if comp.empty:
        return "_The thesis gives these as figures only; the numbers behind the plots are in the CSVs._\n"
    qs = list(dict.fromkeys(comp.quantity))
    lines = ["| row | " + " | ".join(qs) + " |", "|---|" + "---|" * len(qs)]
    for row, g in comp.groupby("row", sort=False):
        g = g.set_index("quantity")
        cells = [f"{_fmt(g.at[q, 'simulated'])} / {_fmt(g.at[q, 'thesis'])} ({_fmt(g.at[q, 'ratio'])})"
                 if q in g.index else "" for q in qs]
        lines.append(f"| {row} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _servo_table(root: Path, servo: pd.DataFrame) -> str:
    """Servo steady error beside look-then-move at T = 5 s (simulated run and thesis)."""
    ref = thesis_tables()
    ref = ref[ref.table == "4.2"].set_index(["row", "quantity"]).value
    rows = {"linear": ("intercept-linear", "linear x T=5", ("mean_err_x",)),
            "linear-y": ("intercept-linear", "linear y T=5", ("mean_err_y",)),
            "circular": ("intercept-circular", "circular T=5", ("mean_err_x", "mean_err_y"))}
    lines = ["| target | servo steady RMS | servo max | time to 1 px (s) | look-then-move T=5, simulated | "
             "look-then-move T=5, thesis |", "|---|---|---|---|---|---|"]
    for r in servo.itertuples():
        sim = th = ""
        if r.row in rows:
            name, row, qs = rows[r.row]
            f = root / name / "summary.csv"
            if f.exists():
                s = pd.read_csv(f).set_index("row")
                if row in s.index:
                    sim = _fmt(float(np.hypot.reduce([s.at[row, q] for q in qs])))
            th = _fmt(float(np.hypot.reduce([ref[(row, q)] for q in qs])))
        lines.append(f"| {r.row} | {_fmt(r.steady_rms_px)} | {_fmt(r.steady_max_px)} | {_fmt(r.time_to_1px_s)} | "
                     f"{sim} | {th} |")
    return "\n".join(lines) + "\n"


def _estimators_table(t: pd.DataFrame) -> str:
    """Mean |error| (efficiency) per estimator, one column per motion, horizon and look."""
    t = t.assign(col=[f"{r.motion} T={r.horizon:g} n={r.images}" for r in t.itertuples()])
    cols = list(dict.fromkeys(t.col))
    lines = ["| estimator | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for est, g in t.groupby("estimator", sort=False):
        g = g.set_index("col")
        lines.append(f"| {est} | " + " | ".join(
            f"{_fmt(g.at[c, 'mean_err'])} ({_fmt(g.at[c, 'efficiency'])})" if c in g.index else "" for c in cols) + " |")
    b = t.groupby("col", sort=False).agg(bound=("bound", "first"), short=("bound_short", "first"))
    lines.append("| bound (bound_short) | " + " | ".join(
        f"{_fmt(b.at[c, 'bound'])} ({_fmt(b.at[c, 'short'])})" for c in cols) + " |")
    return "Mean |error| (efficiency = RMS error / bound):\n\n" + "\n".join(lines) + "\n"


def _section(title, body, why_label: str, name: str, plots, d: Path) -> list[str]:
    """A section's parts: heading and body (when given), the why-paragraph, the plots."""
    out = [] if title is None else [f"## {title}\n", body]
    out.append(f"\n{why_label}: {_WHY[name]}\n")
    out.append("\n" + " ".join(f"![{p}]({name}/{p})" for p in plots if (d / p).exists()) + "\n")
    return out


def write_report(root: Path) -> Path:
    """``root/REPORT.md`` from the experiment folders under ``root``."""
    import json

    root = Path(root)
    parts = ["# p5: the thesis's experiments on the simulated P-5\n",
             "Each table: simulated / thesis (ratio). Written by `p5 reproduce` from the files beside it; "
             "docs/experiments.md discusses every difference at length.\n"]
    runs = []
    for name, (title, plots) in _TITLES.items():
        d = root / name
        if not (d / "manifest.json").exists():
            continue
        man = json.loads((d / "manifest.json").read_text())
        runs.append((name, man))
        comp = pd.read_csv(d / "comparison.csv")
        if name == "servo":
            parts += _section(title, _servo_table(root, pd.read_csv(d / "summary.csv")), "Why it matters", name,
                              plots, d)
            continue
        if name in ("shape-bias", "laser-depth", "grasp"):
            sm = pd.read_csv(d / "summary.csv")
            keep = [c for c in sm.columns if c not in ("shape", "method", "seed")]
            table = ("| " + " | ".join(keep) + " |\n|" + "---|" * len(keep) + "\n" + "\n".join(
                "| " + " | ".join(_fmt(v) if isinstance(v, float) else str(v) for v in r) + " |"
                for r in sm[keep].itertuples(index=False)) + "\n")
            parts += _section(title, table, "Why it matters", name, plots, d)
            continue
        if name == "compare-estimators" and (d / "estimators.csv").exists():
            parts += _section(title, _estimators_table(pd.read_csv(d / "estimators.csv")), "Why it matters", name,
                              plots, d)
            continue
        if name == "static-imaging":
            comp = comp[comp.quantity.str.startswith("std")]
        parts.append(f"## {title}\n")
        parts.append(_pivot(comp))
        counts = ", ".join(f"{k} {v}" for k, v in man["counts_by_status"].items())
        parts.append(f"\nTrials by status: {counts}. Sim {man['sim_seconds']:.0f} s, wall {man['wall_seconds']:.0f} s.\n")
        if name == "static-imaging" and (d / "methods.csv").exists():
            m = pd.read_csv(d / "methods.csv")
            m = m[m.row == "average"][["method", "std_x", "std_y", "std_R"]]
            parts.append("\nEvery centre method on the same frames (average of the runs' sigma, zoomed px):\n\n"
                         "| method | std_x | std_y | std_R |\n|---|---|---|---|\n"
                         + "\n".join(f"| {r.method} | {_fmt(r.std_x)} | {_fmt(r.std_y)} | {_fmt(r.std_R)} |"
                                     for r in m.itertuples()) + "\n")
        parts += _section(None, None, "Why it differs", name, plots, d)
    if runs:
        man0 = runs[0][1]
        total_sim = sum(m["sim_seconds"] for _, m in runs)
        total_wall = sum(m["wall_seconds"] for _, m in runs)
        parts.append("## The run\n")
        parts.append(f"Seed {man0['seed']}, p5 {man0['version']}, git commit {man0['git_commit']}; "
                     f"sim {total_sim:.0f} s and wall {total_wall:.0f} s over the experiments above.\n\n"
                     "| experiment | trials by status | sim s | wall s | workers |\n|---|---|---|---|---|\n"
                     + "\n".join(f"| {n} | {', '.join(f'{k} {v}' for k, v in m['counts_by_status'].items())} | "
                                 f"{m['sim_seconds']:.0f} | {m['wall_seconds']:.0f} | {m.get('workers', '')} |"
                                 for n, m in runs) + "\n")
        parts.append("\n## Plant parameters (experiments/plant.toml, with their reasons there)\n\n```\n")
        for section, values in man0["spec"].items():
            parts.append(f"[{section}]\n" + "".join(f"{k} = {v}\n" for k, v in values.items()))
        parts.append("```\n")
    path = root / "REPORT.md"
    write_text_atomic(path, "\n".join(parts))
    return path


def headline(root: Path) -> str:
    """The README's headline table from a results folder: Table 4.1's average sigmas and
    Table 4.2's mean |error| per row, simulated / thesis."""
    root = Path(root)
    lines = ["| table | row | simulated | thesis |", "|---|---|---|---|"]
    c41 = pd.read_csv(root / "static-imaging" / "comparison.csv")
    for r in c41[c41.row == "average"].itertuples():
        lines.append(f"| 4.1 | average {r.quantity} (zoomed px) | {r.simulated:.3f} | {r.thesis:.3f} |")
    for name in ("intercept-linear", "intercept-circular"):
        c = pd.read_csv(root / name / "comparison.csv")
        c = c[c.quantity.str.startswith("mean_err")]
        for row, g in c.groupby("row", sort=False):
            g = g.set_index("quantity")
            sim = f"{g.at['mean_err_x', 'simulated']:.1f}, {g.at['mean_err_y', 'simulated']:.1f}"
            th = f"{g.at['mean_err_x', 'thesis']:.2f}, {g.at['mean_err_y', 'thesis']:.2f}"
            lines.append(f"| 4.2 | {row}: mean \\|error\\| x, y (full-frame px) | {sim} | {th} |")
    return "\n".join(lines) + "\n"
