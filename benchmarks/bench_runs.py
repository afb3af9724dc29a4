"""Run benchmarks: where each experiment's time goes, a frame's cost beside the renderer's
floor, trials per second on 1 and 2 workers and on a Dask LocalCluster, and the full
reproduction at the thesis's counts, per experiment.

    .venv/bin/python benchmarks/bench_runs.py [--skip-full] [--skip-dask]

A benchmark prints figures; it asserts nothing.  Ratios are taken within one run (the
two sides timed in turn), so a machine's drift cancels.  Every run writes into a
temporary folder, never into results/.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import os
import pstats
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from p5cli.calibration import ensure_calibration
from p5cli.experiment import Context
from p5cli.plant import Plant, Static, load_spec
from p5cli.protocols import EXPERIMENTS
from p5cli.protocols import intercept as icp
from p5cli.reproduce import reproduce_all
from p5cli.runner import RunOptions, run_experiment, run_tasks

#: Profile buckets by where the time is spent (a function's own time, never double
#: counted; cProfile charges PyBullet's C calls to the Python function that makes them, so
#: "rendering" is the renderer call and "physics steps" the drive loop with Bullet's step
#: inside it; ``step_costs`` splits the latter): the first match wins.
BUCKETS = [
    ("rendering", ("world.py:_render",)),
    ("physics steps", ("arm.py:physics_step", "world.py:_advance", "p5cli/plant/scene.py", "p5cli/plant/targets.py",
                       "arm.py:_camac_tick", "arm.py:counts_of", "arm.py:step", "arm.py:_refresh")),
    ("start-up", ("world.py:__init__", "world.py:_build_world", "p5cli/plant/urdf.py", "gripper.py:__init__",
                  "arm.py:__init__", "clients.py:take_client", "clients.py:give_client", "world.py:close")),
    ("vision", ("p5cli/vision/", "scipy/ndimage", "p5cli/servo/tracker.py", "attempt.py:find_blob")),
    ("camera noise", ("camera.py:expose", "camera.py:binarise", "camera.py:rgb_to_grey", "world.py:_depth_cm",
                      "world.py:_table_depth_cm")),
]


def _bucket(stats: pstats.Stats) -> dict[str, float]:
    totals = {name: 0.0 for name, _ in BUCKETS}
    totals["the rest"] = 0.0
    for (path, _line, func), (_cc, _nc, tottime, _ct, _callers) in stats.stats.items():
        where = f"{path}:{func}"
        for name, pats in BUCKETS:
            if any(p in where for p in pats):
                totals[name] += tottime
                break
        else:
            totals["the rest"] += tottime
    return totals


def profile_experiments(tmp: Path) -> None:
    """Each experiment at its quick settings, serially in this process, under cProfile."""
    spec = load_spec()
    cal = ensure_calibration(tmp / "calibration", spec, 0)
    rows = []
    for name, exp in EXPERIMENTS.items():
        d = tmp / name
        d.mkdir()
        ctx = Context(spec, 0, exp.quick_settings(exp.default_settings()), cal if exp.calibration else None,
                      {i.experiment: tmp / i.experiment for i in exp.inputs})
        prof = cProfile.Profile()
        t = time.perf_counter()
        prof.enable()
        run_experiment(exp, d, ctx, RunOptions(workers=1))
        prof.disable()
        wall = time.perf_counter() - t
        b = _bucket(pstats.Stats(prof))
        total = sum(b.values()) or 1.0
        rows.append((name, wall, {k: v / total for k, v in b.items()}))
    names = [n for n, _ in BUCKETS] + ["the rest"]
    print("where the time goes, each experiment at its --quick settings on 1 worker (% of its profiled time):")
    print(f"  {'experiment':<20} {'wall s':>7} " + " ".join(f"{n[:14]:>14}" for n in names))
    for name, wall, share in rows:
        print(f"  {name:<20} {wall:7.1f} " + " ".join(f"{100 * share[n]:13.0f}%" for n in names))


def frame_costs(pairs: int = 40) -> None:
    """A frame's cost at home beside the renderer's floor there: the same view with only the
    objects drawn (the floor and the table left out, no segmentation, no noise)."""
    with Plant(seed=0) as plant:
        plant.place_object(Static(92.0, 3.0))
        plant.laser_on = True

        def floor_render():
            plant._place_laser_spot()
            plant.scene.show_ground(floor=False, table=False)
            plant._render(plant.camera_pose(), segmentation=False)

        kinds = {"renderer floor (objects only)": floor_render,
                 "render_clean, short cut": lambda: plant.render_clean(),
                 "render_clean, full scene": lambda: plant.render_clean(full=True),
                 "snap (render, noise, threshold, sync wait)": lambda: plant.snap()}
        times = {k: [] for k in kinds}
        for _ in range(pairs):
            for k, fn in kinds.items():
                t = time.perf_counter()
                fn()
                times[k].append(time.perf_counter() - t)
        base = np.array(times["renderer floor (objects only)"])
        print("one 256 x 240 frame at home (median of", pairs, "interleaved rounds; ratio to the floor, pair by pair):")
        for k, v in times.items():
            v = np.array(v)
            print(f"  {k:<44} {1e3 * np.median(v):6.2f} ms   x{np.median(v / base):.2f}")


def step_costs(steps: int = 4800) -> None:
    """One physics step of the held arm with a moving disk: the whole step, and the time
    inside Bullet's stepSimulation (timed around the drive's own call)."""
    from p5cli.plant.targets import thesis_linear

    with Plant(seed=0) as plant:
        plant.place_object(thesis_linear(plant.spec, "x", (85.0, 0.0), 1.0, plant.now))
        inner, inside = plant.drive._step_simulation, [0.0]

        def timed():
            t0 = time.perf_counter()
            inner()
            inside[0] += time.perf_counter() - t0

        plant.drive._step_simulation = timed
        t = time.perf_counter()
        plant.step(steps * plant.dt)
        whole = (time.perf_counter() - t) / steps
    bullet = inside[0] / steps
    print(f"one physics step, holding with a moving disk: {1e6 * whole:.1f} us, of which Bullet's stepSimulation "
          f"{1e6 * bullet:.1f} us (the drive's Python and its PyBullet calls: {1e6 * (whole - bullet):.1f} us); "
          f"step / stepSimulation x{whole / bullet:.2f} (goal <= 1.5)")


@contextlib.contextmanager
def _step_timers():
    """Every CamacDrive made inside: its whole physics step and its stepSimulation call
    timed (the wrappers' own cost, ~1 us a step, falls on the whole step's side)."""
    from p5cli.plant.arm import CamacDrive

    acc = {"whole": 0.0, "bullet": 0.0, "steps": 0}
    init, step = CamacDrive.__init__, CamacDrive.physics_step

    def timed_init(self, *a, **k):
        init(self, *a, **k)
        inner = self._step_simulation

        def timed():
            t0 = time.perf_counter()
            inner()
            acc["bullet"] += time.perf_counter() - t0
        self._step_simulation = timed

    def timed_step(self, i):
        t0 = time.perf_counter()
        step(self, i)
        acc["whole"] += time.perf_counter() - t0
        acc["steps"] += 1

    CamacDrive.__init__, CamacDrive.physics_step = timed_init, timed_step
    try:
        yield acc
    finally:
        CamacDrive.__init__, CamacDrive.physics_step = init, step


def step_costs_by_experiment(tmp: Path) -> None:
    """The physics step against stepSimulation in each experiment's own scenes (its quick
    settings, 1 worker): Bullet's share grows where bodies touch (the grasp's fingers)."""
    spec = load_spec()
    cal = ensure_calibration(tmp / "calibration", spec, 0)
    print("one physics step in each experiment's own scenes (its --quick settings, 1 worker):")
    for name, exp in EXPERIMENTS.items():
        d = tmp / name
        d.mkdir()
        ctx = Context(spec, 0, exp.quick_settings(exp.default_settings()), cal if exp.calibration else None,
                      {i.experiment: tmp / i.experiment for i in exp.inputs})
        with _step_timers() as acc:
            run_experiment(exp, d, ctx, RunOptions(workers=1))
        n = acc["steps"]
        if n:
            print(f"  {name:<20} {n:9,d} steps  {1e6 * acc['whole'] / n:6.1f} us, stepSimulation "
                  f"{1e6 * acc['bullet'] / n:6.1f} us: x{acc['whole'] / acc['bullet']:.2f} (goal <= 1.5)")


def _burn(n: int) -> int:
    s = 0
    for i in range(n):
        s += i * i
    return s


def machine_ceiling(n: int = 3_000_000) -> float:
    """What 2 processes give on this machine for pure CPU work: two loops serially over
    the same two in a pool of 2 (a shared virtual machine may give less than 2)."""
    import multiprocessing as mp

    t = time.perf_counter()
    _burn(n), _burn(n)
    serial = time.perf_counter() - t
    with mp.get_context("spawn").Pool(2) as pool:
        pool.map(_burn, [10, 10])
        t = time.perf_counter()
        pool.map(_burn, [n, n])
        parallel = time.perf_counter() - t
    return serial / parallel


def trials_per_second(tmp: Path, dask: bool) -> None:
    spec = load_spec()
    cal = ensure_calibration(tmp / "cal", spec, 0)
    look = replace(icp.LINEAR.default_settings(), motions=("linear-x", "circular"), horizons_s=(3.0, 9.0), trials=24)
    tasks = icp.look_tasks(spec, cal, look, 0)
    rates = {}
    for w in (1, 2):
        t = time.perf_counter()
        run_tasks(icp.intercept_trial, tasks, workers=w)
        rates[w] = len(tasks) / (time.perf_counter() - t)
        print(f"Table 4.2 trials, {w} worker(s): {rates[w]:.2f} trials/s ({len(tasks)} trials, pool start included)")
    ceiling = machine_ceiling()
    print(f"speed-up on 2 workers: {rates[2] / rates[1]:.2f} (this machine has {os.cpu_count()} CPUs; pure CPU "
          f"work in 2 processes runs {ceiling:.2f}x one here): {rates[2] / rates[1] / ceiling:.0%} of the "
          f"machine's 2-process ceiling (goal >= 90%)")
    if not dask:
        return
    from distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        run_tasks(icp.intercept_trial, tasks[:2], scheduler=cluster.scheduler_address)  # the workers' imports
        t = time.perf_counter()
        run_tasks(icp.intercept_trial, tasks, scheduler=cluster.scheduler_address)
        rate = len(tasks) / (time.perf_counter() - t)
    print(f"Dask LocalCluster, 2 workers: {rate:.2f} trials/s; parallel efficiency {rate / rates[1] / 2:.0%} "
          f"(rate over twice the 1-worker rate; goal >= 80%)")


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
    print(f"  {'total':<20} {total:7.1f} s ({total / 60:.1f} min; goal <= 10 min with the films, the studies "
          f"kept)")


def _time_study(label: str, count: str, target_min: float, run) -> None:
    """Wall time of a whole study ``run(folder, options)`` on this machine's cores, into a
    temporary folder, against its budget."""
    with tempfile.TemporaryDirectory() as d:
        t0 = time.perf_counter()
        run(Path(d), RunOptions(workers=os.cpu_count() or 1))
        total = time.perf_counter() - t0
    print(f"{label}, {count}, {os.cpu_count()} workers: {total:.0f} s "
          f"({total / 60:.1f} min; goal <= {target_min:g} min on 2 cores)")


def sensitivity_time() -> None:
    """`p5 sensitivity` at experiments/sensitivity.toml's counts (goal: 10 min on 2 cores)."""
    from p5cli.sensitivity import load_sensitivity, run_sensitivity

    cfg = load_sensitivity()
    _time_study("p5 sensitivity", f"{cfg.points} points", 10, lambda d, o: run_sensitivity(cfg, d, o))


