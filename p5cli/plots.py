"""Matplotlib for the experiments' PNGs: the file-only backend, loaded when first needed."""

from __future__ import annotations


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig, path, dpi: int = 110) -> None:
    """Lay out, write and close ``fig``; the image takes in every text drawn (a title or a
    colour bar's label longer than the figure is wide grows the image, never cut)."""
    plt = pyplot()
    fig.tight_layout()
    fig.savefig(path, dpi=dpi, bbox_inches="tight", pad_inches=0.05)
    plt.close(fig)


#: The smallest font a figure's text may have, pt (at ``save``'s 110 dpi, smaller is unreadable).
MIN_FONT_PT = 7.0


def figure_problems(fig) -> list[str]:
    """What makes ``fig`` unreadable or wrong, as ``save`` would lay it out: text below
    ``MIN_FONT_PT``, a panel with nothing drawn (or only NaN), text outside what ``save``
    writes (the tight box of everything drawn), and error bars that reach below zero on an
    axis whose every value is >= 0 (a spread of |error| drawn as mean - sd < 0).  A test
    runs it on every experiment's figure; an empty list is a clean figure."""
    import numpy as np
    from matplotlib.container import ErrorbarContainer
    from matplotlib.text import Text

    fig.tight_layout()
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    box = fig.get_tightbbox(renderer).transformed(fig.dpi_scale_trans)  # what save writes, in display px
    out = []
    ticks = set()  # tick labels are laid out by tight_layout; those beyond the view exist but are never drawn
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            for tick in axis.get_major_ticks() + axis.get_minor_ticks():
                ticks.update((tick.label1, tick.label2))
    texts = [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip() and t not in ticks]
    for t in texts:
        bb = t.get_window_extent(renderer)
        if bb.x0 < box.x0 - 1 or bb.y0 < box.y0 - 1 or bb.x1 > box.x1 + 1 or bb.y1 > box.y1 + 1:
            out.append(f"text cut off at the image's edge: {t.get_text()[:60]!r}")
        if t.get_fontsize() < MIN_FONT_PT:
            out.append(f"text of {t.get_fontsize():.1f} pt (< {MIN_FONT_PT:g}): {t.get_text()[:60]!r}")
    for ax in fig.axes:
        data = [a for a in (*ax.lines, *ax.collections, *ax.patches, *ax.images)
                if not hasattr(a, "get_xydata")
                or np.isfinite(np.asarray(a.get_xydata(), dtype=float).reshape(-1, 2)).all(axis=1).any()]
        if ax.get_visible() and ax.axison and not data and not ax.texts:
            out.append(f"a panel with nothing drawn ({ax.get_title()[:40]!r})")
        for c in ax.containers:
            if not isinstance(c, ErrorbarContainer) or not c.has_yerr:
                continue
            y = np.asarray(c.lines[0].get_ydata(), dtype=float)
            bars = c.lines[2][-1] if c.lines[2] else None
            if bars is None or not np.all(y[np.isfinite(y)] >= 0):
                continue
            lows = [seg[:, 1].min() for seg in bars.get_segments() if len(seg)]
            if lows and np.nanmin(lows) < 0:
                out.append(f"error bars below zero on values >= 0 ({ax.get_title()[:40]!r}: {np.nanmin(lows):.3g})")
    return out
