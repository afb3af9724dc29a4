"""REPORT.md's page of ``p5cli.protocols.compare_estimators``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

from pathlib import Path


from ...lazy import lazy_module
from ...protocols.compare_estimators import CompareEstimators
from ..format import fmt
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


@page(CompareEstimators)
class CompareEstimatorsPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        t = pd.read_csv(folder / "estimators.csv")
        t = t.assign(col=[f"{r.motion} T={r.horizon:g} n={r.images}" for r in t.itertuples()])
        cols = list(dict.fromkeys(t.col))
        lines = ["| estimator | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
        for est, g in t.groupby("estimator", sort=False):
            g = g.set_index("col")
            lines.append(f"| {est} | " + " | ".join(
                f"{fmt(g.at[c, 'mean_err'])} ({fmt(g.at[c, 'efficiency'])})" if c in g.index else ""
                for c in cols) + " |")
        b = t.groupby("col", sort=False).agg(bound=("bound", "first"), short=("bound_short", "first"))
        lines.append("| bound (bound_short) | " + " | ".join(
            f"{fmt(b.at[c, 'bound'])} ({fmt(b.at[c, 'short'])})" for c in cols) + " |")
        return "Mean |error| (efficiency = RMS error / bound):\n\n" + "\n".join(lines) + "\n"

    def why(self, exp, folder: Path, root: Path) -> str:
        t = pd.read_csv(folder / "estimators.csv")
        below = t[t.efficiency < 1]
        best = t.loc[t.groupby(["motion", "horizon", "images"]).mean_err.idxmin()]
        wins = best.estimator.value_counts()
        return (f"Not a thesis table: every predictor on the same trials beside the Cramer-Rao bound for white "
                f"centre noise. The lowest mean error in a cell goes to "
                f"{', '.join(f'{e} ({n})' for e, n in wins.items())} of {len(best)} cells. {len(below)} of "
                f"{len(t)} cells have an efficiency below 1 against `bound`: there the scatter is not white, its "
                f"slow part being common to a look (bound_short uses the fast part alone).")
