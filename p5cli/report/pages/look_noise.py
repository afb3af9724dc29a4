"""REPORT.md's page of ``p5cli.protocols.look_noise``: the noise inside a look, computed from
the run's files."""

from __future__ import annotations

from pathlib import Path

from ...lazy import lazy_module
from ...protocols.look_noise import errors, LookNoise
from ..format import num, table
from .base import Page, page

np = lazy_module("numpy", __name__, "np")
pd = lazy_module("pandas", __name__, "pd")

#: A jump between consecutive images' errors this large is a gross centre error, px.
GROSS_PX = 5.0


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
        trials = pd.read_csv(folder / "trials.csv")
        jumps = []
        for images, interval in s[["images", "interval_s"]].drop_duplicates().itertuples(index=False):
            motions = tuple(dict.fromkeys(trials.motion))
            d = np.abs(np.concatenate([np.diff(errors(trials, images, interval, "fractional", a, motions), axis=1)
                                       for a in "xy"], axis=1))  # a look's row: its x jumps, then its y jumps
            jumps.append((int(images), float((d > GROSS_PX).any(axis=1).mean()) if d.size else 0.0,
                          float(d.max()) if d.size else 0.0))
        text += " Looks with a gross centre error (consecutive images " + f"{GROSS_PX:g}" + " px or more apart): " + \
            "; ".join(f"{num(100 * share)}% of {n}-image looks (largest jump {num(top)} px)" for n, share, top in jumps) \
            + (": rare, but they set the frame-to-frame part of a look's moments, and a Gaussian likelihood reads "
               "them as curvature (the selector's gate leaves one out).")
        return text + (" The selector and the IMM of compare-estimators are told the moving looks' moments; its "
                       "bound uses the same moments measured in its own trials' looks.")
