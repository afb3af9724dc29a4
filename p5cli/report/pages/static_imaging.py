"""REPORT.md's page of ``p5cli.protocols.static_imaging``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

from pathlib import Path


from ...lazy import lazy_module
from ...protocols.static_imaging import StaticImaging
from ..format import counts_line, fmt, num, pivot
from ..run import fitted_statistics
from ..studies import effects_sentence
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


@page(StaticImaging)
class StaticImagingPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        comp = pd.read_csv(folder / "comparison.csv")
        text = pivot(comp[comp.quantity.str.startswith("std")], fitted_statistics(root)) + counts_line(folder)
        m = pd.read_csv(folder / "methods.csv")
        m = m[m.row == "average"][["method", "std_x", "std_y", "std_R"]]
        return text + ("\nEvery centre method on the same frames (average of the runs' sigma, zoomed px):\n\n"
                       "| method | std_x | std_y | std_R |\n|---|---|---|---|\n"
                       + "\n".join(f"| {r.method} | {fmt(r.std_x)} | {fmt(r.std_y)} | {fmt(r.std_R)} |"
                                   for r in m.itertuples()) + "\n")

    def why(self, exp, folder: Path, root: Path) -> str:
        comp = pd.read_csv(folder / "comparison.csv").set_index(["row", "quantity"])
        s = pd.read_csv(folder / "summary.csv").set_index("row").drop("average")
        m = pd.read_csv(folder / "methods.csv").query("row == 'average'").set_index("method")
        allan = pd.read_csv(folder / "allan.csv")
        held = allan[allan.series == "held"] if "series" in allan.columns else allan.iloc[:0]
        held = (held if len(held) else allan).groupby("tau_s").allan_dev_px.mean()
        noisiest = m.std_x.idxmax()
        avg = [comp.loc[("average", q)] for q in ("std_x", "std_y", "std_R")]
        a = pd.read_csv(folder / "summary.csv").set_index("row").loc["average"]
        bursts = (f"Within a three-image burst (the interception's timing) the still disk's sub-pixel centroid has a "
                  f"second difference of {a.d2_rms_x:.2g} x, {a.d2_rms_y:.2g} y zoomed px RMS, and its INTEGER "
                  f"cross-hairs centre one that is non-zero in {a.events_x:.0%} (x) and {a.events_y:.0%} (y) of the "
                  f"bursts: the events the thesis's estimator multiplies by T/dT, which its Table 4.2 allows in "
                  f"about one look in a hundred. " if "d2_rms_x" in a.index and a.bursts > 0 else "")
        return (f"The average sigmas are {', '.join(num(a.ratio) for a in avg)} times the thesis's (x, y, R). "
                f"sigma_y < sigma_x in {int((s.std_y < s.std_x).sum())} of {len(s)} runs (the thesis: in every run). "
                f"The held pose's time structure (its sub-pixel centroid's Allan deviation, both axes' mean): "
                + held_sentence(held) + bursts
                + f"Of the centre methods on the same frames, {noisiest} is the noisiest "
                f"(sigma_x {m.std_x.max():.3g} against {m.std_x.min():.3g}); the thesis dropped the turtle for its "
                f"noise. "
                + effects_sentence(root, folder, exp.name, lambda row, q: row == "average" and q != "std_R",
                                   "the average sigma_x and sigma_y", unit="zoomed px"))


def held_sentence(held) -> str:
    """The held pose's Allan deviation in words: at its first and last averaging time, and
    at its largest when that is neither (a series by averaging time, s)."""
    first, last, top = held.index[0], held.index[-1], held.idxmax()
    parts = [f"{held.iloc[0]:.2g} zoomed px at {first:.2g} s"]
    if top not in (first, last):
        parts.append(f"{held.max():.2g} at its largest ({top:.3g} s)")
    if last != first:
        parts.append(f"{held.iloc[-1]:.2g} at {last:.3g} s" + (" (its largest)" if top == last else ""))
    return ", ".join(parts) + ". "
