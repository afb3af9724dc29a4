"""The page interface and its registry (see ``p5cli.report.pages``)."""

from __future__ import annotations

from pathlib import Path


from ..format import counts_line, pivot
from ...lazy import lazy_module
from ..run import fitted_statistics

pd = lazy_module("pandas", __name__, "pd")


class Page:
    """The default page of an experiment ``exp`` whose run is in ``folder`` (under ``root``)."""

    def body(self, exp, folder: Path, root: Path) -> str:
        """The section's table: simulated / thesis (ratio) per row and quantity, the fitted
        cells marked, and the counts."""
        return pivot(pd.read_csv(folder / "comparison.csv"), fitted_statistics(root)) + counts_line(folder)

    def why(self, exp, folder: Path, root: Path) -> str:
        """How this run differs from the thesis (or why it matters), in words computed from
        ``folder``'s files."""
        return ""


#: experiment class -> its page
PAGES: dict[type, Page] = {}


def page(experiment_class: type):
    """Class decorator: register the decorated Page for ``experiment_class``."""
    def register(cls):
        PAGES[experiment_class] = cls()
        return cls
    return register


def page_for(exp) -> Page:
    """The page of ``exp``: its class's, or its nearest base's, or the default."""
    for klass in type(exp).__mro__:
        if klass in PAGES:
            return PAGES[klass]
    return Page()
