"""Table 4.2 from the trials: its summary and its plot."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ...lazy import lazy_module

pd = lazy_module("pandas", __name__, "pd")


# ----------------------------------------------------------------- Table 4.2
SUMMARY_COLUMNS = {
    "mean_err_x": "mean of |err_x| over ok trials, full-frame px (the thesis's 'mean error': see docs/experiments.md)",
    "mean_err_y": "mean of |err_y|",
    "std_x": "standard deviation (ddof=1) of |err_x|",
    "std_y": "standard deviation of |err_y|",
    "mean_signed_err_x": "mean of err_x = object minus laser spot, signed",
    "mean_signed_err_y": "mean of signed err_y",
    "std_signed_x": "standard deviation of signed err_x",
    "std_signed_y": "standard deviation of signed err_y",
    "median_err_x": "median of |err_x| over ok trials (beside the mean: a few large errors move a mean, not a median)",
    "median_err_y": "median of |err_y|",
    "events_x": "fraction of ok trials whose look's INTEGER zoomed centres have a non-zero second difference in x "
                "(an 'event': the thesis's estimator multiplies it by T/dT)",
    "events_y": "the same in y",
    "catch_up": "fraction of trials whose look took the listing's catch-up branch (an object called still)",
    "trials": "trials run", "ok": "trials with an error measured",
    "lost": "object not found in a frame", "unreachable": "target outside the arm's reach",
    "late": "ok trials whose calculation and move outlasted the horizon, so the final snap came more than a frame "
            "after the predicted time (their errors are in the statistics, as the thesis's program would have "
            "tabulated them; a column only when any is)",
}


def event_free(trials: pd.DataFrame) -> pd.DataFrame:
    """Per row (in the trials' order), the ok looks without an event (INTEGER centres whose
    second difference is zero on both axes): their count ``n`` and mean |error|
    ``mean_err_x``, ``mean_err_y`` (full-frame px); no rows when the trials carry no
    second differences."""
    if "d2_x" not in trials:
        return pd.DataFrame(columns=["n", "mean_err_x", "mean_err_y"])
    ok = trials[trials.status == "ok"]
    free = ok[(ok.d2_x == 0) & (ok.d2_y == 0)]
    err = free[["err_x", "err_y"]].abs().groupby(free.row, sort=False)
    return err.mean().rename(columns={"err_x": "mean_err_x", "err_y": "mean_err_y"}).assign(n=err.size())


def _any_late(trials: pd.DataFrame) -> bool:
    return "late" in trials and bool(trials.late.astype(bool).any())


def summarise_table(trials: pd.DataFrame) -> pd.DataFrame:
    """Table 4.2: one line per row, mean and standard deviation of the absolute errors (the
    thesis's statistic), with the signed ones beside them."""
    lines = []
    for row, g in trials.groupby("row", sort=False):
        ok = g[g.status == "ok"]
        line = {"row": row, "motion": g.motion.iloc[0], "axis": g.axis.iloc[0], "horizon": g.horizon.iloc[0]}
        for a in ("x", "y"):
            e = ok[f"err_{a}"]
            line[f"mean_err_{a}"] = float(e.abs().mean()) if len(e) else math.nan
            line[f"std_{a}"] = float(e.abs().std(ddof=1)) if len(e) > 1 else math.nan
        for a in ("x", "y"):
            e = ok[f"err_{a}"]
            line[f"mean_signed_err_{a}"] = float(e.mean()) if len(e) else math.nan
            line[f"std_signed_{a}"] = float(e.std(ddof=1)) if len(e) > 1 else math.nan
        for a in ("x", "y"):
            e = ok[f"err_{a}"]
            line[f"median_err_{a}"] = float(e.abs().median()) if len(e) else math.nan
            d2 = ok[f"d2_{a}"].dropna() if f"d2_{a}" in ok else pd.Series(dtype=float)
            line[f"events_{a}"] = float((d2 != 0).mean()) if len(d2) else math.nan
        branch = g.branch.fillna("") if "branch" in g else pd.Series([""] * len(g))
        line["catch_up"] = float(branch.astype(str).str.startswith("catch-up").mean()) if len(g) else math.nan
        line.update(trials=len(g), ok=len(ok), lost=int((g.status == "lost").sum()),
                    unreachable=int((g.status == "unreachable").sum()),
                    **({"late": int(ok.late.astype(bool).sum())} if _any_late(trials) else {}),
                    **({"faults": int(g.status.str.startswith("fault:").sum())}
                       if g.status.str.startswith("fault:").any() else {}))
        lines.append(line)
    return pd.DataFrame(lines)


def plot_table_42(summary: pd.DataFrame, path: Path) -> None:
    """Mean |error| against T per motion block, simulated (bars: sd) beside the thesis's."""
    from ...plots import pyplot, save
    from ...reference import thesis_tables

    ref = thesis_tables()
    ref = ref[ref.table == "4.2"]
    summary = summary.assign(axis=summary.axis.astype(object).fillna(""))  # the circle has none (NaN from a CSV)
    groups = [(m, a) for m, a in summary[["motion", "axis"]].drop_duplicates().itertuples(index=False)]
    plt = pyplot()
    fig, axes = plt.subplots(1, len(groups), figsize=(max(4.5 * len(groups), 6.5), 4.2), squeeze=False)
    for ax, (motion, axis) in zip(axes[0], groups):
        g = summary[(summary.motion == motion) & (summary.axis == axis)].sort_values("horizon")
        for q, colour, shift in (("x", "C0", -0.08), ("y", "C1", 0.08)):
            mean, sd = g[f"mean_err_{q}"].to_numpy(), g[f"std_{q}"].to_numpy()
            # a spread of |error|, which is >= 0: the bar is mean +- sd, its lower half cut at zero
            ax.errorbar(g.horizon + shift, mean, yerr=[np.minimum(sd, mean), sd], color=colour, marker="o",
                        capsize=3, label=f"simulated |err {q}|")
            th = ref[ref.row.isin(g.row)].pivot_table(index="row", columns="quantity", values="value").reindex(g.row)
            th_mean = th[f"mean_err_{q}"].to_numpy() if f"mean_err_{q}" in th else np.full(len(g), np.nan)
            th_sd = th[f"std_{q}"].to_numpy() if f"std_{q}" in th else np.zeros(len(g))
            ax.errorbar(g.horizon - shift, th_mean, yerr=[np.minimum(th_sd, th_mean), th_sd], color=colour, ls="--",
                        marker="s", mfc="none", capsize=3, label=f"thesis {q}")
        ax.set(title=f"{motion} {axis}".strip(), xlabel="estimation time T (s)", ylabel="mean |error| (full-frame px)")
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=8)
    fig.suptitle("Table 4.2: overall system error, simulated and thesis\n(bars: sd, cut at 0)", fontsize=11)
    save(fig, path)
