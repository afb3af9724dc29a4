"""REPORT.md's page of ``p5cli.protocols.compare_estimators``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

from pathlib import Path

from ...estimation.predictors import CIRCLE, CIRCLE_MISFIT
from ...lazy import lazy_module
from ...protocols.compare_estimators import CompareEstimators, FIXED
from ...protocols.intercept import ORACLE
from ...protocols.intercept.trial import LOOK_ONLY
from ..format import fmt, num
from .base import Page, page

np = lazy_module("numpy", __name__, "np")
pd = lazy_module("pandas", __name__, "pd")

def _cells(t: pd.DataFrame) -> pd.DataFrame:
    return t.assign(col=[f"{r.motion} T={r.horizon:g} n={r.images}" for r in t.itertuples()])


@page(CompareEstimators)
class CompareEstimatorsPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        t = _cells(pd.read_csv(folder / "estimators.csv"))
        cols = list(dict.fromkeys(t.col))
        lines = ["| estimator | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
        for est, g in t.groupby("estimator", sort=False):
            g = g.set_index("col")
            lines.append(f"| {est} | " + " | ".join(
                f"{fmt(g.at[c, 'pred_rms'])} ({fmt(g.at[c, 'pred_efficiency'])})" if c in g.index else ""
                for c in cols) + " |")
        b = t[t.centres == "fractional"].groupby("col", sort=False).agg(
            bound=("bound_pred", "first"), family=("bound_family", "first"), white=("bound_white", "first"))
        lines.append("| bound (family) | " + " | ".join(f"{fmt(b.at[c, 'bound'])} ({b.at[c, 'family']})"
                                                       for c in cols) + " |")
        lines.append("| white-noise bound | " + " | ".join(fmt(b.at[c, "white"]) for c in cols) + " |")
        return ("RMS |predicted - true| (full-frame px; in brackets the efficiency, RMS / bound; the thesis's "
                "estimator is held to the bound of its INTEGER centres):\n\n" + "\n".join(lines) + "\n")

    def why(self, exp, folder: Path, root: Path) -> str:
        t = _cells(pd.read_csv(folder / "estimators.csv"))
        pred = t[t.estimator != ORACLE]
        valid = pred[pred.bound_note.isna() | (pred.bound_note == "")]
        beaten = valid[valid.pred_efficiency_high < 1]
        final = valid[valid.efficiency.notna()]
        final_beaten = final[final.efficiency_high < 1]
        fixed = pred[pred.estimator.isin(FIXED)]
        best_fixed = fixed.groupby("col").pred_rms.min()
        best = pred.groupby("col").pred_efficiency.min()
        parts = [
            "Not a thesis table: every predictor on the same trials, with the bound of what a predictor of the "
            "models considered (a line, a parabola, a circle) can do under the noise the plant makes, measured "
            f"by `p5 look-noise` ({_looks(t)} moving looks of the same plant and none of these trials: each "
            "image's error against the calibrated pixel of the disk's true place). The final error's bound adds "
            "the final error of the same trial with the arm sent to that place (`truth`), jointly with its look's "
            "errors, so from the cell's own trials. The white-"
            f"noise bound of Table 4.1's scatter is {_span(t.bound_white / t.bound_pred.where(t.bound_pred > 0))} "
            "times this one: most of a look's error is common to its images (where the settle left the arm), "
            "which moves a prediction once rather than every velocity estimate."
            + _gross(t),
            f"The prediction's own error: {len(beaten)} of {len(valid)} cells with a bound beat it beyond their "
            f"95% interval{_which(beaten)}; the best predictor of a cell is within {_ratio(best.max())} times the "
            f"bound ({_span(best, _ratio)} over the {len(best)} cells)." + _own(t)
            + " The final error (RMS over the trials the final "
            f"snap measured, against the bound with the arm's and the snap's own error, what their look shares "
            f"of it taken off): {len(final_beaten)} of {len(final)} cells beat it beyond their interval"
            f"{_which(final_beaten)}; {len(pred) - len(pred[pred.efficiency.notna()])} cells have a final snap that "
            "lost the disk, where the RMS of the rest leaves the largest errors out and no efficiency is given.",
        ]
        notes = pred[~pred.index.isin(valid.index)]
        if len(notes):
            below = notes[notes.pred_efficiency < 1]
            beyond = notes[notes.pred_efficiency_high < 1]
            parts.append(f"In the {notes.col.nunique()} cells of a 3-image look of the circle the look does not "
                         "identify a circle's rate, so the bound there is the line's and the parabola's (a circle "
                         "fit that falls back to a line when its radius is implausible mixes the families, which no "
                         f"single family's bound bounds): {len(below)} of {len(notes)} predictors lie below it, "
                         f"{len(beyond)} beyond their interval{_which(beyond)}.")
        trials = pd.read_csv(folder / "trials.csv") if (folder / "trials.csv").exists() else None
        ratios = pd.read_csv(folder / "ratios.csv") if (folder / "ratios.csv").exists() else None
        for name in ("select", "imm"):
            g = pred[pred.estimator == name].set_index("col")
            if len(g):
                ratio = g.pred_rms / best_fixed.reindex(g.index)
                parts.append(f"`{name}` against the best fixed model of each cell: {_span(ratio, _ratio)} times "
                             f"(worst {ratio.idxmax()}{_interval(ratios, name, ratio.idxmax())})."
                             + _per_motion(ratios, name) + _misses(name, ratios)
                             + (_choices(trials) if name == "select" else ""))
        return " ".join(p for p in [parts[0], _scored(t, trials)] + parts[1:] if p)


def _scored(t: pd.DataFrame, trials) -> str:
    """How many looks score a cell's predictions, how many of them moved the arm, and which
    trial indices the looks alone are (trials.csv's ``look-only`` records)."""
    p = t[t.estimator != ORACLE]
    if "pred_trials" not in p or p.empty or p.pred_trials.max() <= p.trials.max():
        return ""
    alone = trials[trials.status == LOOK_ONLY].trial if trials is not None else pd.Series(dtype=int)
    which = f" (trials {int(alone.min())} to {int(alone.max())})" if len(alone) else ""
    return (f"Each cell's predictions are scored on up to {int(p.pred_trials.max())} looks: the first "
            f"{int(p.trials.max())} are the trials that moved the arm (the final error's), the rest looks "
            f"alone{which}, every predictor on the same images.")


def _interval(ratios, name: str, col: str) -> str:
    """The paired bootstrap interval of ``name``'s ratio in the cell labelled ``col``."""
    if ratios is None:
        return ""
    r = _cells(ratios[(ratios.predictor == name) & (ratios.images > 0)])
    row = r[r.col == col]
    return "" if row.empty else f", 95% interval {_ratio(row.ratio_low.iloc[0])} to {_ratio(row.ratio_high.iloc[0])}"


def _per_motion(ratios, name: str) -> str:
    """``name``'s ratio per motion over its cells (ratios.csv), with its interval."""
    if ratios is None:
        return ""
    m = ratios[(ratios.predictor == name) & (ratios.images == 0)]
    if m.empty:
        return ""
    return (" Per motion, every error in units of its cell's best fixed RMS: " + "; ".join(
        f"{r.motion} {_ratio(r.ratio)} ({_ratio(r.ratio_low)} to {_ratio(r.ratio_high)})" for r in m.itertuples())
        + " (95% intervals of a paired bootstrap over the looks).")


def _looks(t: pd.DataFrame) -> str:
    """How many look-noise looks the prediction bounds' moments come from."""
    n = t.bound_looks[t.bound_looks > 0] if "bound_looks" in t else pd.Series(dtype=float)
    return "n/a" if n.empty else (f"{int(n.min())}" if n.min() == n.max() else f"{int(n.min())} to {int(n.max())}")


def _own(t: pd.DataFrame) -> str:
    """The bound from each cell's own looks beside the one from the look-noise run's."""
    if "bound_pred_own" not in t:
        return ""
    b = t[(t.centres == "fractional") & (t.estimator != ORACLE)].groupby("col").first()
    ratio = (b.bound_pred_own / b.bound_pred).dropna()
    if ratio.empty:
        return ""
    by = {n: ratio[b.images.reindex(ratio.index) == n] for n in sorted(b.images.unique())}
    return (" The same bound from each cell's own trials' looks (`bound_pred_own`), whose weights are fitted to "
            "the very errors they are scored on, is " + "; ".join(
                f"{_span(r, _ratio)} times it with {n} images (median {_ratio(r.median())})" for n, r in by.items()
                if len(r))
            + ": low by the sample's chance, more so the more moments a look has, which is why the bound takes "
              "the look-noise run's moments.")


def _misses(name: str, ratios) -> str:
    """Where ``name`` is beyond 1.1 times the best fixed model: the worst look of each such
    cell (ratios.csv's ``worst_*``: its part of the cell's excess, and whether a hold
    correction began during it)."""
    if ratios is None or "worst_trial" not in ratios:
        return ""
    over = _cells(ratios[(ratios.predictor == name) & (ratios.images > 0) & (ratios.ratio > 1.1)])
    if over.empty:
        return ""
    held = int(over.worst_correction.astype(bool).sum())
    return (f" Beyond 1.1 in {len(over)} cell{'s' if len(over) > 1 else ''}; the worst look of each ("
            + "; ".join(f"{r.col}: trial {int(r.worst_trial)}, {100 * r.worst_share:.0f}% of the cell's excess"
                        for r in over.itertuples())
            + f") had a hold correction begin during it in {held} of {len(over)} (a correction's jolt and the step "
              "it gives the held pose bend a look's centres, docs/experiments.md).")


def _choices(trials) -> str:
    """What the selector took on the looks long enough to weigh a circle, per motion kind
    (trials.csv's branch: "estimate " and its choice)."""
    if trials is None or "branch" not in trials:
        return ""
    keys = ["motion", "axis", "horizon", "images", "trial"]
    keyed = trials.assign(miss=np.hypot(trials.pred_x - trials.true_x, trials.pred_y - trials.true_y),
                          axis=trials.axis.fillna(""))
    sel = keyed[(keyed.estimator == "select") & (keyed.images >= 5)
                & keyed.branch.astype(str).str.startswith("estimate ")]
    if sel.empty:
        return ""
    sel = sel.assign(kind=np.where(sel.motion == "circular", "circle", "line"),
                     choice=sel.branch.str.removeprefix("estimate "))
    miss = keyed.set_index(keys + ["estimator"]).miss.unstack("estimator")
    out = []
    for kind, g in sel.groupby("kind", sort=False):
        n = g.choice.value_counts()
        text = (f"of the {len(g)} looks of a {kind}, it took the circle on {n.get(CIRCLE, 0)} and refused it for "
                f"its misfit on {n.get(CIRCLE_MISFIT, 0)}")
        refused = g[g.choice == CIRCLE_MISFIT]
        if len(refused) and "circle" in miss:
            circle = miss.circle.reindex(pd.MultiIndex.from_frame(refused[keys]))
            text += (" (there it missed by " + ", ".join(f"{num(a)}" for a in refused.miss)
                     + " px where the circle fit missed by " + ", ".join(f"{num(b)}" for b in circle) + ")")
        out.append(text)
    return (f" The selector's choice on its looks of {'/'.join(map(str, sorted(sel.images.unique())))} images "
            "(each record's `branch`): "
            + "; ".join(out) + ".")


def _gross(t: pd.DataFrame) -> str:
    """What the bound's oracle left out: the trials whose look held a gross image."""
    if "gross_looks" not in t:
        return ""
    g = t[(t.estimator == ORACLE) & (t.gross_looks > 0)]
    if g.empty:
        return (" No trial's look held a gross image (a jolt of the camera mount after a hold correction, "
                "docs/experiments.md).")
    return (f" {int(g.gross_looks.sum())} of the truth branch's {int(t[t.estimator == ORACLE].trials.sum())} looks "
            "held a gross image (a jolt of the camera mount after a hold correction, docs/experiments.md: "
            + ", ".join(f"{int(r.gross_looks)} in {r.col}" for r in g.itertuples())
            + "); the bound is an oracle's that leaves them out, and every fitted predictor has a gate that "
              "looks for one in a look of 6 images or more.")


def _span(v, form=num) -> str:
    v = pd.Series(v).dropna()
    return "n/a" if v.empty else f"{form(v.min())} to {form(v.max())}"


def _ratio(v: float) -> str:
    """A ratio held to a goal (1.1, 1.2): two decimals, so that 1.23 does not read as 1.2."""
    return "n/a" if not np.isfinite(v) else f"{v:.2f}"


def _which(rows: pd.DataFrame, lead: str = ": ") -> str:
    if rows.empty:
        return ""
    return lead + ", ".join(f"{r.estimator} {r.col} ({num(r.pred_efficiency)})" for r in rows.itertuples())
