"""Every figure an experiment or a study draws, rendered from the committed results and
checked: no text cut off at the figure's edge, no text too small to read, no error bar
below zero on a quantity that cannot be negative."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import p5cli.plots as plots
from p5cli.experiment import Context, Outcome
from p5cli.plant.spec import load_spec
from p5cli.protocols import EXPERIMENTS

RESULTS = Path(__file__).resolve().parent.parent / "results"


@pytest.fixture
def checked(monkeypatch):
    """``save`` replaced by one that records each figure's problems (and writes nothing)."""
    seen = {}

    def save(fig, path, dpi=110):
        seen[Path(path).name] = plots.figure_problems(fig)
        plots.pyplot().close(fig)

    monkeypatch.setattr(plots, "save", save)
    return seen


def test_save_never_cuts_a_text_and_the_checker_finds_small_text_and_a_bar_below_zero(tmp_path):
    from PIL import Image

    plt = plots.pyplot()
    fig, ax = plt.subplots(figsize=(3, 2))
    fig.suptitle("a title far too long for a figure three inches wide, which its edge would cut")
    ax.errorbar([1, 2], [1.0, 2.0], yerr=[3.0, 1.0], label="tiny")
    ax.legend(fontsize=5)
    problems = plots.figure_problems(fig)
    assert not any("cut off" in p for p in problems)  # save writes the tight box of everything drawn
    assert any("pt" in p for p in problems) and any("below zero" in p for p in problems)
    plots.save(fig, tmp_path / "long.png")
    assert Image.open(tmp_path / "long.png").size[0] > 3 * 110  # the image grew to take the title in
    fig, ax = plt.subplots()
    ax.plot([1, 2], [np.nan, np.nan])
    ax.set_title("empty")
    assert plots.figure_problems(fig) == ["a panel with nothing drawn ('empty')"]
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.errorbar([1, 2], [1.0, 2.0], yerr=[[1.0, 1.0], [3.0, 1.0]])
    ax.set_title("fine")
    assert plots.figure_problems(fig) == []
    plt.close(fig)


@pytest.mark.parametrize("name", [n for n, e in EXPERIMENTS.items() if e.plots])
def test_every_experiment_s_figure_is_readable(name, checked):
    exp = EXPERIMENTS[name]
    folder = RESULTS / name
    files = {f.name: pd.read_csv(f, low_memory=False) for f in folder.glob("*.csv")
             if f.name not in ("trials.csv", "summary.csv", "comparison.csv")}
    outcome = Outcome(pd.read_csv(folder / "trials.csv", low_memory=False), pd.read_csv(folder / "summary.csv"), 0.0,
                      files=files)
    ctx = Context(load_spec(), 0, exp.default_settings(), None, {i.experiment: RESULTS / i.experiment for i in exp.inputs})
    exp.plot(ctx, outcome, folder)  # nothing is written: save only checks
    assert set(checked) == set(exp.plots)
    assert {k: v for k, v in checked.items() if v} == {}


def test_the_study_figures_are_readable(checked):
    from p5cli.sensitivity import plot_effects

    plot_effects(pd.read_csv(RESULTS / "sensitivity" / "effects.csv"), RESULTS / "sensitivity" / "effects.png")
    assert checked == {"effects.png": []}


def test_table_42_draws_the_thesis_spread_and_no_bar_below_zero(checked):
    from p5cli.protocols.intercept.table import plot_table_42

    summary = pd.read_csv(RESULTS / "intercept-linear" / "summary.csv")
    captured = {}
    real = plots.figure_problems

    def keep(fig):
        captured["fig"] = fig
        return real(fig)

    plots.figure_problems, old = keep, plots.figure_problems
    try:
        plot_table_42(summary, Path("table-4.2.png"))
    finally:
        plots.figure_problems = old
    fig = captured["fig"]
    for ax in fig.axes:
        labels = [c.get_label() for c in ax.containers]
        assert {"thesis x", "thesis y", "simulated |err x|", "simulated |err y|"} <= set(labels)
        for c in ax.containers:
            lows = np.concatenate([seg[:, 1] for seg in c.lines[2][0].get_segments()])
            assert np.nanmin(lows) >= 0
    assert checked == {"table-4.2.png": []}
