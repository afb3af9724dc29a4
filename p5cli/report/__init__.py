"""REPORT.md: every experiment's section from its folder's files, in the registry's order.

The presentation layer: nothing below it imports it.  A section is the experiment's
title, its table and its explanation computed from the same files (its page,
``p5cli.report.pages``: by default simulated / thesis (ratio) per row and quantity), the
counts, and its plots.  Nothing on the page is fixed prose about a particular run:
another plant or seed prints its own numbers.  ``format`` holds the tables' formatting,
``run`` what a run was (its plant, counts, what was fitted), ``studies`` the sensitivity
and identification sections, ``readme`` the README's generated parts.
"""

from __future__ import annotations

from pathlib import Path

from ..output import read_manifest, write_text_atomic
from ..protocols import EXPERIMENTS
from .format import FIT_LEGEND, FIT_MARK, counts_line, fmt, pivot, table, toml_text
from .pages import page_for
from .readme import (FIRST_RUN, films_section, first_run, first_run_numbers, headline, run_table,
                     run_time)
from .run import counts_words, fitted_settings_line, fitted_statistics, plant_words, run_spec, studies_provenance
from .studies import effects_sentence, identify_section, sensitivity_section, speed_curve_section

__all__ = ["write_report", "section", "fmt", "pivot", "table", "counts_line", "FIT_MARK", "FIT_LEGEND",
           "headline", "first_run", "first_run_numbers", "FIRST_RUN", "run_table", "run_time", "films_section",
           "fitted_statistics", "plant_words", "counts_words", "run_spec", "fitted_settings_line",
           "identify_section", "sensitivity_section", "speed_curve_section", "effects_sentence"]


def section(exp, folder: Path, root: Path) -> list[str]:
    """One experiment's part of the page."""
    plots = " ".join(f"![{p}]({exp.name}/{p})" for p in exp.plots if (folder / p).exists())
    page = page_for(exp)
    fitted = fitted_settings_line(exp, folder)
    return [f"## {exp.title}\n", page.body(exp, folder, root), *([fitted] if fitted else []),
            f"\n{exp.why_label}: {page.why(exp, folder, root)}\n", "\n" + plots + "\n"]


def write_report(root: Path) -> Path:
    """``root/REPORT.md`` from the experiment folders under ``root``."""
    root = Path(root)
    counts = counts_words(root)
    parts = ["# p5: the thesis's experiments on the simulated P-5\n",
             f"**Plant**: {plant_words(root)}.\n",
             *([f"**Counts**: {counts}.\n"] if counts else []),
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
    parts += films_section(root)
    parts += speed_curve_section(root)
    parts += identify_section(root)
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
        parts += studies_provenance(root)
        parts.append("\n## Plant parameters (the run's plant file, as TOML; each value's reason is in plant.toml)"
                     "\n\n```toml\n" + toml_text(man0["spec"]) + "```\n")
    path = root / "REPORT.md"
    write_text_atomic(path, "\n".join(parts))
    return path
