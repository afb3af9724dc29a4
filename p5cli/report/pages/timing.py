"""REPORT.md's page of ``p5cli.protocols.timing``: its table and its explanation, computed
from the run's files."""

from __future__ import annotations

from pathlib import Path


from ...lazy import lazy_module
from ...protocols.timing import ROW, Timing
from ...reference import thesis_value
from ..format import num
from .base import Page, page

pd = lazy_module("pandas", __name__, "pd")


@page(Timing)
class TimingPage(Page):
    def why(self, exp, folder: Path, root: Path) -> str:
        s = pd.read_csv(folder / "summary.csv").iloc[0]
        calc, move = thesis_value(exp.table, ROW, "calculation_time"), thesis_value(exp.table, ROW, "robot_move_time")
        return (f"The calculation is this project's Python ({s.calculation_time * 1e3:.1f} ms on average, timed in "
                f"the interception runs) against the PDP-11/60's Fortran ({calc:g} s); those runs advance the sim "
                f"clock by the thesis's "
                f"measured time instead, so the machine's speed never enters Table 4.2. The moves take "
                f"{s.robot_move_time:.3g} s on average ({num(s.robot_move_time / move)} times the thesis's {move:g} s; "
                f"{int(s.moves_not_settled)} of {int(s.moves)} did not settle inside the move timeout), set by the "
                f"drive's speed and its slow-down zone (plant.toml's [controller]).")
