"""Experiment drivers: build the tasks, run them, write the output contract and plots.

Each ``run_*`` function is what its CLI command and ``p5 reproduce`` call; it writes
into ``out`` (which the caller has checked) and returns the summary and comparison
frames.  Nothing is written until every trial has finished, and each file is written
atomically, so an interrupted run leaves no half-written result.
"""

from __future__ import annotations

import time
from contextlib import nullcontext
from pathlib import Path
from typing import Callable, ContextManager

import pandas as pd

from .calibration import Calibration
from .output import manifest
from .plant import PlantSpec
from .protocols import load_protocol
from .protocols import repeatability as rep
from .protocols import static_imaging as stat
from .protocols import timing as tim
from .protocols.intercept import calibration_task
from .reference import thesis_value
from .report import status_counts, write_csv, write_results
from .runner import run_tasks

#: ``progress(total)`` opens a progress display: a context manager whose value has
#: ``update(n)`` (click.progressbar is one); None shows nothing.
Progress = Callable[[int], ContextManager] | None


def _run(fn, tasks: list[dict], workers: int, progress: Progress) -> list:
    with progress(len(tasks)) if progress else nullcontext() as bar:
        return run_tasks(fn, tasks, workers, bar.update if bar is not None else None)


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def run_static_imaging(out: Path, spec: PlantSpec, seed: int, measurements: int | None = None, workers: int = 1,
                       progress: Progress = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Table 4.1 with every centre method; also methods.csv, acf.csv/png, allan.csv/png."""
    t_wall = time.perf_counter()
    protocol = load_protocol(stat.EXPERIMENT)
    n = int(protocol["measurements"] if measurements is None else measurements)
    tasks = stat.make_tasks(spec, protocol, seed, n)
    results = _run(stat.static_run, tasks, workers, progress)
    trials = pd.DataFrame([r for res in results for r in res["rows"]])
    summary = stat.summarise(trials)
    methods = stat.methods_table(trials)
    acf, allan = stat.time_scales(trials, float(protocol["interval_s"]), int(protocol["acf_max_lag"]))
    write_csv(out / "methods.csv", methods)
    write_csv(out / "acf.csv", acf)
    write_csv(out / "allan.csv", allan)
    stat.plot_time_scales(acf, allan, out / "acf.png", out / "allan.png")
    man = manifest(stat.EXPERIMENT, seed, spec.as_dict(), status_counts(trials[trials.method == "crosshairs"]),
                   sum(r["sim_s"] for r in results), time.perf_counter() - t_wall,
                   protocol={**protocol, "measurements": n}, workers=workers,
                   units="zoomed px from the top-left pixel's centre (Table 4.1); std with ddof=1",
                   counts_by_method={m: status_counts(g) for m, g in trials.groupby("method")})
    comp = write_results(out, stat.EXPERIMENT, stat.TABLE, trials, summary, man)
    return summary, comp


def run_repeatability(out: Path, spec: PlantSpec, cal: Calibration, seed: int, trials_n: int | None = None,
                      workers: int = 1, progress: Progress = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Repeatability: trials.csv, summary.csv, comparison.csv, manifest.json, repeatability.png."""
    t_wall = time.perf_counter()
    protocol = load_protocol(rep.EXPERIMENT)
    n = int(protocol["trials"] if trials_n is None else trials_n)
    tasks = rep.make_tasks(spec, protocol, calibration_task(cal), seed, n)
    trials = pd.DataFrame(_run(rep.repeat_trial, tasks, workers, progress))
    summary = rep.summarise(trials)
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 5))
    ok = trials[trials.status == "ok"]
    ax.scatter(ok.err_x, ok.err_y, s=10)
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.set(xlabel="error x (full-frame px)", ylabel="error y (full-frame px)", aspect="equal",
           title=f"repeatability: disk minus laser after the move ({len(ok)} trials)")
    fig.tight_layout()
    fig.savefig(out / "repeatability.png", dpi=110)
    plt.close(fig)
    man = manifest(rep.EXPERIMENT, seed, spec.as_dict(), status_counts(trials), float(trials.sim_s.sum()),
                   time.perf_counter() - t_wall, protocol={**protocol, "trials": n}, workers=workers,
                   calibration=cal.source, units="full-frame px (X = 2x - 256, Y = 2y - 240); std with ddof=1")
    comp = write_results(out, rep.EXPERIMENT, rep.TABLE, trials, summary, man)
    return summary, comp


def run_timing(out: Path, spec: PlantSpec, cal: Calibration, seed: int, runs: int | None = None, workers: int = 1,
               progress: Progress = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Timing: trials.csv (one row per run), summary.csv, comparison.csv, manifest.json, timing.png."""
    t_wall = time.perf_counter()
    protocol = load_protocol(tim.EXPERIMENT)
    intercept = load_protocol("intercept")
    n = int(protocol["runs"] if runs is None else runs)
    tasks = tim.make_tasks(spec, protocol, intercept, calibration_task(cal), seed, n)
    trials = pd.DataFrame(_run(tim.timing_run, tasks, workers, progress))
    summary = tim.summarise(trials)
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    axes[0].hist(trials.calculation_time_s.dropna() * 1e3, bins=40)
    axes[0].set(xlabel="calculation wall time (ms)", ylabel="runs", title="three frames to joint angles")
    moved = trials[(trials.status == "ok") & ~trials.hold.astype(bool)]
    axes[1].hist(moved.robot_move_time_s, bins=40)
    thesis_move = thesis_value(tim.TABLE, tim.ROW, "robot_move_time")
    axes[1].axvline(thesis_move, color="r", lw=1, label=f"thesis mean {thesis_move:g} s")
    axes[1].set(xlabel="robot move time (sim s)", title="home to the intercept point")
    axes[1].legend()
    fig.tight_layout()
    fig.savefig(out / "timing.png", dpi=110)
    plt.close(fig)
    man = manifest(tim.EXPERIMENT, seed, spec.as_dict(), status_counts(trials), float(trials.sim_s.sum()),
                   time.perf_counter() - t_wall, protocol={**protocol, "runs": n}, intercept=intercept,
                   workers=workers, calibration=cal.source,
                   units="calculation_time: wall s on this machine; robot_move_time: sim s")
    comp = write_results(out, tim.EXPERIMENT, tim.TABLE, trials, summary, man)
    return summary, comp
