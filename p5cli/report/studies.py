"""REPORT.md's sections on the studies' results: the sensitivity (``p5 sensitivity``) and
the identification (``p5 identify``), from their folders."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..lazy import lazy_module
from ..names import Statistic, Table42Row
from ..output import read_manifest
from ..plant.spec import same_plant
from ..protocols import of_table
from ..provenance import wall_seconds
from ..sensitivity import axis_role, top_effects
from .format import fmt, num
from .run import run_spec

pd = lazy_module("pandas", __name__, "pd")


def _motion(row: str) -> str | None:
    """A Table 4.2 row's motion (``linear``, ``circular``), None for another table's row."""
    r = Table42Row.maybe(row)
    return r.motion if r else None


#: REPORT.md's groups of thesis statistics for the sensitivity summary: label, the thesis's
#: table, which (row, quantity) of it.
SENSITIVITY_GROUPS = (
    ("Table 4.1 average sigmas", "4.1", lambda row, q: True),
    ("repeatability sigmas", "repeatability", lambda row, q: q in ("std_x", "std_y")),
    ("robot move time", "timing", lambda row, q: q == "robot_move_time"),
    ("Table 4.2 linear, active axis mean |error|", "4.2", lambda row, q: axis_role(row, q) == "active"),
    ("Table 4.2 linear, inactive axis mean |error|", "4.2", lambda row, q: axis_role(row, q) == "inactive"),
    ("Table 4.2 linear, standard deviations", "4.2", lambda row, q: _motion(row) == "linear" and q.startswith("std")),
    ("Table 4.2 circular, mean |error|", "4.2", lambda row, q: _motion(row) == "circular" and q.startswith("mean_err")),
)


def sensitivity_section(root: Path) -> list[str]:
    """REPORT.md's "what moves what" section from ``root/sensitivity`` (none without it):
    per group of statistics the three parameters of largest mean mu*, and the heat map."""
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
             f"(common random numbers); wall {wall_seconds(man) / 60:.1f} min. mu* is the mean absolute change of "
             "the statistic (its unit) per step of a factor across its range; sigma, its spread (nonlinearity "
             "or interaction). Per group, the three parameters of largest mean mu*:\n",
             "| statistics | largest | second | third |", "|---|---|---|---|"]
    for label, table_id, select in SENSITIVITY_GROUPS:
        names = {e.name for e in of_table(table_id)}
        stats = [str(st) for st in map(Statistic.parse, effects.statistic.unique())
                 if st.experiment in names and select(st.row, st.quantity)]
        if not stats:
            continue
        top = top_effects(effects, stats, 3)
        cells = [f"{r.parameter.split('.', 1)[1]} ({num(r.mu_star)}, sigma {num(r.sigma)})" for r in top.itertuples()]
        lines.append(f"| {label} | " + " | ".join(cells + [""] * (3 - len(cells))) + " |")
    lines += _left_out(d, effects)
    lines.append("\n![effects.png](sensitivity/effects.png)\n")
    return ["\n".join(lines) + "\n"]


def _left_out(d: Path, effects: pd.DataFrame) -> list[str]:
    """A line naming the statistics values.csv has but effects.csv lacks: at some point of
    the design they have no value, so no complete one-at-a-time path gives their effects."""
    if not (d / "values.csv").exists():
        return []
    values = pd.read_csv(d / "values.csv")
    missing = [c for c in values.columns if c != "point" and c not in set(effects.statistic)]
    if not missing:
        return []
    stats = [Statistic.parse(s) for s in missing]
    rows = list(dict.fromkeys(f"{st.experiment} {st.row}" for st in stats))
    n_stat = len(values.columns) - 1
    return [f"\n{len(missing)} of the {n_stat} statistics the points give have no value at some point of the design, "
            f"so no effects: a row with no measured trial there (lost, unreachable, or late: its calculation and "
            f"move outlasting T) or a single one (no standard deviation). Their rows: {', '.join(rows)}."]


#: The agreement aimed at on the held-out rows: a ratio simulated / thesis within these.
GOAL_RATIO = (0.5, 2.0)


def _plant_of_run(root: Path, man: dict) -> str:
    """Which of the identification's two plants (its manifest ``man``) made the run in
    ``root`` (its experiments' plant), in words."""
    spec = run_spec(root)
    if same_plant(spec, man["identified_spec"]):
        return "identified"
    if same_plant(spec, man["spec"]):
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
             f"best, candidate {man['best_candidate']}; {wall_seconds(man) / 60:.1f} min). Everything else is a "
             f"prediction (*held out*). Both plants ran every experiment at the identification's held-out counts "
             f"({hc['intercept_trials']} trials per Table 4.2 row, {hc['repeatability_trials']} repeatability "
             f"trials, {hc['static_measurements']} measurements per Table 4.1 run); this run "
             f"({'the identified plant' if which == 'identified' else 'the documented plant' if which == 'documented' else 'another plant'}"
             f") at its own counts. Cells: simulated (ratio to the thesis).\n",
             "| statistic | role | thesis | documented plant | identified plant | this run |",
             "|---|---|---|---|---|---|"]
    table_41 = {e.name for e in of_table("4.1")}
    for r in both.itertuples():
        if r.experiment in table_41 and r.row != "average":
            continue  # the per-run sigmas are summarised by the claims and Table 4.1's own section
        role = "**train**" if r.role == "train" else "*held out*"
        t = this.get((r.experiment, r.row, r.quantity))
        cell = (lambda v: f"{fmt(v)} ({fmt(v / r.thesis)})" if pd.notna(v) and r.thesis else fmt(v))
        bound = isinstance(getattr(r, "bound", ""), str) and getattr(r, "bound", "") == "at most"
        thesis_cell = f"at most {fmt(r.thesis)} (implied)" if bound else fmt(r.thesis)
        lines.append(f"| {r.experiment}: {r.row} {r.quantity} | {role} | {thesis_cell} | {cell(r.documented)} | "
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
    lines.append("\n" + fresh_sentence(d, man) + unreached_sentence(root, held) + "\n")
    lines.append("![convergence.png](identify/convergence.png)\n")
    return ["\n".join(lines) + "\n"]


def fresh_sentence(d: Path, man: dict) -> str:
    """How the fit's candidates were scored (seeds per candidate, samplers) and, where the
    fit ran them (fresh.csv), the best candidate's and the runner-up's losses on seeds no
    candidate saw beside their fit-time losses ("" for a fit that predates them)."""
    reps, samplers = man.get("replicates", 1), man.get("samplers", ["tpe"])
    text = (f"Each candidate ran on {reps} seed{'s' if reps > 1 else ''} common to every candidate"
            + (", its loss their mean" if reps > 1 else "") + "; "
            + ("samplers " + ", ".join(f"{n} (best {num(v)})" for n, v in man.get("sampler_best", {}).items())
               if len(samplers) > 1 else f"one sampler, {samplers[0]}") + ". ")
    f = d / "fresh.csv"
    if not f.exists():
        return text
    for r in pd.read_csv(f).itertuples():
        text += (f"The {r.role} (candidate {r.candidate}) on {len([c for c in r._fields if c.startswith('fresh_seed')])} "
                 f"fresh seeds: loss {num(r.fresh_mean)} (sd {num(r.fresh_sd)}) against {num(r.fit_loss)} "
                 f"(sd {num(r.fit_loss_sd)}) at fit time. ")
    return text


def unreached_sentence(root: Path, held: pd.DataFrame) -> str:
    """Which held-out Table 4.2 means the identified plant leaves outside the goal ratio, and
    for each whether any of the sensitivity's points (spread over every admissible range)
    reached the thesis's value at all."""
    t42 = held[held.row.map(lambda r: Table42Row.maybe(r) is not None) & held.quantity.str.startswith("mean_err")]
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
        stat = str(Statistic(r.experiment, r.row, r.quantity))
        text = f"{r.row} {r.quantity} {fmt(r.simulated)} against {fmt(r.thesis)}"
        if values is not None and stat in values:
            v = values[stat].dropna()
            reach = ("so some admissible plant reaches it alone (the fit, weighing the training rows together, "
                     "did not)") if v.min() <= r.thesis <= v.max() else \
                "so no admissible plant the sensitivity tried reaches it"
            text += f" (over the sensitivity's {len(v)} points {fmt(v.min())} to {fmt(v.max())}, {reach})"
        parts.append(text)
    return head + " Outside: " + "; ".join(parts) + "."


def effects_sentence(root: Path, folder: Path, experiment: str, select, what: str, n: int = 3,
                     unit: str = "px") -> str:
    """A sentence naming the ``n`` parameters with the largest mean mu* on the statistics of
    ``experiment`` that ``select(row, quantity)`` picks (mu* in ``unit``), from
    ``root/sensitivity``'s effects.csv; what to run instead when there is none, or when it was measured around
    another plant than the one of ``folder``'s run."""
    d = Path(root) / "sensitivity"
    if not (d / "effects.csv").exists():
        return ("Which open parameter moves these numbers is not measured in this folder "
                "(`p5 reproduce --with-sensitivity` measures it).")
    man = json.loads((d / "manifest.json").read_text())
    run_spec = json.loads((Path(folder) / "manifest.json").read_text()).get("spec")
    if not same_plant(run_spec, man.get("spec")):
        return "The sensitivity in this folder was measured around another plant than this run's; it is not quoted."
    effects = pd.read_csv(d / "effects.csv")
    stats = [str(st) for st in map(Statistic.parse, effects.statistic.unique())
             if st.experiment == experiment and select(st.row, st.quantity)]
    if not stats:
        return ""
    top = top_effects(effects, stats, n)
    e = effects.iloc[0]
    parts = ", ".join(f"{r.parameter.split('.', 1)[1]} ({num(r.mu_star)})" for r in top.itertuples())
    se = effects[effects.statistic.isin(stats)].groupby("statistic").noise_se.first().mean() \
        if "noise_se" in effects else float("nan")
    noise = (f"; a row mean's standard error at these counts is {num(se)} px: a mu* below ~{num(1.4 * se)} px is "
             f"within the trials' own noise" if np.isfinite(se) else "")
    return (f"Over the open parameters' admissible ranges (Morris elementary effects, {int(e.points)} points of "
            f"{int(e.intercept_trials_per_row)} trials per row, common random numbers: results/sensitivity), "
            f"the largest effects on {what} are {parts} (mean mu*, {unit}{noise}).")


def speed_curve_section(root: Path) -> list[str]:
    """REPORT.md's section from ``root/speed-curve`` (none without it)."""
    f = Path(root) / "speed-curve" / "curve.csv"
    if not f.exists():
        return []
    c = pd.read_csv(f, dtype={"refused": str})
    c["refused"] = c.refused.fillna("")  # written on every line; "" reads back as NaN
    good = c[c.refused == ""]
    lines = ["## The linear rows against the speed\n",
             "The thesis's \"36 pixels/sec\" is a figure of a measurement, so the speed is identified inside "
             "[31.7, 36.5] px/s; here the linear rows run at each speed on the same plant and seed. The event "
             "fraction is the share of looks whose INTEGER centres have a non-zero second difference on that "
             "axis (the thesis's estimator multiplies it by T/dT).\n",
             "| speed px/s | row | axis | events | mean (thesis) | median | std (thesis) |\n|---|---|---|---|---|---|---|"]
    for r in good.itertuples():
        lines.append(f"| {r.speed_px_s:g} | {r.row} | {r.axis} ({r.role}) | {fmt(r.event_fraction)} | "
                     f"{fmt(r.mean_err)} ({fmt(r.thesis_mean_err)}) | {fmt(r.median_err)} | "
                     f"{fmt(r.std)} ({fmt(r.thesis_std)}) |")
    for r in c[c.refused != ""].itertuples():
        lines.append(f"| {r.speed_px_s:g} | refused: {r.refused} | | | | | |")
    if len(good):
        ev = good.groupby("speed_px_s").event_fraction.max()
        lines.append(f"\nThe largest event fraction of any row and axis is {fmt(ev.min())} at {ev.idxmin():g} px/s "
                     f"and {fmt(ev.max())} at {ev.idxmax():g} px/s.\n")
    lines.append("\n![speed-curve.png](speed-curve/speed-curve.png)\n")
    return lines
