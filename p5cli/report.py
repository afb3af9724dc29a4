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


#: How REPORT.md and the README mark a training statistic of the identification.
FIT_MARK = "*fit*"
FIT_LEGEND = (f"{FIT_MARK}: a training statistic of the identification (the plant was fitted to it); every "
              "other cell is a prediction.\n")


def pivot(comp: pd.DataFrame, fitted: frozenset = frozenset()) -> str:
    """Rows x quantities, each cell 'simulated / thesis (ratio)'; a cell whose (experiment,
    row, quantity) is in ``fitted`` (``fitted_statistics``) carries ``FIT_MARK``, and the
    table a legend saying what it means."""
    if comp.empty:
        return "_No thesis numbers to compare._\n"
    qs = list(dict.fromkeys(comp.quantity))
    lines = ["| row | " + " | ".join(qs) + " |", "|---|" + "---|" * len(qs)]
    marked = False
    for row, g in comp.groupby("row", sort=False):
        g = g.set_index("quantity")
        cells = []
        for q in qs:
            if q not in g.index:
                cells.append("")
                continue
            fit = (g.at[q, "experiment"], row, q) in fitted if "experiment" in g.columns else False
            marked |= fit
            cells.append(f"{fmt(g.at[q, 'simulated'])} / {fmt(g.at[q, 'thesis'])} ({fmt(g.at[q, 'ratio'])})"
                         + (f" {FIT_MARK}" if fit else ""))
        lines.append(f"| {row} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n" + ("\n" + FIT_LEGEND if marked else "")


def run_spec(root: Path) -> dict | None:
    """The plant (its manifest dict) the experiments in ``root`` ran on: the first
    experiment manifest's."""
    from .protocols import EXPERIMENTS

    for name in EXPERIMENTS:
        if (Path(root) / name / "manifest.json").exists():
            return read_manifest(Path(root) / name).get("spec")
    return None


def fitted_statistics(root: Path) -> frozenset:
    """The (experiment, row, quantity) statistics the run's plant was fitted to: the
    identification's training set (experiments/identify.toml) when the run in ``root``
    ran on the packaged identified plant; none for the documented plant or another file
    (whose fit, if any, this project cannot know)."""
    from .identify import load_identify
    from .plant.spec import plant_name

    if plant_name(run_spec(root)) != "identified":
        return frozenset()
    return frozenset(tuple(part.strip() for part in stat.split("|")) for stat in load_identify().training)


def plant_words(root: Path) -> str:
    """The run's plant in words, for REPORT.md's head."""
    from .identify import load_identify
    from .plant.spec import plant_name

    name = plant_name(run_spec(root))
    if name == "identified":
        n = len(load_identify().training)
        return (f"the identified plant (`--plant identified`, the default: experiments/plant-identified.toml, the "
                f"documented plant.toml with its open parameters fitted by `p5 identify` to {n} training statistics "
                f"of the thesis; the cells marked {FIT_MARK} are those statistics, every other number is a "
                f"prediction)")
    if name == "documented":
        return "the documented plant (`--plant documented`: plant.toml's chosen values, none fitted to the thesis)"
    return "a plant file of its own (neither packaged plant: its manifest's spec is below)"


def counts_words(root: Path) -> str:
    """Each experiment's count (its ``--trials`` setting) as the run's manifests hold it,
    and whether those are the thesis's (the settings files') or reduced."""
    from .protocols import EXPERIMENTS

    parts, reduced = [], []
    for name, exp in EXPERIMENTS.items():
        d = Path(root) / name
        if exp.count is None or not (d / "manifest.json").exists():
            continue
        have = read_manifest(d).get("settings", {}).get(exp.count)
        default = getattr(exp.default_settings(), exp.count)
        parts.append(f"{name} {have} {exp.count}")
        if have != default:
            reduced.append(name)
    if not parts:
        return ""
    which = ("the full counts of the settings files (the thesis's where it gives one)" if not reduced else
             f"reduced counts in {', '.join(reduced)} (e.g. `p5 reproduce --quick`): not the thesis's")
    return f"{which}: {'; '.join(parts)}"


def fitted_settings_line(exp, folder: Path) -> str:
    """The experiment's settings its run's plant fixed (an identified plant's
    ``[settings.NAME]``: identified with the plant), beside the settings file's values;
    empty when none."""
    from .config import read_toml
    from .settings import settings_path

    spec = read_manifest(folder).get("spec") or {}
    fixed = (spec.get("settings") or {}).get(exp.settings_name) or {}
    if not fixed:
        return ""
    default = read_toml(settings_path(exp.settings_name), "settings")
    said = ", ".join(f"{k} = {fmt(v) if isinstance(v, float) else v} (the settings file's "
                     f"{default.get(k)})" for k, v in fixed.items())
    return (f"\nSettings fitted with the plant (its [settings.{exp.settings_name}]): {said}; the numbers above ran "
            f"with them.\n")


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
    fitted = fitted_settings_line(exp, folder)
    return [f"## {exp.title}\n", exp.report_body(folder, root), *([fitted] if fitted else []),
            f"\n{exp.why_label}: {exp.why(folder, root)}\n", "\n" + plots + "\n"]


def write_report(root: Path) -> Path:
    """``root/REPORT.md`` from the experiment folders under ``root``."""
    from .protocols import EXPERIMENTS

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
    from .speed_curve import speed_curve_section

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
        parts.append("\n## Plant parameters (the run's plant file; each value's reason is in plant.toml)\n\n```\n")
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


#: The agreement aimed at on the held-out rows: a ratio simulated / thesis within these.
GOAL_RATIO = (0.5, 2.0)


def _plant_of_run(root: Path, man: dict) -> str:
    """Which of the identification's two plants (its manifest ``man``) made the run in
    ``root`` (its Table 4.2 manifest's plant), in words."""
    from .plant.spec import same_plant

    d = Path(root) / "intercept-linear"
    run_spec = read_manifest(d).get("spec") if (d / "manifest.json").exists() else None
    if same_plant(run_spec, man["identified_spec"]):
        return "identified"
    if same_plant(run_spec, man["spec"]):
        return "documented"
    return "other"


def identify_section(root: Path) -> list[str]:
    """REPORT.md's identification section from ``root/identify`` (none without it): every
    thesis statistic for the documented and the identified plant (the identification's own
    runs at its held-out counts) beside this run's and the thesis's, the training rows
    marked; the qualitative claims; the fitted parameters; for each held-out Table 4.2
    mean outside the goal, the range the sensitivity's points (the whole admissible box)
    gave it."""
    d = Path(root) / "identify"
    if not (d / "manifest.json").exists():
        return []
    man = read_manifest(d)
    train, held = pd.read_csv(d / "train.csv"), pd.read_csv(d / "heldout.csv")
    both = pd.concat([train, held])
    both = both[~both.quantity.str.startswith("calculation_time")]
    which = _plant_of_run(root, man)
    this = {}
    for name in both.experiment.unique():
        f = Path(root) / name / "comparison.csv"
        if f.exists():
            for r in pd.read_csv(f).itertuples():
                this[(r.experiment, r.row, r.quantity)] = r.simulated
    hc = man["heldout_counts"]
    lines = ["## The identified plant: `p5 identify`\n",
             f"The open parameters fitted inside their admissible ranges to {len(train)} training statistics "
             f"alone (**train** below; {man['optimiser']}, {man['candidates']} candidates on common random "
             f"numbers, loss {man['documented_loss']:.4g} for the documented plant, {man['best_loss']:.4g} for the "
             f"best, candidate {man['best_candidate']}; {man['wall_s'] / 60:.1f} min). Everything else is a "
             f"prediction (*held out*). Both plants ran every experiment at the identification's held-out counts "
             f"({hc['intercept_trials']} trials per Table 4.2 row, {hc['repeatability_trials']} repeatability "
             f"trials, {hc['static_measurements']} measurements per Table 4.1 run); this run "
             f"({'the identified plant' if which == 'identified' else 'the documented plant' if which == 'documented' else 'another plant'}"
             f") at its own counts. Cells: simulated (ratio to the thesis).\n",
             "| statistic | role | thesis | documented plant | identified plant | this run |",
             "|---|---|---|---|---|---|"]
    for r in both.itertuples():
        if r.experiment == "static-imaging" and r.row != "average":
            continue  # the per-run sigmas are summarised by the claims and Table 4.1's own section
        role = "**train**" if r.role == "train" else "*held out*"
        t = this.get((r.experiment, r.row, r.quantity))
        cell = (lambda v: f"{fmt(v)} ({fmt(v / r.thesis)})" if pd.notna(v) and r.thesis else fmt(v))
        lines.append(f"| {r.experiment}: {r.row} {r.quantity} | {role} | {fmt(r.thesis)} | {cell(r.documented)} | "
                     f"{cell(r.simulated)} | {cell(t)} |")
    claims = pd.read_csv(d / "claims.csv")
    lines += ["\nThe thesis's qualitative findings (held out), on the thesis's numbers and both plants:\n",
              "| claim | holds when | thesis | documented | identified |", "|---|---|---|---|---|"]
    for c in claims.itertuples():
        mark = (lambda v, ok: f"{v:.3g} ({'holds' if ok else 'fails'})")
        lines.append(f"| {c.claim.replace('|', chr(92) + '|')} | {c.holds_when} {c.limit:.3g} | {mark(c.thesis, c.thesis_holds)} | "
                     f"{mark(c.documented, c.documented_holds)} | {mark(c.identified, c.identified_holds)} |")
    params = pd.read_csv(d / "parameters.csv")
    lines += [f"\nThe fitted parameters (the spread: the {man['best']} best candidates' span over the range; "
              "a wide spread means the training set hardly fixes the value):\n",
              "| parameter | range | documented | identified | best candidates | spread |", "|---|---|---|---|---|---|"]
    for p in params.itertuples():
        bound = f" (at its {p.bound} bound)" if p.at_bound else ""
        lines.append(f"| {p.name.split('.', 1)[1]} | [{fmt(p.lower)}, {fmt(p.upper)}] | {fmt(p.documented)} | "
                     f"{fmt(p.fitted)}{bound} | {fmt(p.best_min)} to {fmt(p.best_max)} | {p.best_spread:.2f} |")
    for p in params.itertuples():
        if isinstance(getattr(p, "comment", ""), str) and p.comment:
            lines.append(f"\n- {p.name.split('.', 1)[1]}: {p.comment}.")
    lines.append("\n" + unreached_sentence(root, held) + "\n")
    lines.append("![convergence.png](identify/convergence.png)\n")
    return ["\n".join(lines) + "\n"]


def unreached_sentence(root: Path, held: pd.DataFrame) -> str:
    """Which held-out Table 4.2 means the identified plant leaves outside the goal ratio, and
    for each whether any of the sensitivity's points (spread over every admissible range)
    reached the thesis's value at all."""
    t42 = held[held.experiment.str.startswith("intercept") & held.quantity.str.startswith("mean_err")]
    lo, hi = GOAL_RATIO
    off = t42[(t42.ratio < lo) | (t42.ratio > hi)]
    if t42.empty:
        return ""
    head = (f"Held-out Table 4.2 means within {lo:g}-{hi:g}x of the thesis for the identified plant: "
            f"{len(t42) - len(off)} of {len(t42)}.")
    if off.empty:
        return head
    f = Path(root) / "sensitivity" / "values.csv"
    values = pd.read_csv(f) if f.exists() else None
    parts = []
    for r in off.itertuples():
        stat = f"{r.experiment} | {r.row} | {r.quantity}"
        text = f"{r.row} {r.quantity} {fmt(r.simulated)} against {fmt(r.thesis)}"
        if values is not None and stat in values:
            v = values[stat].dropna()
            reach = ("so some admissible plant reaches it alone (the fit, weighing the training rows together, "
                     "did not)") if v.min() <= r.thesis <= v.max() else \
                "so no admissible plant the sensitivity tried reaches it"
            text += f" (over the sensitivity's {len(v)} points {fmt(v.min())} to {fmt(v.max())}, {reach})"
        parts.append(text)
    return head + " Outside: " + "; ".join(parts) + "."


def headline(root: Path) -> str:
    """The README's headline table from a results folder: Table 4.1's average sigmas and
    Table 4.2's mean |error| per row, simulated / thesis, each line marked fitted (a
    training statistic of the run's identified plant) or predicted."""
    root = Path(root)
    fitted = fitted_statistics(root)

    def role(*stats) -> str:
        return "fitted" if all(s in fitted for s in stats) else "predicted"

    lines = ["| table | row | simulated | thesis | role |", "|---|---|---|---|---|"]
    c41 = pd.read_csv(root / "static-imaging" / "comparison.csv")
    for r in c41[c41.row == "average"].itertuples():
        lines.append(f"| 4.1 | average {r.quantity} (zoomed px) | {r.simulated:.3f} | {r.thesis:.3f} | "
                     f"{role(('static-imaging', 'average', r.quantity))} |")
    for name in ("intercept-linear", "intercept-circular"):
        c = pd.read_csv(root / name / "comparison.csv")
        c = c[c.quantity.str.startswith("mean_err")]
        for row, g in c.groupby("row", sort=False):
            g = g.set_index("quantity")
            sim = f"{g.at['mean_err_x', 'simulated']:.1f}, {g.at['mean_err_y', 'simulated']:.1f}"
            th = f"{g.at['mean_err_x', 'thesis']:.2f}, {g.at['mean_err_y', 'thesis']:.2f}"
            lines.append(f"| 4.2 | {row}: mean \\|error\\| x, y (full-frame px) | {sim} | {th} | "
                         f"{role((name, row, 'mean_err_x'), (name, row, 'mean_err_y'))} |")
    return "\n".join(lines) + "\n"


#: The README's first run: a row of Table 4.2 and a reduced count, run from an empty folder.
FIRST_RUN = {"experiment": "intercept-circular", "row": "circular T=5", "motion": "circular", "horizon": 5, "trials": 10}


def first_run_numbers(root: Path) -> dict[str, float]:
    """What the README's first run prints, from the reference run in ``root``: the row's mean
    |error| over its first ``trials`` trials (the same trials: each trial's seed derives
    from the run's seed and its index), and the standard error of such a mean (the row's
    standard deviation over the reference's trials, sqrt(1/n - 1/N))."""
    import math

    t = pd.read_csv(Path(root) / FIRST_RUN["experiment"] / "trials.csv")
    g = t[(t.row == FIRST_RUN["row"]) & (t.status == "ok")]
    n = FIRST_RUN["trials"]
    out = {}
    for a in ("x", "y"):
        e = g[f"err_{a}"].abs()
        out[f"mean_err_{a}"] = float(e[g.trial < n].mean())
        out[f"se_{a}"] = float(e.std(ddof=1) * math.sqrt(max(1 / n - 1 / len(e), 0.0)))
    return out


def first_run(root: Path) -> str:
    """The README's first run: the commands and what they print, from the reference run."""
    from .reference import thesis_tables

    v = first_run_numbers(root)
    th = thesis_tables().set_index(["row", "quantity"]).value
    row, n = FIRST_RUN["row"], FIRST_RUN["trials"]
    return (f"    p5 calibrate                                   # the default plant's calibration -> results/calibration/\n"
            f"    p5 run intercept --motion {FIRST_RUN['motion']} --horizon {FIRST_RUN['horizon']} --trials {n}\n\n"
            f"prints for `{row}` a mean |error| of {v['mean_err_x']:.1f} px in x and {v['mean_err_y']:.1f} in y "
            f"(full-frame px; the thesis's {th[(row, 'mean_err_x')]:.2f} and {th[(row, 'mean_err_y')]:.2f} over its 100 "
            f"trials): the committed reference's first {n} trials of that row, since every trial's seed derives from "
            f"the run's seed and the trial's index. Another {n} trials of the row would give a mean within about "
            f"{v['se_x']:.0f} px (x) and {v['se_y']:.0f} px (y) of the reference row's (one standard error).\n")


def films_section(root: Path) -> list[str]:
    """The run's films (``root/films``, made by ``p5 reproduce`` as ``p5 record`` makes them)."""
    f = Path(root) / "films" / "films.csv"
    if not f.exists():
        return []
    films = pd.read_csv(f)
    text = ["## Films: one trial of each Table 4.2 motion and one grasp per target\n",
            "Each is the run's own trial 0 of its row, rerun with its seed and filmed at sim time (`p5 record`): the "
            "wrist camera's binary frames with the blob's centre crossed, beside an outside view.\n"]
    for r in films.itertuples():
        text.append(f"\n{r.experiment}, {r.row} (trial {r.trial}: {r.status}, {r.frames} frames at {r.fps:g}/s)\n\n"
                    f"![{r.film}](films/{r.film})\n")
    return text


def run_table(root: Path) -> str:
    """A plain-text table of the run in ``root``: experiment, trials, sim s, wall s, from
    each finished folder's manifest (the registry's, then the grasp sweep's)."""
    from .protocols import EXPERIMENTS

    root = Path(root)
    rows = [(n, read_manifest(root / n)) for n in [*EXPERIMENTS, "grasp-sweep"]
            if (root / n / "manifest.json").exists()]
    width = max([len("experiment")] + [len(n) for n, _ in rows])
    lines = [f"{'experiment':<{width}}  {'trials':>7}  {'sim s':>8}  {'wall s':>7}"]
    for n, m in rows:
        trials = sum(int(v) for v in m.get("counts_by_status", {}).values())
        sim, wall = m.get("sim_seconds", 0.0), m.get("wall_seconds", 0.0)
        lines.append(f"{n:<{width}}  {trials:>7}  {sim:>8.0f}  {wall:>7.0f}")
    return "\n".join(lines)


def _grasp_attempts(root: Path) -> int:
    f = Path(root) / "grasp" / "trials.csv"
    return len(pd.read_csv(f)) if f.exists() else 0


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
    if (root / "grasp-sweep" / "manifest.json").exists():
        extra += (f" The committed grasp speed sweep (`p5 reproduce --with-grasp-sweep`, made once) took "
                  f"{read_manifest(root / 'grasp-sweep')['wall_seconds'] / 60:.1f}.")
    if (root / "identify" / "manifest.json").exists():
        extra += (f" The committed `p5 identify` (`make identify`, run on its own) took "
                  f"{read_manifest(root / 'identify')['wall_s'] / 60:.1f}.")
    return (f"`make reproduce` runs all of them at the thesis's counts: the committed run's experiments took "
            f"{total / 60:.1f} minutes of wall time on {workers} workers ({(total - grasp) / 60:.1f} for the "
            f"thesis's experiments and the other extensions, {grasp / 60:.1f} for the "
            f"{_grasp_attempts(root)} grasps; the sum of "
            f"its manifests' wall seconds).{extra}\n")
