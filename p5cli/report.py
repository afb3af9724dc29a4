"""REPORT.md: every experiment's section from its folder's files, in the registry's order.

A section is the experiment's title, its table (``Experiment.report_body``: by default
simulated / thesis (ratio) per row and quantity), the counts, its explanation computed
from the same files (``Experiment.why``), and its plots.  Nothing on the page is fixed
prose about a particular run: another plant or seed prints its own numbers.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from .output import read_manifest, write_text_atomic
from .sensitivity import axis_role


def fmt(v) -> str:
    """A table cell: 4 significant digits, empty for NaN."""
    return "" if pd.isna(v) else f"{v:.4g}"


def pivot(comp: pd.DataFrame) -> str:
    """Rows x quantities, each cell 'simulated / thesis (ratio)'."""
    if comp.empty:
        return "_No thesis numbers to compare._\n"
    qs = list(dict.fromkeys(comp.quantity))
    lines = ["| row | " + " | ".join(qs) + " |", "|---|" + "---|" * len(qs)]
    for row, g in comp.groupby("row", sort=False):
        g = g.set_index("quantity")
        cells = [f"{fmt(g.at[q, 'simulated'])} / {fmt(g.at[q, 'thesis'])} ({fmt(g.at[q, 'ratio'])})"
                 if q in g.index else "" for q in qs]
        lines.append(f"| {row} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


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


def section(exp, folder: Path, root: Path) -> list[str]:
    """One experiment's part of the page."""
    plots = " ".join(f"![{p}]({exp.name}/{p})" for p in exp.plots if (folder / p).exists())
    return [f"## {exp.title}\n", exp.report_body(folder, root), f"\n{exp.why_label}: {exp.why(folder, root)}\n",
            "\n" + plots + "\n"]


def write_report(root: Path) -> Path:
    """``root/REPORT.md`` from the experiment folders under ``root``."""
    from .protocols import EXPERIMENTS

    root = Path(root)
    parts = ["# p5: the thesis's experiments on the simulated P-5\n",
             "Each table: simulated / thesis (ratio). Written by `p5 reproduce` from the files beside it; every "
             "number in the explanations is read from the same files. docs/experiments.md describes each "
             "experiment's protocol.\n"]
    runs = []
    for name, exp in EXPERIMENTS.items():
        d = root / name
        if not (d / "manifest.json").exists():
            continue
        runs.append((name, read_manifest(d)))
        parts += section(exp, d, root)
    parts += sensitivity_section(root)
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
        parts.append("\n## Plant parameters (plant.toml, with their reasons there)\n\n```\n")
        for sec, values in man0["spec"].items():
            parts.append(f"[{sec}]\n" + "".join(f"{k} = {v}\n" for k, v in values.items()))
        parts.append("```\n")
    path = root / "REPORT.md"
    write_text_atomic(path, "\n".join(parts))
    return path


#: REPORT.md's groups of thesis statistics for the sensitivity summary: label, experiment,
#: which (row, quantity) of it.
SENSITIVITY_GROUPS = (
    ("Table 4.1 average sigmas", "static-imaging", lambda row, q: True),
    ("repeatability sigmas", "repeatability", lambda row, q: q in ("std_x", "std_y")),
    ("robot move time", "timing", lambda row, q: q == "robot_move_time"),
    ("Table 4.2 linear, active axis mean |error|", "intercept-linear", lambda row, q: axis_role(row, q) == "active"),
    ("Table 4.2 linear, inactive axis mean |error|", "intercept-linear",
     lambda row, q: axis_role(row, q) == "inactive"),
    ("Table 4.2 linear, standard deviations", "intercept-linear", lambda row, q: q.startswith("std")),
    ("Table 4.2 circular, mean |error|", "intercept-circular", lambda row, q: q.startswith("mean_err")),
)


def sensitivity_section(root: Path) -> list[str]:
    """REPORT.md's "what moves what" section from ``root/sensitivity`` (none without it):
    per group of statistics the three parameters of largest mean mu*, and the heat map."""
    from .sensitivity import top_effects

    d = Path(root) / "sensitivity"
    if not (d / "effects.csv").exists():
        return []
    effects = pd.read_csv(d / "effects.csv")
    man = read_manifest(d)
    lines = ["## What moves what: `p5 sensitivity`\n",
             f"Morris elementary effects (SALib) of {effects.parameter.nunique()} open parameters over their "
             f"admissible ranges on {effects.statistic.nunique()} thesis statistics: {man['points']} points "
             f"({man['trajectories']} trajectories, {man['levels']} levels), each calibrated and run at "
             f"{', '.join(f'{k} {v}' for k, v in man['counts'].items() if k != 'static_runs')} with the same seed "
             f"(common random numbers); wall {man['wall_s'] / 60:.1f} min. mu* is the mean absolute change of "
             "the statistic (its unit) per step of a factor across its range; sigma, its spread (nonlinearity "
             "or interaction). Per group, the three parameters of largest mean mu*:\n",
             "| statistics | largest | second | third |", "|---|---|---|---|"]
    for label, exp, select in SENSITIVITY_GROUPS:
        stats = [st for st in effects.statistic.unique()
                 if st.split(" | ")[0] == exp and select(*st.split(" | ")[1:])]
        if not stats:
            continue
        top = top_effects(effects, stats, 3)
        cells = [f"{r.parameter.split('.', 1)[1]} ({r.mu_star:.2g}, sigma {r.sigma:.2g})" for r in top.itertuples()]
        lines.append(f"| {label} | " + " | ".join(cells + [""] * (3 - len(cells))) + " |")
    lines.append("\n![effects.png](sensitivity/effects.png)\n")
    return ["\n".join(lines) + "\n"]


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


def run_time(root: Path) -> str:
    """The run's wall time in words, from its manifests: the whole, the thesis's
    experiments, the grasp."""
    from .protocols import EXPERIMENTS

    root = Path(root)
    walls = {n: read_manifest(root / n)["wall_seconds"] for n in ["snapshot", "calibration", *EXPERIMENTS]
             if (root / n / "manifest.json").exists()}
    total = sum(walls.values())
    grasp = walls.get("grasp", 0.0)
    workers = read_manifest(root / "static-imaging").get("workers", "")
    sens = (root / "sensitivity" / "manifest.json")
    sens_s = read_manifest(root / "sensitivity")["wall_s"] if sens.exists() else None
    extra = (f" `p5 sensitivity` (`--with-sensitivity`, part of `make reproduce`) took {sens_s / 60:.1f} more."
             if sens_s is not None else "")
    return (f"`make reproduce` runs all of them at the thesis's counts: the committed run's experiments took "
            f"{total / 60:.1f} minutes of wall time on {workers} workers ({(total - grasp) / 60:.1f} for the "
            f"thesis's experiments and the other extensions, {grasp / 60:.1f} for the 300 grasps; the sum of "
            f"its manifests' wall seconds).{extra}\n")
