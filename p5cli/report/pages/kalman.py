"""REPORT.md's page of ``p5cli.protocols.kalman``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

from pathlib import Path


from ...lazy import lazy_module
from ...protocols.kalman import Kalman
from ..format import counts_line, num
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


@page(Kalman)
class KalmanPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        return ("_The thesis gives these as figures only; the numbers behind the plots are in the CSVs._\n"
                + counts_line(folder))

    def why(self, exp, folder: Path, root: Path) -> str:
        f = pd.read_csv(folder / "figure-4.1.csv").dropna(subset=["var_x_px2", "var_y_px2"])
        ratio = (f[["var_x_px2", "var_y_px2"]].min(axis=1) / f.filter_var_px2)
        return (f"Fig 4.1's filter is the best linear estimate from the same three images and the static scatter; "
                f"the system's variance is {num(ratio.min())}-{num(ratio.max())} times it over T = "
                f"{f.prediction_time_s.min():g}-{f.prediction_time_s.max():g} s (the smaller of X and Y), the "
                f"second-difference noise of Table 4.2 and the plant's slow motion added to the centre noise.")
