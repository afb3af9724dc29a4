"""REPORT.md's page of ``p5cli.protocols.intercept``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from ...lazy import lazy_module
from ...names import Table42Row
from ...protocols.intercept import Intercept
from ...protocols.intercept.table import event_free
from ...reference import thesis_tables
from ..format import fmt, num
from ..studies import effects_sentence
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


def _span(values) -> str:
    v = [x for x in values if np.isfinite(x)]
    if not v:
        return "n/a"
    lo, hi = num(min(v)), num(max(v))
    return lo if lo == hi else f"{lo}-{hi}"


def _T(row: str) -> str:
    """A Table 4.2 row's horizon as the table writes it: ``T=5``."""
    return f"T={Table42Row.parse(row).horizon_s:g}"


def _is(row: str, motion: str, axis: str | None = None) -> bool:
    """Whether ``row`` is a Table 4.2 row of ``motion`` (and, for a linear one, ``axis``)."""
    r = Table42Row.maybe(row)
    return r is not None and r.motion == motion and (axis is None or r.axis == axis)


def intercept_why(folder: Path, root: Path | None = None) -> str:
    """Table 4.2's differences in words, from the run's comparison and trials: the ratio
    to the thesis on each axis, the inactive axis against the active one (the thesis's
    own observation), the signed lead along the motion, and the circle's size; then what
    moves them most, from ``root/sensitivity`` when that holds a sensitivity run of the
    same plant."""
    root = Path(folder).parent if root is None else Path(root)
    name = Path(folder).name
    comp = pd.read_csv(folder / "comparison.csv").set_index(["row", "quantity"])
    trials = pd.read_csv(folder / "trials.csv")
    ok = trials[trials.status == "ok"]
    parts = []
    for axis, other in (("y", "x"), ("x", "y")):
        rows = [r for r in dict.fromkeys(comp.index.get_level_values(0)) if _is(r, "linear", axis)]
        if not rows:
            continue
        act = [comp.loc[(r, f"mean_err_{axis}")] for r in rows]
        ina = [comp.loc[(r, f"mean_err_{other}")] for r in rows]
        std = [comp.loc[(r, q)].ratio for r in rows for q in ("std_x", "std_y")]
        g = ok[ok.axis == axis]
        lead = (g[f"err_{axis}"] * g.direction_px).groupby(g.row, sort=False).mean()
        word = "lags behind" if lead.mean() > 0 else "leads"
        free = event_free(g)
        events = ""
        if len(g) and "d2_x" in g:
            ef_act = [free[f"mean_err_{axis}"].get(r, math.nan) / a.thesis for r, a in zip(rows, act)]
            ef_ina = [free[f"mean_err_{other}"].get(r, math.nan) / i.thesis for r, i in zip(rows, ina)]
            events = (f"On the {int(free.n.sum())} of {len(g)} looks without an event (INTEGER centres whose "
                      f"second difference is zero on both axes, the looks the thesis mostly had) the active axis is "
                      f"{_span(ef_act)} and the inactive {_span(ef_ina)} times the thesis's mean. ")
        parts.append(
            f"Linear {axis}: the active axis is {_span([a.ratio for a in act])} times the thesis's over "
            f"{_T(rows[0])} to {_T(rows[-1])}; on average the laser {word} the disk by "
            f"{_span(abs(lead))} px along the motion (the signed error). The inactive axis is "
            f"{_span([i.simulated / a.simulated for i, a in zip(ina, act)])} of the active one (thesis: "
            f"{_span([i.thesis / a.thesis for i, a in zip(ina, act)])}), {_span([i.ratio for i in ina])} times the "
            f"thesis's; the standard deviations are {_span(std)} times the thesis's. " + events + effects_sentence(
                root, folder, name, lambda row, q, a=axis, o=other: _is(row, "linear", a)
                and q == f"mean_err_{o}", f"the inactive {other} error of the linear {axis} rows"))
    rows = [r for r in dict.fromkeys(comp.index.get_level_values(0)) if _is(r, "circular")]
    if rows:
        mag = [math.hypot(comp.loc[(r, "mean_err_x")].simulated, comp.loc[(r, "mean_err_y")].simulated) for r in rows]
        th = [math.hypot(comp.loc[(r, "mean_err_x")].thesis, comp.loc[(r, "mean_err_y")].thesis) for r in rows]
        parts.append(f"Circular: the mean error's magnitude is {_span([m / t for m, t in zip(mag, th)])} times the "
                     f"thesis's over {_T(rows[0])} to {_T(rows[-1])} ({mag[0]:.0f} px against "
                     f"{th[0]:.0f} at the shortest T); a linear predictor on the circle misses by the circle's "
                     f"curvature over the look and the horizon. " + effects_sentence(
                         root, folder, name, lambda row, q: _is(row, "circular") and q.startswith("mean_err"),
                         "the circular rows' mean |error|"))
    return " ".join(parts)


