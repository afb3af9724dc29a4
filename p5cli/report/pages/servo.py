"""REPORT.md's page of ``p5cli.protocols.servo``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...lazy import lazy_module
from ...protocols.servo import LOOK_THEN_MOVE, Servo, depth_pct
from ...reference import thesis_tables
from ..format import fmt, num
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


@page(Servo)
class ServoPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        """Each run's steady error and depth beside look-then-move at T = 5 s (simulated run
        and thesis, at the thesis's speed)."""
        ref = thesis_tables()
        ref = ref[ref.table == "4.2"].set_index(["row", "quantity"]).value
        lines = ["| target | law | speed | servo steady RMS | servo max | time to 1 px (s) | "
                 "depth error after 1 s | "
                 "look-then-move T=5, simulated | look-then-move T=5, thesis |",
                 "|---|---|---|---|---|---|---|---|---|"]
        for r in pd.read_csv(folder / "summary.csv").itertuples():
            sim = th = ""
            if r.target in LOOK_THEN_MOVE and float(r.speed) == 1.0:
                name, row, qs = LOOK_THEN_MOVE[r.target]
                f = root / name / "summary.csv"
                if f.exists():
                    s = pd.read_csv(f).set_index("row")
                    if row in s.index:
                        sim = fmt(float(np.hypot.reduce([s.at[row, q] for q in qs])))
                th = fmt(float(np.hypot.reduce([ref[(row, q)] for q in qs])))
            speed = "" if r.target == "static" else f"{float(r.speed):g}x"
            lines.append(f"| {r.target} | {r.law} | {speed} | {fmt(r.steady_rms_px)} | {fmt(r.steady_max_px)} | "
                         f"{fmt(r.time_to_1px_s)} | {depth_pct(r.depth_err_after_1s_pct)} | {sim} | {th} |")
        return "\n".join(lines) + "\n"

    def why(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv")
        text = ("The second source's closed loop on the same plant and motions: the laser follows the disk frame by "
                "frame, so the error is the loop's steady lag, not a prediction T seconds ahead. The look-then-move "
                "columns are Table 4.2's mean |error| at T = 5 s (the pure x row for 'linear', the pure y row for "
                "'linear-y', both along the motion; the vector magnitude of the x and y means for the circle). "
                "A linear target covers the same path at every speed, so its run and steady window shrink with it.")
        for law, what in (("paper", "the paper's law"), ("feedforward", "the feed-forward law")):
            g = s[(s.law == law) & (s.target != "static") & (s.speed == 1.0)]
            if not len(g):
                continue
            text += (f" At the thesis's speeds {what} holds the moving targets to "
                     f"{num(g.steady_rms_px.min())}-{num(g.steady_rms_px.max())} px steady RMS, its depth estimate "
                     f"off by "
                     f"at most {depth_pct(g.depth_err_after_1s_pct.max())} after the first second")
            fast = s[(s.law == law) & (s.target != "static") & (s.speed > 1.0)]
            if len(fast):
                text += (f" ({num(fast.steady_rms_px.min())}-{num(fast.steady_rms_px.max())} px and "
                         f"{depth_pct(fast.depth_err_after_1s_pct.max())} at "
                         + ", ".join(f"{v:g}x" for v in sorted(set(fast.speed))) + ")")
            text += "."
        if {"paper", "feedforward"} <= set(s.law):
            text += (" The paper's law has no model of the target's motion: it lags, and its depth estimator reads "
                     "the target's motion as depth. The feed-forward law moves the camera with the target's "
                     "estimated velocity on the table and takes its depth from the outline's growth during a planned "
                     "dip of the camera along the ray to the disk, which the target's sliding cannot fake.")
        return text
