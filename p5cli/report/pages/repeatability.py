"""REPORT.md's page of ``p5cli.protocols.repeatability``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

import math
from pathlib import Path


from ...lazy import lazy_module
from ...protocols.repeatability import ROW, Repeatability
from ...reference import thesis_value
from ..studies import effects_sentence
from ..format import num
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


@page(Repeatability)
class RepeatabilityPage(Page):
    def why(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv").iloc[0]
        tx, ty, tr = (thesis_value(exp.table, ROW, f"std_{q}") for q in ("x", "y", "r"))
        bound = math.sqrt(tx ** 2 + ty ** 2)
        return (f"The simulated sigma_x, sigma_y are {num(s.std_x / tx)} and {num(s.std_y / ty)} times the thesis's "
                f"({s.std_x:.2f}, {s.std_y:.2f} against {tx:g}, {ty:g} px). Where the arm stops is set by the end of "
                f"the move inside the CAMAC's count tolerance, the mount's ring-down before the snap and the gears' "
                f"dead bands; the thesis blames the P-5's end-of-move dynamics. "
                + effects_sentence(root, folder, exp.name, lambda row, q: q in ("std_x", "std_y"), "sigma_x and sigma_y",
                                   unit="full-frame px")
                + f" The thesis's sigma_r is read as {tr:g} px (the scan's \"35\" cannot be the spread of r given its "
                f"sigma_x and sigma_y: at most {bound:.1f} px); simulated {s.std_r:.2f}.")
