"""The plots of ``p5 static-imaging`` (its time-scales figures)."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd


def _legend(ax) -> None:
    """A legend where the axis has labelled lines (a run without them draws none)."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, ncol=2)


def plot_time_scales(acf: pd.DataFrame, allan: pd.DataFrame, path_acf, path_allan, held_label: str) -> None:
    """acf.png and allan.png of ``p5 static-imaging``: the autocorrelation and the Allan
    deviation of each run's centres per axis, and the held pose's series (``held_label``)."""
    from ..plots import pyplot, save  # looked up at the call (a test replaces save)

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, axis in zip(axes, ("x", "y")):
        for row, g in acf[acf.axis == axis].groupby("row", sort=False):
            ax.plot(g.lag_s, g.acf, lw=0.8, label=row)
        ax.axhline(0, color="k", lw=0.5)
        ax.set(title=f"centre {axis}: autocorrelation", xlabel="lag (s)")
    axes[0].set_ylabel("autocorrelation")
    _legend(axes[1])
    fig.suptitle("Table 4.1 runs: how long the static scatter stays correlated")
    save(fig, path_acf)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, axis in zip(axes, ("x", "y")):
        for row, g in allan[(allan.axis == axis) & (allan.series == "table")].groupby("row", sort=False):
            ax.loglog(g.tau_s, g.allan_dev_px, marker=".", lw=0.6, alpha=0.6, label=row)
        held = allan[(allan.axis == axis) & (allan.series == "held")].sort_values("tau_s")
        if len(held):
            ax.loglog(held.tau_s, held.allan_dev_px, "k-o", ms=3, lw=1.6, label=held_label)
        ax.set(title=f"centre {axis}: Allan deviation", xlabel="averaging time (s)")
    axes[0].set_ylabel("Allan deviation (zoomed px)")
    _legend(axes[1])
    save(fig, path_allan)
