"""REPORT.md's page of ``p5cli.protocols.grasp``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ...protocols.grasp.attempt import failed
from ...protocols.grasp import Grasp
from ..format import table
from .base import Page, page


@page(Grasp)
class GraspPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        """Per target, then the success rate [Wilson 95%] per condition bin, a column per target."""
        s = pd.read_csv(folder / "summary.csv", keep_default_na=False, na_values=[""])
        overall = s[s.condition == "all"].drop(columns=["condition", "bin"])
        text = table(overall)
        bins = s[s.condition != "all"]
        if len(bins):
            cell = bins.assign(cell=[f"{r.success_rate:.0%} [{r.ci_low:.0%}, {r.ci_high:.0%}] of {r.trials}"
                                     for r in bins.itertuples()])
            wide = cell.pivot_table(index=["condition", "bin"], columns="target", values="cell", aggfunc="first",
                                    sort=False).reset_index().fillna("")
            text += "\nBy condition (success rate [95% interval] of attempts):\n\n" + table(wide)
        sweep = root / "grasp-sweep"
        if (sweep / "limits.csv").exists() and (sweep / "summary.csv").exists():
            sw = pd.read_csv(sweep / "summary.csv", keep_default_na=False, na_values=[""])
            sw = sw.assign(cell=[f"{r.success_rate:.0%} [{r.ci_low:.0%}, {r.ci_high:.0%}]" for r in sw.itertuples()],
                           speed=[f"{v:g}x" for v in sw.speed])
            wide = sw.pivot_table(index=["target", "law"], columns="speed", values="cell", aggfunc="first",
                                  sort=False).reset_index()
            n = int(sw.trials.max())
            text += (f"\nSpeed sweep (`p5 grasp --speed-sweep`, {n} attempts per point, the same drawn attempts at "
                     f"every speed and for both laws; success rate [95% interval]):\n\n" + table(wide)
                     + "\nWhere it falls below 50%:\n\n" + table(pd.read_csv(sweep / "limits.csv")))
            if (sweep / "sweep.png").exists():
                text += f"\n![sweep.png]({sweep.name}/sweep.png)\n"
        return text

    def why(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv", keep_default_na=False, na_values=[""])
        s = s[s.condition == "all"]
        t = pd.read_csv(folder / "trials.csv")
        fails = t[t.status.map(failed)]
        seen = ", ".join(f"{k} {v}" for k, v in fails.status.value_counts().items()) or "none"
        return ("The second source's phases on the grasp world: align on the centroid, reach on SSD features with "
                f"the depth estimated on line from the outline's expansion and the encoders' approach, fine features "
                f"once the object fills the frame, close on contact, lift and hold for a second. Every attempt draws "
                f"its own start, speed and direction (or circle), lamp, puck size, mass, friction and heading from "
                f"experiments/grasp.toml's ranges. Success "
                + ", ".join(f"{r.target} {r.success_rate:.0%} ({r.ci_low:.0%}-{r.ci_high:.0%})" for r in s.itertuples())
                + f"; "
                f"mean times {', '.join(f'{r.mean_time_s:.2f}' for r in s.itertuples())} s (sd "
                f"{', '.join(f'{r.std_time_s:.2g}' for r in s.itertuples())}); failures seen: {seen}. A moving "
                f"object is grasped because the law keeps centring it while the fingers close; the look-then-move "
                f"of Table 4.2 would have to predict its place seconds ahead." + exp._sweep_why(root))