def identify_time() -> None:
    """`p5 identify` at experiments/identify.toml's budget (its goal: 30 min on 2 cores),
    the fit and the two held-out runs."""
    from p5cli.identify import load_identify, run_identify

    cfg = load_identify()
    _time_study("p5 identify", f"{cfg.candidates} candidates", 30, lambda d, o: run_identify(cfg, d, o))


def main() -> None:
    ap = argparse.ArgumentParser(description="p5 run benchmarks")
    ap.add_argument("--skip-full", action="store_true", help="leave out the full reproduction (minutes)")
    ap.add_argument("--skip-dask", action="store_true", help="leave out the Dask LocalCluster")
    ap.add_argument("--sensitivity", action="store_true", help="also time `p5 sensitivity` (tens of minutes)")
    ap.add_argument("--identify", action="store_true", help="also time `p5 identify` (tens of minutes)")
    args = ap.parse_args()
    frame_costs()
    step_costs()
    with tempfile.TemporaryDirectory() as d:
        trials_per_second(Path(d), not args.skip_dask)
    with tempfile.TemporaryDirectory() as d:
        step_costs_by_experiment(Path(d))
    with tempfile.TemporaryDirectory() as d:
        profile_experiments(Path(d))
    if not args.skip_full:
        full_reproduction()
    if args.sensitivity:
        sensitivity_time()
    if args.identify:
        identify_time()


if __name__ == "__main__":
    main()
