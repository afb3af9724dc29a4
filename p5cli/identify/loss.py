"""The fit's objective: the thesis's statistics, each training statistic's sampling variance,
and the loss (a sum of squared log ratios weighted by it)."""

from __future__ import annotations

import math

import functools
import numpy as np

from ..config import SpecError
from ..lazy import lazy_module
from ..names import Statistic

pd = lazy_module("pandas", __name__, "pd")


#: The thesis's trial counts behind its statistics (Table 4.2 rows, the repeatability).
THESIS_TRIALS = 100


#: A simulated statistic below this fraction of the thesis's counts as this fraction (loss_terms).
FLOOR = 0.1


#: A loss for a candidate that could not give a training statistic (a row of lost trials).
FAILED_LOSS = 1.0e4


#: The move time as a training statistic: the mean sim time of the training rows' moves (the
#: timing experiment's statistic, which averages every row, is held out with those rows).
MOVE_TIME = "timing | 1000 runs | robot_move_time"


#: Its sampling variance of log: a move time's spread over moves of a few to twenty cm,
#: about a fifth of its mean (cv), over n moves of a row ...
MOVE_TIME_CV = 0.2


#: ... plus the difference between the training rows' moves and the thesis's average over
#: every row and horizon (longer horizons, longer moves): a tenth, as a log's std.
MOVE_TIME_ROWS = 0.1


# ------------------------------------------------------------------ statistics
@functools.lru_cache(maxsize=1)
def thesis_statistics() -> dict[str, float]:
    """Every statistic the thesis reports that a point's experiments compare (name ->
    thesis value; read once per process, read only), named as in the comparison files:
    "experiment | row | quantity", each experiment's rows of its own thesis table (the
    interception's linear and circular blocks split by their rows' motion)."""
    from ..protocols import EXPERIMENTS
    from ..reference import thesis_tables
    from ..points import POINT_EXPERIMENTS

    t = thesis_tables()
    out = {}
    for exp in POINT_EXPERIMENTS:
        for r in EXPERIMENTS[exp].thesis_rows(t[t.table == EXPERIMENTS[exp].table]).itertuples():
            out[str(Statistic(exp, r.row, r.quantity))] = float(r.value)
    return out


def log_variance(stat: str, counts: dict) -> float:
    """The variance of log(simulated / thesis) from sampling alone, at ``counts`` and the
    thesis's own counts: a standard deviation over n trials, 1 / (2 (n - 1)); a mean |error|
    over n trials, cv^2 / n with cv the thesis's own std / mean of that row and axis; Table
    4.1's average sigma, the thesis's spread of log sigma over its 10 runs over the number
    of runs averaged (5 per run letter in the simulation, 10 in the thesis)."""
    from ..protocols import EXPERIMENTS

    thesis = thesis_statistics()
    st = Statistic.parse(stat)
    q = st.quantity
    table = EXPERIMENTS[st.experiment].table
    if table == "4.1":
        runs = [Statistic.parse(k) for k in thesis]
        per_run = [math.log(thesis[str(o)]) for o in runs
                   if o.experiment == st.experiment and o.quantity == q and o.row != "average"]
        v = float(np.var(per_run, ddof=1))
        runs = counts.get("static_positions", 5) * len(counts["static_runs"]) * counts.get("replicates", 1)
        return v / runs + v / len(per_run)
    n = (counts["repeatability_trials"] if table == "repeatability" else counts["intercept_trials"]) \
        * counts.get("replicates", 1)
    if stat == MOVE_TIME:
        return MOVE_TIME_CV ** 2 * (1 / n + 1 / 1000) + MOVE_TIME_ROWS ** 2
    if q.startswith("std"):
        return 1 / (2 * (n - 1)) + 1 / (2 * (THESIS_TRIALS - 1))
    if q.startswith("mean_err_"):
        cv = thesis[str(st.with_quantity(f"std_{st.axis}"))] / thesis[stat]
        return cv ** 2 * (1 / n + 1 / THESIS_TRIALS)
    raise SpecError(f"no sampling variance known for training statistic {stat!r}")


def looks_behind(stat: str, counts: dict) -> int:
    """How many looks a share of looks (an [limits] statistic) is taken over at ``counts``:
    Table 4.1's bursts of the still disk (positions x runs x bursts), a Table 4.2 row's trials;
    times the replicate seeds."""
    from ..protocols import EXPERIMENTS

    st = Statistic.parse(stat)
    if EXPERIMENTS[st.experiment].table == "4.1":
        n = counts.get("static_positions", 5) * len(counts["static_runs"]) * counts.get("static_bursts", 0)
    else:
        n = counts["intercept_trials"]
    return max(1, n * counts.get("replicates", 1))


def limit_term(sim: float, limit: float, n: int) -> float:
    """A one-sided term: 0 at or below ``limit``, else the excess squared over the binomial
    variance of a share ``limit`` over ``n`` looks (a share at most this is what the thesis
    implies; lower is never penalised)."""
    return max(0.0, sim - limit) ** 2 / (limit * (1 - limit) / n)


def loss_terms(stats: pd.Series, training, counts: dict, limits=()) -> pd.DataFrame:
    """One line per training statistic: simulated, thesis, ratio, log-variance, and the term
    (log ratio)^2 / variance; a statistic the candidate could not give has term FAILED_LOSS.
    A statistic of ``limits`` ((name, at most, why), the fit's [limits]) is one-sided
    (``limit_term``): its "thesis" column is the limit, its variance the binomial one."""
    thesis = thesis_statistics()
    bound = {name: at_most for name, at_most, _ in limits}
    rows = []
    for stat in training:
        sim = float(stats.get(stat, math.nan))
        if stat in bound:
            n = looks_behind(stat, counts)
            th, var = bound[stat], bound[stat] * (1 - bound[stat]) / n
            term = limit_term(sim, th, n) if math.isfinite(sim) else FAILED_LOSS
        else:
            th, var = thesis[stat], log_variance(stat, counts)
            # a statistic below a tenth of the thesis's (a zero scatter: an integer centre that never flipped)
            # counts as a tenth: far off, yet finite and not outweighing every other term
            term = math.log(max(sim, FLOOR * th) / th) ** 2 / var if math.isfinite(sim) else FAILED_LOSS
        st = Statistic.parse(stat)
        rows.append({"experiment": st.experiment, "row": st.row, "quantity": st.quantity, "simulated": sim, "thesis": th,
                     "ratio": sim / th if math.isfinite(sim) else math.nan, "log_variance": var, "term": term})
    return pd.DataFrame(rows)
