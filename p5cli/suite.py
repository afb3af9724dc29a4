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

import numpy as np
import pandas as pd

from .calibration import Calibration
from .output import manifest
from .plant import PlantSpec
from .protocols import load_protocol
from .protocols import intercept as icp
from .protocols import kalman as kal
from .protocols import repeatability as rep
from .protocols import static_imaging as stat
from .protocols import timing as tim
from .protocols.intercept import calibration_task
from .reference import thesis_value
from .report import JOURNAL, status_counts, write_csv, write_results
from .runner import run_tasks

#: ``progress(total)`` opens a progress display: a context manager whose value has
#: ``update(n)`` (click.progressbar is one); None shows nothing.
Progress = Callable[[int], ContextManager] | None


def _run(fn, tasks: list[dict], out: Path, run: dict) -> list:
    """Run the tasks with the journal in ``out``: resumed when ``run["resume"]``, else
    started afresh."""
    journal = out / JOURNAL
    if not run.get("resume"):
        journal.unlink(missing_ok=True)
    progress = run.get("progress")
    with progress(len(tasks)) if progress else nullcontext() as bar:
        return run_tasks(fn, tasks, run.get("workers", 1), bar.update if bar is not None else None, journal,
                         run.get("scheduler"))


def _run_info(run: dict) -> dict:
    """How the trials were run, for the manifest (the numbers do not depend on it)."""
    return {"workers": run.get("workers", 1), "scheduler": run.get("scheduler")}


def is_complete(out: Path) -> bool:
    """A finished experiment folder: its manifest written and no journal left."""
    return (out / "manifest.json").exists() and not (out / JOURNAL).exists()


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def run_snapshot(out: Path, spec: PlantSpec, seed: int, joints=None, object_xy=None, settle_s: float = 0.5) -> dict:
    """What the wrist camera sees: grey.png, binary.png and snapshot.json in ``out``."""
    import matplotlib.image as mpimg

    from . import __version__
    from .kinematics import home_joints
    from .output import write_json_atomic
    from .plant import Plant, Static

    _plt()
    t_wall = time.perf_counter()
    with Plant(seed=seed, spec=spec) as plant:
        plant.set_joints(home_joints() if joints is None else joints)
        xy = tuple(spec.geometry.home_xyz_cm[:2]) if object_xy is None else tuple(object_xy)
        plant.place_object(Static(*xy))
        plant.step(settle_s)
        frame = plant.snap()
        mpimg.imsave(out / "grey.png", frame.grey, cmap="gray", vmin=0, vmax=255)
        mpimg.imsave(out / "binary.png", frame.binary.astype(np.uint8) * 255, cmap="gray", vmin=0, vmax=255)
        info = {
            "seed": seed, "t_s": frame.t_s, "joints_deg": np.degrees(plant.joints()).round(4).tolist(),
            "T_base_link5_cm": frame.T_base_link5.round(5).tolist(), "object_xy_cm": list(xy),
            "image_size_px": list(frame.grey.shape[::-1]), "object_pixels": int(frame.binary.sum()),
            "plant_file": spec.source, "wall_s": round(time.perf_counter() - t_wall, 3), "version": __version__,
        }
    write_json_atomic(out / "snapshot.json", info)
    return info


def run_static_imaging(out: Path, spec: PlantSpec, seed: int, measurements: int | None = None,
                       **run) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Table 4.1 with every centre method; also methods.csv, acf.csv/png, allan.csv/png."""
    t_wall = time.perf_counter()
    protocol = load_protocol(stat.EXPERIMENT)
    n = int(protocol["measurements"] if measurements is None else measurements)
    tasks = stat.make_tasks(spec, protocol, seed, n)
    results = _run(stat.static_run, tasks, out, run)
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
                   protocol={**protocol, "measurements": n}, **_run_info(run),
                   units="zoomed px from the top-left pixel's centre (Table 4.1); std with ddof=1",
                   counts_by_method={m: status_counts(g) for m, g in trials.groupby("method")})
    comp = write_results(out, stat.EXPERIMENT, stat.TABLE, trials, summary, man)
    return summary, comp


def run_repeatability(out: Path, spec: PlantSpec, cal: Calibration, seed: int, trials_n: int | None = None,
                      **run) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Repeatability: trials.csv, summary.csv, comparison.csv, manifest.json, repeatability.png."""
    t_wall = time.perf_counter()
    protocol = load_protocol(rep.EXPERIMENT)
    n = int(protocol["trials"] if trials_n is None else trials_n)
    tasks = rep.make_tasks(spec, protocol, calibration_task(cal), seed, n)
    trials = pd.DataFrame(_run(rep.repeat_trial, tasks, out, run))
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
                   time.perf_counter() - t_wall, protocol={**protocol, "trials": n}, **_run_info(run),
                   calibration=cal.source, units="full-frame px (X = 2x - 256, Y = 2y - 240); std with ddof=1")
    comp = write_results(out, rep.EXPERIMENT, rep.TABLE, trials, summary, man)
    return summary, comp