def events_table(folder: Path) -> str:
    """REPORT.md's lines beside the means: per row and axis the event fraction (looks whose
    INTEGER centres have a non-zero second difference), the median |error| beside the mean,
    the mean |error| of the looks without an event (on either axis) beside the thesis's
    mean, and the share of loops that took the catch-up block."""
    s = pd.read_csv(Path(folder) / "summary.csv")
    if "events_x" not in s:
        return ""
    free = event_free(pd.read_csv(Path(folder) / "trials.csv"))
    th = thesis_tables().set_index(["row", "quantity"]).value
    lines = ["\nEvents (the look's INTEGER second difference non-zero: the estimator multiplies it by T/dT), "
             "medians beside the means, and the looks without an event (on either axis: their count, their mean "
             "|error| beside the thesis's mean) (full-frame px):\n",
             "| row | events x | events y | median / mean x | median / mean y | event-free looks | "
             "event-free mean / thesis x | event-free mean / thesis y | catch-up |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in s.itertuples():
        n = int(free.n.get(r.row, 0))
        ef = {a: free[f"mean_err_{a}"].get(r.row, math.nan) for a in ("x", "y")}
        lines.append(f"| {r.row} | {fmt(r.events_x)} | {fmt(r.events_y)} | {fmt(r.median_err_x)} / "
                     f"{fmt(r.mean_err_x)} | {fmt(r.median_err_y)} / {fmt(r.mean_err_y)} | {n} | "
                     + " | ".join(f"{fmt(ef[a])} / {fmt(th.get((r.row, f'mean_err_{a}'), math.nan))}"
                                  for a in ("x", "y")) + f" | {fmt(r.catch_up)} |")
    return "\n".join(lines) + "\n"


#: What each estimator's trials ran, for REPORT.md.
READINGS = {"thesis": "the listing as it ran: INTEGER zoomed cross-hairs centres, the change test (change_px = "
                      "{change_px}, illegible in the scan), the estimate's INTEGER arithmetic in zoomed px, then the "
                      "P vector's full-frame px; a still object goes to the catch-up mode (PREV from home)",
            "thesis-text": "the thesis's equations in floating point on the half-pixel cross-hairs centres, the "
                           "catch-up guard against home"}


def reading_line(folder: Path) -> str:
    """One line naming the estimator and the reading of the listing that made the table."""
    s = json.loads((Path(folder) / "manifest.json").read_text()).get("settings", {})
    est = s.get("estimator", "")
    text = READINGS.get(est, "a predictor beyond the thesis on the half-pixel centres")
    return f"_Estimator `{est}`: {text.format(change_px=s.get('change_px', '?'))}._\n\n"


@page(Intercept)
class InterceptPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        return reading_line(folder) + super().body(exp, folder, root) + events_table(folder)

    def why(self, exp, folder: Path, root: Path) -> str:
        return intercept_why(folder, root)
