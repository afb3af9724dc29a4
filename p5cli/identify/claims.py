"""The thesis's qualitative findings as numbers of a run, each with the limit that says it holds."""

from __future__ import annotations

import math

import numpy as np

from ..lazy import lazy_module
from ..names import Statistic
from ..protocols import of_table
from .loss import thesis_statistics

pd = lazy_module("pandas", __name__, "pd")


def claims_table(stats_doc: pd.Series, stats_id: pd.Series, spec_doc, spec_id) -> pd.DataFrame:
    """The thesis's qualitative findings (ch. IV), on the thesis's numbers and both plants:
    the inactive direction under a third of the active one at every T, the error growing
    with T on the moving axes, the circle's error above an object diameter at T = 3 s, and
    Table 4.1's sigma_y below sigma_x on average.  The object's diameter in full-frame px
    is each plant's own (its px/cm); the thesis's, its 1-inch disk at the listing's ~20 px/cm."""
    thesis = pd.Series(thesis_statistics())
    rows = []
    for name, (fn, limit, side) in CLAIMS.items():
        figures = {"thesis": fn(thesis, None), "documented": fn(stats_doc, spec_doc), "identified": fn(stats_id, spec_id)}
        rows.append({"claim": name, "limit": limit, "holds_when": side, **figures,
                     **{f"{k}_holds": bool(v < limit if side == "below" else v > limit) for k, v in figures.items()}})
    return pd.DataFrame(rows)


def _ratio(a, b) -> float:
    return float(a) / float(b) if float(b) != 0 else math.inf


def _table42_means(s: pd.Series) -> dict:
    """{(experiment, Table42Row): {axis: mean |error|}} of the Table 4.2 rows among the
    statistics ``s``."""
    out: dict = {}
    for name, v in s.items():
        st = Statistic.parse(name)
        if st.table42 is not None and st.quantity.startswith("mean_err_"):
            out.setdefault((st.experiment, st.table42), {})[st.axis] = float(v)
    return out


def _inactive_ratio(s: pd.Series, spec=None) -> float:
    """The largest inactive / active mean |error| over the linear rows and horizons."""
    worst = 0.0
    for (_, row), m in _table42_means(s).items():
        if row.motion == "linear":
            other = "y" if row.axis == "x" else "x"
            worst = max(worst, _ratio(m[other], m[row.axis]))
    return worst


def _grows(s: pd.Series, spec=None) -> float:
    """The fraction of consecutive horizons (active axes of the linear rows, both axes of the
    circle's) over which the mean |error| grows."""
    series: dict = {}
    for (exp, row), m in _table42_means(s).items():
        for a in row.moving_axes:
            series.setdefault((exp, row.motion, row.axis, a), []).append((row.horizon_s, m[a]))
    ups = []
    for points in series.values():
        v = [value for _, value in sorted(points)]
        ups += [b > a_ for a_, b in zip(v, v[1:])]
    return float(np.mean(ups))


#: The thesis's scale where its own plant has none: the listing's field bounds it near 20 full-frame px/cm.
THESIS_PX_PER_CM = 20.0


def _circle_over_diameter(s: pd.Series, spec=None) -> float:
    """The circle's smaller mean |error| at its shortest horizon (the thesis's T = 3 s) over
    an object diameter (full-frame px, the plant's own scale; the 1-inch disk at
    THESIS_PX_PER_CM for the thesis)."""
    diameter_px = 2.54 * THESIS_PX_PER_CM if spec is None else 2 * spec.object.radius_cm * spec.camera.px_per_cm_full
    circle = {row.horizon_s: m for (_, row), m in _table42_means(s).items() if row.motion == "circular"}
    return min(circle[min(circle)].values()) / diameter_px


def _sigma_y_over_x(s: pd.Series, spec=None) -> float:
    (static,) = of_table("4.1")
    return _ratio(s[str(Statistic(static.name, "average", "std_y"))],
                  s[str(Statistic(static.name, "average", "std_x"))])


#: claim -> (its figure, the limit, whether the claim holds "below" or "above" the limit).
CLAIMS = {"inactive / active mean |error|, linear rows, worst T": (_inactive_ratio, 1 / 3, "below"),
          "fraction of horizon steps where the error grows": (_grows, 0.5, "above"),
          "circular T=3 mean |error| over an object diameter": (_circle_over_diameter, 1.0, "above"),
          "Table 4.1 average sigma_y / sigma_x": (_sigma_y_over_x, 1.0, "below")}