def run_timing(out: Path, spec: PlantSpec, cal: Calibration, seed: int, runs: int | None = None,
               **run) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Timing: trials.csv (one row per run), summary.csv, comparison.csv, manifest.json, timing.png."""
    t_wall = time.perf_counter()
    protocol = load_protocol(tim.EXPERIMENT)
    intercept = load_protocol("intercept")
    n = int(protocol["runs"] if runs is None else runs)
    tasks = tim.make_tasks(spec, protocol, intercept, calibration_task(cal), seed, n)
    trials = pd.DataFrame(_run(tim.timing_run, tasks, out, run))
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
                   **_run_info(run), calibration=cal.source,
                   units="calculation_time: wall s on this machine; robot_move_time: sim s")
    comp = write_results(out, tim.EXPERIMENT, tim.TABLE, trials, summary, man)
    return summary, comp


def run_intercept(out: Path, spec: PlantSpec, cal: Calibration, seed: int, motions, horizons,
                  trials_n: int | None = None, estimator: str = "thesis", latency="thesis",
                  experiment: str = "intercept", images: int | None = None, interval_s: float | None = None,
                  **run) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Table 4.2 rows for ``motions`` (linear-x, linear-y, circular) x ``horizons`` (s):
    trials.csv, summary.csv, comparison.csv, manifest.json, table-4.2.png."""
    t_wall = time.perf_counter()
    protocol = load_protocol("intercept")
    n = int(protocol["trials"] if trials_n is None else trials_n)
    lat = float(protocol["latency_s"]) if latency == "thesis" else latency
    tasks = icp.make_tasks(spec, protocol, calibration_task(cal), seed, motions, horizons, n, estimator, lat,
                           images, interval_s)
    trials = pd.DataFrame(_run(icp.intercept_trial, tasks, out, run))
    summary = icp.summarise(trials)
    _plot_table_42(summary, out / "table-4.2.png")
    man = manifest(experiment, seed, spec.as_dict(), status_counts(trials), float(trials.sim_s.sum()),
                   time.perf_counter() - t_wall, protocol={**protocol, "trials": n}, **_run_info(run),
                   motions=list(motions), horizons_s=[float(h) for h in horizons], estimator=estimator,
                   images=tasks[0]["images"], interval_s=tasks[0]["interval_s"],
                   latency_s=lat, calibration=cal.source, summary_columns=icp.SUMMARY_COLUMNS,
                   units="full-frame px (X = 2x - 256, Y = 2y - 240); err = object centre minus laser spot")
    comp = write_results(out, experiment, icp.TABLE, trials, summary, man)
    return summary, comp


