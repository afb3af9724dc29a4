"""Run benchmarks: trials per second on 1 and 2 workers, where the time of the
slowest experiment goes, and the full reproduction at the thesis's counts, per experiment.

    .venv/bin/python benchmarks/bench_runs.py [--skip-full]

A benchmark prints figures; it asserts nothing.  The full reproduction writes into a
temporary folder, never into results/.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import tempfile
import time
from pathlib import Path

from dataclasses import replace

from p5cli.calibration import CALIBRATION_FILE, load_calibration, run_calibration
from p5cli.plant import load_spec
from p5cli.protocols import intercept as icp
from p5cli.protocols import static_imaging as stat
from p5cli.reproduce import reproduce_all
from p5cli.runner import RunOptions, run_tasks

#: Profile buckets by the Python function that spends the time (cProfile charges PyBullet's
#: C calls, made through BulletClient's partials, to their caller): the first match wins.
BUCKETS = [
    ("rendering", ("render_clean", "getCameraImage")),
    ("physics", ("physics_step", "_camac_tick", "_advance", "stepSimulation", "move_to")),
    ("vision", ("p5cli/vision/", "scipy/ndimage")),
    ("camera noise", ("expose", "binarise", "rgb_to_grey")),
]


def trials_per_second(tmp: Path) -> None:
    spec = load_spec()
    run_calibration(tmp / "cal", spec, seed=0)
    cal = load_calibration(tmp / "cal" / CALIBRATION_FILE)
    look = replace(icp.LINEAR.default_settings(), motions=("linear-x", "circular"), horizons_s=(3.0, 9.0), trials=24)
    tasks = icp.look_tasks(spec, cal, look, 0)
    rates = {}
    for w in (1, 2):
        t = time.perf_counter()
        run_tasks(icp.intercept_trial, tasks, workers=w)
        rates[w] = len(tasks) / (time.perf_counter() - t)
        print(f"Table 4.2 trials, {w} worker(s): {rates[w]:.2f} trials/s ({len(tasks)} trials, process start included)")
    print(f"speed-up on 2 workers: {rates[2] / rates[1]:.2f} (this machine has {os.cpu_count()} CPUs)")


def profile_static_imaging() -> None:
    spec = load_spec()
    task = stat.make_tasks(spec, replace(stat.EXPERIMENT.default_settings(), measurements=200), 0)[0]
    prof = cProfile.Profile()
    t = time.perf_counter()
    prof.enable()
    stat.static_run(task)
    prof.disable()
    wall = time.perf_counter() - t
    st = pstats.Stats(prof)
    # tottime per function, summed by bucket (a function's own time, never double-counted)
    totals = {name: 0.0 for name, _ in BUCKETS}
    other = 0.0
    for (path, _line, func), (_cc, _nc, tottime, _ct, _callers) in st.stats.items():
        where = f"{path}:{func}"
        for name, pats in BUCKETS:
            if any(p in where for p in pats):
                totals[name] += tottime
                break
        else:
            other += tottime
    total = sum(totals.values()) + other
    print(f"static-imaging, one run of 200 measurements x 4 methods: {wall:.2f} s wall "
          f"({1e3 * wall / 200:.1f} ms per measurement)")
    for name, v in [*totals.items(), ("bookkeeping and the rest", other)]:
        print(f"  {name:<26} {v:6.2f} s  {100 * v / total:5.1f}%")


def full_reproduction() -> None:
    times = {}
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        reproduce_all(Path(d), seed=0, run=RunOptions(workers=os.cpu_count() or 1),
                      on_step=lambda name, s, comp: times.__setitem__(name, s))
        total = time.perf_counter() - t0
    print(f"full reproduction at the thesis's counts, {os.cpu_count()} workers:")
    for name, s in times.items():
        print(f"  {name:<20} {s:7.1f} s")
    print(f"  {'total':<20} {total:7.1f} s ({total / 60:.1f} min; target 10 min)")


def main() -> None:
    ap = argparse.ArgumentParser(description="p5 run benchmarks")
    ap.add_argument("--skip-full", action="store_true", help="leave out the full reproduction (~7 min)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        trials_per_second(Path(d))
    profile_static_imaging()
    if not args.skip_full:
        full_reproduction()


if __name__ == "__main__":
    main()
