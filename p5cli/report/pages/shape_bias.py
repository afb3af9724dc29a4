"""REPORT.md's page of ``p5cli.protocols.shape_bias``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

from pathlib import Path


from ...lazy import lazy_module
from ...protocols.shape_bias import ShapeBias
from ..format import table
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


@page(ShapeBias)
class ShapeBiasPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        return table(pd.read_csv(folder / "summary.csv"), drop=("shape", "method", "seed"))

    def why(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv")
        worst = s.loc[s.off_moments.idxmax()]
        turtle = s[s.method == "turtle"].off_moments.max()
        return (f"The cross-hairs take chord midpoints, the centre only of shapes symmetric about the chords: the "
                f"largest departure from the area centroid is {worst.off_moments:.2g} zoomed px ({worst.method} on "
                f"the {worst['shape']}), while the turtle's boundary centroid stays within {turtle:.2g} px of it on "
                f"every shape. The common offset of all methods from the pinhole truth is the camera's pose, not the "
                f"methods.")