def _plot_table_42(summary: pd.DataFrame, path: Path) -> None:
    from .reference import thesis_tables

    ref = thesis_tables()
    ref = ref[ref.table == icp.TABLE]
    groups = [(m, a) for m, a in summary[["motion", "axis"]].drop_duplicates().itertuples(index=False)]
    plt = _plt()
    fig, axes = plt.subplots(1, len(groups), figsize=(4.5 * len(groups), 4), squeeze=False)
    for ax, (motion, axis) in zip(axes[0], groups):
        g = summary[(summary.motion == motion) & (summary.axis == axis)].sort_values("horizon")
        for q, colour in (("x", "C0"), ("y", "C1")):
            ax.errorbar(g.horizon, g[f"mean_err_{q}"], yerr=g[f"std_{q}"], color=colour, marker="o", capsize=3,
                        label=f"simulated |err {q}|")
            th = ref[ref.row.isin(g.row) & (ref.quantity == f"mean_err_{q}")].set_index("row").reindex(g.row)
            ax.plot(g.horizon, th.value.to_numpy(), color=colour, ls="--", marker="s", mfc="none",
                    label=f"thesis {q}")
        ax.set(title=f"{motion} {axis}".strip(), xlabel="estimation time T (s)", ylabel="mean error (full-frame px)")
        ax.legend(fontsize=8)
    fig.suptitle("Table 4.2: overall system error, simulated (bars: sd) and thesis")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_kalman(out: Path, spec: PlantSpec, seed: int, linear_dir: Path, static_dir: Path,
               progress: Progress = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Figs 4.1-4.3 from the linear Table 4.2 runs and the static-imaging scatter:
    figure-4.{1,2,3}.png and .csv, trials.csv (the circle observations), summary.csv
    (= Fig 4.1's numbers), manifest.json.
    The thesis gives these as figures only, so comparison.csv has no lines."""
    from .output import write_json_atomic
    from .seeding import derive_seed

    t_wall = time.perf_counter()
    protocol = load_protocol(kal.EXPERIMENT)
    linear = _read_results(linear_dir / "trials.csv", "intercept-linear")
    static = _read_results(static_dir / "summary.csv", "static-imaging")
    sigma = kal.measurement_sigma_px(static, int(spec.camera.zoom))
    dt = float(protocol["interval_s"])
    with progress(3) if progress else nullcontext() as bar:
        curve = kal.filter_variance_curve(sigma, protocol["prediction_times_s"], dt, int(protocol["fig41_images"]),
                                          float(protocol["fig41_accel_std_px_s2"]))
        system = kal.system_variances(linear)
        fig41 = curve.merge(system, on="prediction_time_s", how="outer").sort_values("prediction_time_s")
        if bar is not None:
            bar.update(1)
        obs = kal.circle_observations(spec, derive_seed(seed, kal.EXPERIMENT, "circle"),
                                      float(protocol["circle_duration_s"]), dt)
        fig42 = kal.filter_circle(obs, dt, sigma, float(protocol["circle_accel_std_px_s2"]))
        if bar is not None:
            bar.update(1)
        fig43 = kal.linear_predictor_on_circle(obs, dt, float(protocol["fig43_horizon_s"]))
        kal.plot_figures(curve, system, fig42, fig43, out)
        if bar is not None:
            bar.update(1)
    circle_seed = derive_seed(seed, kal.EXPERIMENT, "circle")
    write_csv(out / "trials.csv", obs.assign(seed=circle_seed,
                                             status=np.where(obs.obs_x.notna(), "ok", "lost")))
    write_csv(out / "figure-4.1.csv", fig41)
    write_csv(out / "figure-4.2.csv", fig42)
    write_csv(out / "figure-4.3.csv", fig43)
    write_csv(out / "summary.csv", fig41.assign(row=[f"T={t:g}" for t in fig41.prediction_time_s]))
    comp = pd.DataFrame(columns=["experiment", "row", "quantity", "simulated", "thesis", "ratio"])
    write_csv(out / "comparison.csv", comp)
    write_json_atomic(out / "manifest.json", manifest(
        kal.EXPERIMENT, seed, spec.as_dict(), {"ok": int(fig42.obs_x.notna().sum()),
                                               "lost": int(fig42.obs_x.isna().sum())},
        float(protocol["circle_duration_s"]) + 1.0, time.perf_counter() - t_wall, protocol=protocol,
        measurement_sigma_px=sigma, linear_trials=str(linear_dir / "trials.csv"),
        static_summary=str(static_dir / "summary.csv"),
        units="full-frame px; variances px^2; the thesis gives Figs 4.1-4.3 as plots only (no numbers to compare)"))
    return fig41, comp


def require_results(path: Path, command: str) -> Path:
    """``path``, or FileNotFoundError naming the command that makes it."""
    if not Path(path).exists():
        raise FileNotFoundError(f"{path} not found; make it with `p5 {command}` (or point to its folder)")
    return Path(path)


def _read_results(path: Path, command: str) -> pd.DataFrame:
    return pd.read_csv(require_results(path, command))


#: The experiments `p5 reproduce` runs after the snapshot and the calibration, in order.
REPRODUCE_ORDER = ("static-imaging", "repeatability", "timing", "intercept-linear", "intercept-circular", "kalman",
                   "compare-estimators", "shape-bias", "laser-depth", "servo", "grasp")


def reproduce_all(root: Path, seed: int = 0, quick: dict | None = None, workers: int = 1, scheduler=None,
                  resume: bool = False, progress=None, on_step=None, faults: dict | None = None) -> Path:
    """Every experiment into ``root/NAME`` and ``root/REPORT.md``.  ``quick``: reduced
    counts by name; ``resume``: keep complete experiments, continue the interrupted one;
    ``progress(label)`` gives a progress factory; ``on_step(name, seconds, comparison)``."""
    from .calibration import ensure_calibration
    from .plant import load_spec
    from .report import write_report

    clean = load_spec()
    spec = clean.with_faults(faults or {})  # the experiments run under the faults, the calibration clean
    q = quick or {}
    run = {"workers": workers, "scheduler": scheduler, "resume": resume}
    horizons = [float(h) for h in load_protocol("intercept")["horizons_s"]]
    bar = (lambda name: progress(name)) if progress else (lambda name: None)
    done = on_step or (lambda name, seconds, comp: None)

    t = time.perf_counter()
    snap = root / "snapshot"
    if not (resume and (snap / "snapshot.json").exists()):
        snap.mkdir(parents=True, exist_ok=True)
        run_snapshot(snap, clean, seed)
    done("snapshot", time.perf_counter() - t, None)
    t = time.perf_counter()
    cal = ensure_calibration(root / "calibration", clean, seed, resume)
    done("calibration", time.perf_counter() - t, None)
    steps = {
        "static-imaging": lambda d: run_static_imaging(d, spec, seed, q.get("static-imaging"), **run,
                                                        progress=bar("static-imaging")),
        "repeatability": lambda d: run_repeatability(d, spec, cal, seed, q.get("repeatability"), **run,
                                                      progress=bar("repeatability")),
        "timing": lambda d: run_timing(d, spec, cal, seed, q.get("timing"), **run, progress=bar("timing")),
        "intercept-linear": lambda d: run_intercept(d, spec, cal, seed, ["linear-y", "linear-x"], horizons,
                                                    q.get("intercept"), experiment="intercept-linear", **run,
                                                    progress=bar("intercept-linear")),
        "intercept-circular": lambda d: run_intercept(d, spec, cal, seed, ["circular"], horizons, q.get("intercept"),
                                                      experiment="intercept-circular", **run,
                                                      progress=bar("intercept-circular")),
        "kalman": lambda d: run_kalman(d, spec, seed, root / "intercept-linear", root / "static-imaging",
                                       progress=bar("kalman")),
        "servo": lambda d: run_servo(d, spec, cal, seed, duration_s=q.get("servo"), **run, progress=bar("servo")),
        "grasp": lambda d: run_grasp(d, spec, seed, trials=q.get("grasp"), **run, progress=bar("grasp")),
        "laser-depth": lambda d: run_laser_depth(d, spec, cal, seed, **run, progress=bar("laser-depth")),
        "shape-bias": lambda d: run_shape_bias(d, spec, seed, q.get("shape-bias"), **run, progress=bar("shape-bias")),
        "compare-estimators": lambda d: run_compare_estimators(d, spec, cal, seed, root / "static-imaging",
                                                               q.get("compare-estimators"), **run,
                                                               progress=bar("compare-estimators")),
    }
    for name in REPRODUCE_ORDER:
        t = time.perf_counter()
        d = root / name
        d.mkdir(parents=True, exist_ok=True)
        if resume and is_complete(d):
            comp = pd.read_csv(d / "comparison.csv")
        else:
            _, comp = steps[name](d)
        done(name, time.perf_counter() - t, comp)
    return write_report(root)


def run_compare_estimators(out: Path, spec: PlantSpec, cal: Calibration, seed: int, static_dir: Path,
                           trials_n: int | None = None, **run) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Estimator x motion x horizon x look on the Table 4.2 trial: estimators.csv (mean and
    RMS error magnitude, the Cramer-Rao bound, efficiency), trials.csv, estimators.png."""
    from .estimation.bounds import crlb_circular, crlb_linear

    t_wall = time.perf_counter()
    protocol = load_protocol("compare-estimators")
    intercept = load_protocol("intercept")
    n = int(protocol["trials"] if trials_n is None else trials_n)
    static = _read_results(static_dir / "summary.csv", "static-imaging")
    sigma = kal.measurement_sigma_px(static, int(spec.camera.zoom))
    allan = _read_results(static_dir / "allan.csv", "static-imaging")
    cal_task = calibration_task(cal)
    tasks = []
    for est in protocol["estimators"]:
        for images, interval in protocol["looks"]:
            if est.startswith("thesis") and int(images) != 3:
                continue
            tasks += icp.make_tasks(spec, intercept, cal_task, seed, protocol["motions"], protocol["horizons_s"], n,
                                    est, float(intercept["latency_s"]), int(images), float(interval))
    trials = pd.DataFrame(_run(icp.intercept_trial, tasks, out, run))
    trials["motion_name"] = [f"{m}-{a}" if a else m for m, a in zip(trials.motion, trials.axis.fillna(""))]
    trials["err"] = np.hypot(trials.err_x, trials.err_y)
    r_px = float(spec.targets.circle_radius_cm) * float(spec.camera.px_per_cm_full)
    w = 2 * np.pi * float(spec.targets.circle_rpm) / 60.0
    lines = []
    keys = ["estimator", "motion_name", "horizon", "images", "interval_s"]
    for (est, motion, T, images, interval), g in trials.groupby(keys, sort=False):
        ok = g[g.status == "ok"]
        spacing = float(((g.t3_s - g.t1_s) / max(images - 1, 1)).median())
        t_img = np.arange(images) * spacing - (images - 1) * spacing
        sigma_short = short_term_sigma_px(allan, spacing, int(spec.camera.zoom))
        crlb = (lambda s_px: crlb_circular(t_img, T, s_px, r_px, w)) if motion == "circular" else \
            (lambda s_px: crlb_linear(t_img, T, s_px))
        bound, bound_short = crlb(sigma), crlb(sigma_short)
        rms = float(np.sqrt(np.mean(ok.err ** 2))) if len(ok) else np.nan
        lines.append({"estimator": est, "motion": motion, "horizon": T, "images": int(images), "interval": interval,
                      "trials": len(g), "mean_err": float(ok.err.mean()) if len(ok) else np.nan, "rms_err": rms,
                      "bound": bound, "efficiency": rms / bound, "ok": len(ok), "lost": int((g.status == "lost").sum()),
                      "look_s": round(spacing * (images - 1), 4), "sigma_short_px": sigma_short,
                      "bound_short": bound_short, "efficiency_short": rms / bound_short})
    table = pd.DataFrame(lines)
    write_csv(out / "estimators.csv", table)
    _plot_estimators(table, out / "estimators.png")
    man = manifest("compare-estimators", seed, spec.as_dict(), status_counts(trials), float(trials.sim_s.sum()),
                   time.perf_counter() - t_wall, protocol={**protocol, "trials": n}, **_run_info(run),
                   calibration=cal.source, measurement_sigma_px=sigma,
                   units="full-frame px; err = |object centre minus laser spot| per trial; bound: Cramer-Rao "
                         "RMS bound for white centre noise of measurement_sigma_px (Table 4.1's scatter); "
                         "bound_short: the same for sigma_short_px, the static run's Allan deviation at the "
                         "image spacing (the scatter's fast part; the slow part is common to a look)")
    summary = table.assign(row=[f"{r.estimator} {r.motion} T={r.horizon:g} n={r.images}" for r in table.itertuples()])
    comp = write_results(out, "compare-estimators", "none", trials.drop(columns=["motion_name"]), summary, man)
    return table, comp


def short_term_sigma_px(allan: pd.DataFrame, tau_s: float, zoom: int) -> float:
    """The static run's Allan deviation at averaging time ``tau_s`` (log-log interpolation,
    mean over runs and axes), in full-frame px: the frame-to-frame part of the scatter."""
    a = allan.groupby("tau_s").allan_dev_px.mean()
    tau = float(np.clip(tau_s, a.index.min(), a.index.max()))
    return float(zoom * np.exp(np.interp(np.log(tau), np.log(a.index.to_numpy()), np.log(a.to_numpy()))))


def _plot_estimators(table: pd.DataFrame, path: Path) -> None:
    plt = _plt()
    looks = table[["images", "look_s"]].drop_duplicates().sort_values("images")
    motions = list(dict.fromkeys(table.motion))
    fig, axes = plt.subplots(len(looks), len(motions), figsize=(4.5 * len(motions), 3.8 * len(looks)),
                             squeeze=False, sharey="col")
    for i, lk in enumerate(looks.itertuples()):
        for j, motion in enumerate(motions):
            ax = axes[i][j]
            g = table[(table.images == lk.images) & (table.motion == motion)]
            for est, h in g.groupby("estimator", sort=False):
                ax.semilogy(h.horizon, h.mean_err, marker="o", label=est)
            b = g.groupby("horizon").bound.first()
            ax.semilogy(b.index, b.values, "k--", label="Cramer-Rao bound (RMS)")
            ax.set(title=f"{motion}, {lk.images} images over {lk.look_s:.2f} s", xlabel="T (s)",
                   ylabel="mean |error| (full-frame px)")
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_shape_bias(out: Path, spec: PlantSpec, seed: int, measurements: int | None = None,
                   **run) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Centre bias of every method on the disk, a turned square and a turned rectangle:
    trials.csv, summary.csv, shapes.png, manifest.json (no thesis numbers to compare)."""
    from .protocols import shape_bias as shp

    t_wall = time.perf_counter()
    protocol = load_protocol(shp.EXPERIMENT)
    n = int(protocol["measurements"] if measurements is None else measurements)
    results = _run(shp.shape_run, shp.make_tasks(spec, protocol, seed, n), out, run)
    trials = pd.DataFrame([r for res in results for r in res["rows"]])
    summary = shp.summarise(trials)
    plt = _plt()
    shapes = list(dict.fromkeys(summary["shape"]))
    fig, ax = plt.subplots(figsize=(7, 4))
    width = 0.8 / len(protocol["methods"])
    for k, m in enumerate(protocol["methods"]):
        g = summary[summary.method == m].set_index("shape").reindex(shapes)
        ax.bar(np.arange(len(shapes)) + k * width, g.bias, width, label=m)
    ax.set_xticks(np.arange(len(shapes)) + 0.4 - width / 2, shapes, fontsize=8)
    ax.set(ylabel="|mean centre - true centre| (zoomed px)", title="centre bias by shape and method")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "shapes.png", dpi=110)
    plt.close(fig)
    man = manifest(shp.EXPERIMENT, seed, spec.as_dict(), status_counts(trials), sum(r["sim_s"] for r in results),
                   time.perf_counter() - t_wall, protocol={**protocol, "measurements": n}, **_run_info(run),
                   units="zoomed px from the top-left; bias = mean centre minus the pinhole projection of the "
                         "true centre; off_moments = distance from the moments centroid's mean")
    comp = write_results(out, shp.EXPERIMENT, "none", trials, summary, man)
    return summary, comp


def run_laser_depth(out: Path, spec: PlantSpec, cal: Calibration, seed: int, **run) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Holding a fixed height over a step and a ramp from the laser spot's image shift:
    trials.csv (one row per traverse step), summary.csv, laser-depth.png, manifest.json."""
    from .protocols import laser_depth as ld

    t_wall = time.perf_counter()
    protocol = load_protocol(ld.EXPERIMENT)
    results = _run(ld.depth_run, ld.make_tasks(spec, protocol, calibration_task(cal), seed), out, run)
    trials = pd.DataFrame([r for res in results for r in res["rows"]])
    summary = ld.summarise(trials)
    plt = _plt()
    surfaces = list(dict.fromkeys(trials.surface))
    fig, axes = plt.subplots(1, len(surfaces), figsize=(5.5 * len(surfaces), 4), squeeze=False)
    for ax, surf in zip(axes[0], surfaces):
        g = trials[trials.surface == surf]
        ax.plot(g.x_cm, g.surface_under_camera_cm, "k-", label="surface under the camera")
        ax.plot(g.spot_x_cm, g.height_measured_cm, "o", ms=3, label="height from the laser spot")
        ax.plot(g.x_cm, g.z_link5_cm - protocol["standoff_cm"], "-", label="link 5 minus the standoff")
        ax.set(title=surf, xlabel="base x (cm)", ylabel="height (cm)")
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "laser-depth.png", dpi=110)
    plt.close(fig)
    man = manifest(ld.EXPERIMENT, seed, spec.as_dict(), status_counts(trials), sum(r["sim_s"] for r in results),
                   time.perf_counter() - t_wall, protocol=protocol, **_run_info(run), calibration=cal.source,
                   depth_calibration=[{k: r[k] for k in ("k", "cx", "spot_dx_cm")} for r in results],
                   units="cm; standoff_error = link-5 height above the surface under it minus the standoff")
    comp = write_results(out, ld.EXPERIMENT, "none", trials, summary, man)
    return summary, comp


def run_servo(out: Path, spec: PlantSpec, cal: Calibration, seed: int,
              targets=("static", "linear", "linear-y", "circular"),
              duration_s: float | None = None, **run) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Closed-loop servoing of the laser onto the disk for each target motion: trials.csv
    (one row per frame), summary.csv, servo.png, manifest.json."""
    from .seeding import derive_seed
    from .servo.loop import servo_run

    t_wall = time.perf_counter()
    protocol = load_protocol("servo")
    if duration_s is not None:
        protocol = {**protocol, "duration_s": float(duration_s)}
    tasks = [{"spec": spec.as_dict(), "calibration": calibration_task(cal), "seed": derive_seed(seed, "servo", tg),
              "target": tg, **protocol} for tg in targets]
    results = _run(servo_run, tasks, out, run)
    trials = pd.DataFrame([{"target": r["target"], "seed": r["seed"], "status": r["status"], **row}
                           for r in results for row in r["rows"]])
    lines = []
    for r in results:
        g = trials[trials.target == r["target"]]
        steady = g[g.t_s >= protocol["steady_after_s"]]
        below = g[g.err_px < 1.0]
        lines.append({"row": r["target"], "status": r["status"], "frames": len(g),
                      "time_to_1px_s": float(below.t_s.min()) if len(below) else np.nan,
                      "steady_rms_px": float(np.sqrt(np.mean(steady.err_px ** 2))) if len(steady) else np.nan,
                      "steady_max_px": float(steady.err_px.max()) if len(steady) else np.nan,
                      "final_depth_cm": float(g.depth_est_cm.iloc[-1]) if len(g) else np.nan})
    summary = pd.DataFrame(lines)
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for tg, g in trials.groupby("target", sort=False):
        axes[0].semilogy(g.t_s, g.err_px.clip(lower=1e-2), lw=0.8, label=tg)
        axes[1].plot(g.t_s, np.hypot(g.u_x_cm_s, g.u_y_cm_s), lw=0.8, label=tg)
        axes[2].plot(g.t_s, g.depth_est_cm, lw=0.8, label=tg)
    axes[0].set(xlabel="t (s)", ylabel="|disk - laser| (full-frame px)", title="servo error")
    axes[1].set(xlabel="t (s)", ylabel="|camera velocity command| (cm/s)", title="commands")
    axes[2].set(xlabel="t (s)", ylabel="estimated depth (cm)", title="on-line depth (true: 55 cm)")
    for ax in axes:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "servo.png", dpi=110)
    plt.close(fig)
    runs_by_status = pd.Series([r["status"] for r in results]).value_counts().sort_index()
    man = manifest("servo", seed, spec.as_dict(), {str(k): int(v) for k, v in runs_by_status.items()},
                   sum(r["sim_s"] for r in results), time.perf_counter() - t_wall, protocol=protocol,
                   **_run_info(run), calibration=cal.source, targets=list(targets),
                   statuses={r["target"]: r["status"] for r in results},
                   frames={r["target"]: len(r["rows"]) for r in results},
                   units="full-frame px (error = disk centre minus the laser's calibrated pixel); cm/s; cm")
    comp = write_results(out, "servo", "none", trials, summary, man)
    return summary, comp


#: grasp summary.csv's columns (issue 7's contract), then the failures by class.
GRASP_SUMMARY_COLUMNS = ["target", "trials", "successes", "success_rate", "mean_time_s"]


def run_grasp(out: Path, spec: PlantSpec, seed: int, targets=("static", "linear", "circular"),
              trials: int | None = None, **run) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Grasp attempts on each target motion (p5cli/servo/grasp.py): trials.csv (one row per
    attempt), summary.csv (per target: success rate, mean time to grasp, failures by class),
    trace.csv (every frame of each target's first attempt), grasp.png, manifest.json."""
    from .seeding import derive_seed
    from .servo.grasp import grasp_attempt

    t_wall = time.perf_counter()
    protocol = load_protocol("grasp")
    n = int(protocol["trials"] if trials is None else trials)
    tasks = [{"spec": spec.as_dict(), "seed": derive_seed(seed, "grasp", tg, i), "trial": i, "target": tg,
              "keep_trace": i == 0, **protocol} for tg in targets for i in range(n)]
    results = _run(grasp_attempt, tasks, out, run)
    cols = ["trial", "seed", "target", "status", "time_s", "phase_reached", "frames", "sim_s"]
    trials_df = pd.DataFrame([{k: r[k] for k in cols} for r in results], columns=cols)
    trace = pd.DataFrame([{"target": r["target"], "trial": r["trial"], **row} for r in results for row in r["trace"]])
    lines = []
    for tg in targets:
        g = trials_df[trials_df.target == tg]
        ok = g[g.status == "ok"]
        faulted = g.status.str.startswith("fault:")
        fails = g[(g.status != "ok") & ~faulted].status.value_counts().sort_index()
        clean = len(g) - int(faulted.sum())  # attempts an injected fault touched count in neither the rate nor the time
        lines.append({"target": tg, "trials": len(g), "successes": len(ok),
                      "success_rate": len(ok) / clean if clean else np.nan,
                      "mean_time_s": float(ok.time_s.mean()) if len(ok) else np.nan,
                      "std_time_s": float(ok.time_s.std(ddof=1)) if len(ok) > 1 else np.nan,
                      "failures": "; ".join(f"{k} {v}" for k, v in fails.items()),
                      **({"faulted": int(faulted.sum())} if faulted.any() else {})})
    summary = pd.DataFrame(lines)
    write_csv(out / "trace.csv", trace)
    plt = _plt()
    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    for tg, g in trace.groupby("target", sort=False):
        axes[0].plot(g.t_s, g.z_true_cm, lw=0.9, label=f"{tg} true")
        axes[0].plot(g.t_s, g.z_est_cm, lw=0.9, ls="--", label=f"{tg} estimated")
        axes[1].semilogy(g.t_s, g.err_px.clip(lower=1e-2), lw=0.8, label=tg)
    axes[0].axhline(spec.gripper.finger_length_cm - spec.mount.drop_cm - protocol["grip_depth_cm"], color="k",
                    lw=0.6, ls=":")
    axes[0].set(xlabel="t (s)", ylabel="depth of the object's top (cm)", title="first attempt: approach (goal dotted)")
    axes[1].set(xlabel="t (s)", ylabel="|centroid - axis| (full-frame px)", title="first attempt: centring")
    ok = trials_df[trials_df.status == "ok"]
    for tg, g in ok.groupby("target", sort=False):
        axes[2].hist(g.time_s, bins=20, alpha=0.6, label=tg)
    axes[2].set(xlabel="time to grasp (s)", ylabel="attempts", title="successful attempts")
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "grasp.png", dpi=110)
    plt.close(fig)
    man = manifest("grasp", seed, spec.as_dict(), status_counts(trials_df), float(trials_df.sim_s.sum()),
                   time.perf_counter() - t_wall, protocol=protocol, **_run_info(run), targets=list(targets),
                   trials_per_target=n, units="s (sim time from the attempt's start to both fingers on the object)")
    comp = write_results(out, "grasp", "none", trials_df, summary, man)
    return summary, comp
