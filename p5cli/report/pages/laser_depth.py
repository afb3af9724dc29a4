"""REPORT.md's page of ``p5cli.protocols.laser_depth``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...lazy import lazy_module
from ...protocols.laser_depth import LaserDepth
from ...output import read_manifest
from ..format import table
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


@page(LaserDepth)
class LaserDepthPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        return table(pd.read_csv(folder / "summary.csv"))

    def why(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv")
        man = read_manifest(folder)
        k = np.mean([d["k"] for d in man["depth_calibration"]])
        z = man["settings"]["standoff_cm"] - man["spec"]["mount"]["drop_cm"]
        return (f"The spot's image column shifts as f b / Z with the range Z; two snaps at known heights calibrate "
                f"it (here {k / z ** 2:.2g} full-frame px per cm of height at the working range); the spot maps "
                f"the surface ahead of the camera and each move commands the standoff above the mapped height. "
                f"The height error's RMS is {', '.join(f'{v:.2g}' for v in s.height_error_rms_cm)} cm and the "
                f"standoff's worst error {', '.join(f'{v:.2g}' for v in s.standoff_error_max_cm)} cm "
                f"({', '.join(s.row)}): the spot's sub-pixel centre, and the spot straddling an edge.")
