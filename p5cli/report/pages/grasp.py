"""REPORT.md's page of ``p5cli.protocols.grasp``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

from pathlib import Path


from ...lazy import lazy_module
from ...protocols.grasp.attempt import failed
from ...protocols.grasp import Grasp, GraspSweep
from ..format import table
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


@page(Grasp)
class GraspPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        """Per target, then the success rate [Wilson 95%] per condition bin, a column per target."""
        s = pd.read_csv(folder / "summary.csv", keep_default_na=False, na_values=[""])
        overall = s[s.condition == "all"].drop(columns=["condition", "bin"])
        text = table(overall)
        bins = s[s.condition != "all"]
        if len(bins) and (bins.successes == bins.trials).all():  # at the ceiling the bins carry nothing more
            text += (f"\nBy condition: every one of the {len(bins)} condition bins ("
                     f"{', '.join(dict.fromkeys(bins.condition))}) succeeded in all its attempts.\n")
        elif len(bins):
            cell = bins.assign(cell=[f"{r.success_rate:.0%} [{r.ci_low:.0%}, {r.ci_high:.0%}] of {r.trials}"
                                     for r in bins.itertuples()])
            wide = cell.pivot_table(index=["condition", "bin"], columns="target", values="cell", aggfunc="first",
                                    sort=False).reset_index().fillna("")
            text += "\nBy condition (success rate [95% interval] of attempts):\n\n" + table(wide)
        return text

    def why(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv", keep_default_na=False, na_values=[""])
        s = s[s.condition == "all"]
        t = pd.read_csv(folder / "trials.csv")
        fails = t[t.status.map(failed)]
        seen = ", ".join(f"{k} {v}" for k, v in fails.status.value_counts().items()) or "none"
        return ("The second source's phases on the grasp world: align on the centroid, reach on SSD features with "
                "the depth estimated on line from the outline's expansion and the encoders' approach, fine features "
                "once the object fills the frame, close on contact, lift and hold for a second. Every attempt draws "
                "its own start, speed and direction (or circle), lamp, puck size, mass, friction and heading from "
                "experiments/grasp.toml's ranges. Success "
                + ", ".join(f"{r.target} {r.success_rate:.0%} (95% interval {r.ci_low:.0%}-{r.ci_high:.0%})"
                            for r in s.itertuples())
                + "; "
                f"mean times {', '.join(f'{r.mean_time_s:.2f}' for r in s.itertuples())} s (sd "
                f"{', '.join(f'{r.std_time_s:.2g}' for r in s.itertuples())}); failures seen: {seen}. A moving "
                f"object is grasped because the law keeps centring it while the fingers close; the look-then-move "
                f"of Table 4.2 would have to predict its place seconds ahead.")


@page(GraspSweep)
class GraspSweepPage(Page):
    def body(self, exp, folder: Path, root: Path) -> str:
        """Per target and law, the success rate [Wilson 95%] at each speed, then where it
        falls below 50%."""
        sw = pd.read_csv(folder / "summary.csv", keep_default_na=False, na_values=[""])
        sw = sw.assign(cell=[f"{r.success_rate:.0%} [{r.ci_low:.0%}, {r.ci_high:.0%}]" for r in sw.itertuples()],
                       speed=[f"{v:g}x" for v in sw.speed])
        wide = sw.pivot_table(index=["target", "law"], columns="speed", values="cell", aggfunc="first",
                              sort=False).reset_index()
        n = int(sw.trials.max())
        return (f"{n} attempts per point, the same drawn attempts at every speed and for both laws; success rate "
                f"[95% interval]:\n\n" + table(wide)
                + "\nWhere it falls below 50%:\n\n" + table(pd.read_csv(folder / "limits.csv")))

    def why(self, exp, folder: Path, root: Path) -> str:
        lim = pd.read_csv(folder / "limits.csv", keep_default_na=False, na_values=[""])
        parts = []
        for r in lim.itertuples():
            where = (f"falls below 50% at {r.speed_at_50pct:.2g}x" if r.speed_at_50pct == r.speed_at_50pct
                     else f"stays above 50% to {r.top_speed:g}x ({r.rate_at_top:.0%} there)")
            parts.append(f"{r.target} with the {r.law} law {where}"
                         + (f" (failures there: {r.failures_there})" if isinstance(r.failures_there, str)
                            and r.failures_there else ""))
        return ("The grasp's attempts of the moving targets, each at every speed of the ladder: success "
                + "; ".join(parts) + ".")
