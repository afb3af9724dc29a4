"""REPORT.md's page of ``p5cli.protocols.look_noise``: the noise inside a look, computed from
the run's files."""

from __future__ import annotations

from pathlib import Path

from ...lazy import lazy_module
from ...protocols.look_noise import LookNoise
from ..format import num, table
from .base import Page, page

np = lazy_module("numpy", __name__, "np")
pd = lazy_module("pandas", __name__, "pd")

@page(LookNoise)
class LookNoisePage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv")
        cols = ["row", "looks", "gross_looks", "gross_max_px", "rms_x", "common_x", "fast_x", "corr_first_last_x",
                "rms_y", "common_y", "fast_y", "corr_first_last_y"]
        return table(s[[c for c in cols if c in s]], drop=()) + "\n"

    def why(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv")
        f = s[s.centre == "fractional"].set_index(["images", "motion"])
        moving = f.xs("moving", level="motion")
        share = (moving.common_x ** 2 + moving.common_y ** 2) / (moving.rms_x ** 2 + moving.rms_y ** 2)
        text = (f"Not a thesis table: the noise a predictor meets inside a look. Of an image's mean square error "
                f"{num(100 * share.min())}% to {num(100 * share.max())}% is common to its look (fractional centres, "
                f"the moving disk, the looks without a gross image), and the frame-to-frame part is "
                f"{num(moving.fast_x.min())} to {num(moving.fast_x.max())} px in x, {num(moving.fast_y.min())} to "
                f"{num(moving.fast_y.max())} px in y.")
        if "gross_looks" not in s:
            return text
        every = f.xs("still", level="motion") if "still" in f.index.get_level_values("motion") else None
        parts = []
        for images, line in moving.iterrows():
            looks = int(line.looks + line.gross_looks)
            still = every.loc[images] if every is not None and images in every.index else None
            parts.append(f"{int(line.gross_looks)} of {looks} moving {images}-image looks"
                         + (f" and {int(still.gross_looks)} of {int(still.looks + still.gross_looks)} still ones"
                            if still is not None else "")
                         + (f" (largest {num(line.gross_max_px)} px off the line through its look's other images; "
                            f"{int(line.gross_after_correction)} of the moving looks' {int(line.gross_images)} gross "
                            "images exposed within 0.3 s of a hold correction's start)" if line.gross_looks else ""))
        return text + (" Looks holding a gross image (one whose error departs from the line through its look's other "
                       "images' errors by more than intercept.toml's gross_px): " + "; ".join(parts) + ". The mechanism: a held joint that creeps "
                       "out of its tolerance is driven back at the ratio law's full speed, and the jolt rings the "
                       "compliant camera mount for a few tenths of a second (docs/experiments.md). Where a look has "
                       "6 images or more the predictors' gate leaves one out, the moments the selector and the IMM "
                       "of compare-estimators are told are those of the looks without one, and its bound's oracle "
                       "leaves them out.")
