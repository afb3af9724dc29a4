"""REPORT.md's page of ``p5cli.protocols.look_noise``: the noise inside a look, computed from
the run's files."""

from __future__ import annotations

from pathlib import Path

from ...lazy import lazy_module
from ...protocols.look_noise import LookNoise
from ..format import num, table
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


@page(LookNoise)
class LookNoisePage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv")
        cols = ["row", "looks", "rms_x", "common_x", "fast_x", "corr_first_last_x", "rms_y", "common_y", "fast_y",
                "corr_first_last_y"]
        return table(s[cols], drop=()) + "\n"

    def why(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv")
        f = s[s.centre == "fractional"].set_index(["images", "motion"])
        moving = f.xs("moving", level="motion")
        share = (moving.common_x ** 2 + moving.common_y ** 2) / (moving.rms_x ** 2 + moving.rms_y ** 2)
        text = (f"Not a thesis table: the noise a predictor meets inside a look. Of an image's mean square error "
                f"{num(100 * share.min())}% to {num(100 * share.max())}% is common to its look (fractional centres, "
                f"the moving disk), and the frame-to-frame part is {num(moving.fast_x.min())} to "
                f"{num(moving.fast_x.max())} px in x, {num(moving.fast_y.min())} to {num(moving.fast_y.max())} px "
                "in y.")
        if "still" in f.index.get_level_values("motion"):
            still = f.xs("still", level="motion")
            text += (f" A still disk's frame-to-frame part is {num(still.fast_x.min())} to {num(still.fast_x.max())} "
                     "px in x: its place on the pixel grid and the scan lines that cut it stay put, so the centre's "
                     "quantisation error is common to the look; a moving disk crosses them image by image and the "
                     "same error becomes frame to frame, which is why the moments the predictors are told come "
                     "from moving looks.")
        return text + (" The selector and the IMM of compare-estimators are told the moving looks' moments; its "
                       "bound uses the same moments measured in its own trials' looks.")
