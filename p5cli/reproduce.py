"""``p5 snapshot`` and ``p5 reproduce``: what the wrist camera sees, and every experiment
of the registry in order into one folder with REPORT.md."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .experiment import Context
from .lazy import lazy_module
from .provenance import study_state
from .runner import RunOptions, is_complete, made_by, run_experiment

pd = lazy_module("pandas", __name__, "pd")


def run_snapshot(out: Path, spec, seed: int, joints=None, object_xy=None, settle_s: float = 0.5) -> dict:
    """What the wrist camera sees: grey.png, binary.png and snapshot.json in ``out``."""
    import matplotlib.image as mpimg

    from . import __version__
    from .kinematics import home_joints
    from .output import write_json_atomic
    from .plant import Plant, Static
    from .plots import pyplot

    pyplot()
    t_wall = time.perf_counter()
    with Plant(seed=seed, spec=spec) as plant:
        plant.set_joints(home_joints(spec.geometry.home_xyz_cm) if joints is None else joints)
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
            "plant_file": spec.source, "wall_seconds": round(time.perf_counter() - t_wall, 3), "version": __version__,
        }
    write_json_atomic(out / "snapshot.json", info)
    return info


def quick_counts() -> dict:
    """``p5 reproduce --quick``'s reduced settings, by experiment."""
    from .protocols import EXPERIMENTS

    return {name: exp.quick for name, exp in EXPERIMENTS.items() if exp.quick}


def reproduce_steps(sensitivity: bool = False, also: tuple[str, ...] = (), films: bool = True,
                    speed_curve: bool = False) -> list[str]:
    """The steps ``reproduce_all`` takes, in its order (``also``: the optional experiments
    it adds)."""
    from .protocols import reproduced

    return ["snapshot", "calibration", *(e.name for e in reproduced(also)), *(["films"] if films else []),
            *(["speed-curve"] if speed_curve else []), *(["sensitivity"] if sensitivity else [])]


def kept_study(folder: Path, plant, seed: int | None):
    """The state of the study in ``folder`` when ``p5 reproduce`` keeps it (this code made
    it on ``plant`` from ``seed``; None: any seed), else None: it is run again."""
    state = study_state(folder, plant.as_dict(), seed=seed)
    return state if state.current else None


def reproduce_all(root: Path, seed: int = 0, quick: bool = False, run: RunOptions = RunOptions(),
                  progress=None, on_step=None, faults: dict | None = None, sensitivity: bool = False,
                  plant_file: str | Path | None = None, also: tuple[str, ...] = (), films: bool = True,
                  on_start=None, speed_curve: bool = False, rerun_studies: bool = False, on_reuse=None) -> Path:
    """Every experiment into ``root/NAME`` and ``root/REPORT.md``.  ``quick``: each
    experiment's reduced settings; ``run.resume``: keep complete experiments, continue the
    interrupted one; ``progress(label)`` gives a progress factory for each experiment;
    ``on_start(name)`` as each step (``reproduce_steps``) starts and ``on_step(name, seconds,
    comparison)`` after it (``run.resume`` keeps an experiment only when its manifest holds
    the run's plant); ``sensitivity``: also ``p5
    sensitivity`` (experiments/sensitivity.toml, never reduced: its counts are its own)
    into ``root/sensitivity`` (kept on resume when finished), around the run's plant;
    ``plant_file``: the plant (a name or a file; default the identified plant), with the settings its
    ``[settings.NAME]`` tables fix; ``also``: the optional experiments to run too (those a plain
    reproduction leaves out, e.g. ``grasp-sweep``; never reduced);
    ``films``: one trial of each Table 4.2 motion and one grasp per target filmed into
    ``root/films`` (``p5 record``'s films, binary wrist frames at 10 per sim second; ``quick``:
    one Table 4.2 trial and one grasp); ``speed_curve``: also the linear rows at every speed of
    experiments/speed-curve.toml (``p5cli.speed_curve``, never reduced) into ``root/speed-curve``.

    A study (the sensitivity, the speed curve, an optional experiment such as the grasp
    speed sweep) whose folder already holds a finished run that this code made on this
    plant (``p5cli.provenance.study_state``: the same code digest and plant) is kept
    rather than run again, unless ``rerun_studies``; ``on_reuse(name, state)`` then says
    so.  A stale one (other code, another plant, unfinished) is run again."""
    from dataclasses import replace

    from .calibration import ensure_calibration
    from .plant import load_spec
    from .protocols import EXPERIMENTS, reproduced

    clean = load_spec(plant_file)
    spec = clean.with_faults(faults or {})  # the experiments run under the faults, the calibration clean
    done = on_step or (lambda name, seconds, comp: None)
    start = on_start or (lambda name: None)
    reused = on_reuse or (lambda name, state: None)

    def kept(name: str, seeded: bool = True) -> bool:
        """Whether study ``name``'s folder is kept (then said so); ``seeded``: it ran from
        the reproduction's seed (the sensitivity has its own)."""
        state = None if (rerun_studies or faults) else kept_study(root / name, clean, seed if seeded else None)
        if state is not None:
            reused(name, state)
        return state is not None

    start("snapshot")
    t = time.perf_counter()
    snap = root / "snapshot"
    if not (run.resume and (snap / "snapshot.json").exists()):
        snap.mkdir(parents=True, exist_ok=True)
        run_snapshot(snap, clean, seed)
    done("snapshot", time.perf_counter() - t, None)
    start("calibration")
    t = time.perf_counter()
    cal = ensure_calibration(root / "calibration", clean, seed, run.resume)
    done("calibration", time.perf_counter() - t, None)
    for exp in reproduced(also):
        name = exp.name
        start(name)
        t = time.perf_counter()
        d = root / name
        d.mkdir(parents=True, exist_ok=True)
        if (run.resume and is_complete(d) and made_by(d, spec)) or (name in also and kept(name)):
            comp = pd.read_csv(d / "comparison.csv")
        else:
            settings = exp.default_settings(spec=clean)
            if quick:
                settings = exp.quick_settings(settings)
            ctx = Context(spec, seed, settings, cal if exp.calibration else None,
                          {i.experiment: root / i.experiment for i in exp.inputs})
            _, comp = run_experiment(exp, d, ctx, replace(run, progress=progress(name) if progress else None))
        done(name, time.perf_counter() - t, comp)
    if films:
        from .record import QUICK_FILMS, REFERENCE_FILMS, film_reference

        start("films")
        t = time.perf_counter()
        d = root / "films"
        chosen = QUICK_FILMS if quick else REFERENCE_FILMS
        # kept on resume when every filmed experiment's run is the same plant's (so are its films)
        if not (run.resume and (d / "films.csv").exists()
                and all(made_by(root / name, spec) for name in {name for name, _ in chosen})):

            def settings_of(name):
                settings = EXPERIMENTS[name].default_settings(spec=clean)
                return EXPERIMENTS[name].quick_settings(settings) if quick else settings

            def ctx_of(name, settings):
                return Context(spec, seed, settings, cal if EXPERIMENTS[name].calibration else None, {})

            film_reference(d, settings_of, ctx_of, workers=run.workers, films=chosen)
        done("films", time.perf_counter() - t, None)
    if speed_curve:
        from .speed_curve import run_speed_curve

        start("speed-curve")
        t = time.perf_counter()
        if not kept("speed-curve"):
            run_speed_curve(spec, cal, seed, root / "speed-curve", run,
                            progress=(lambda label: progress(f"speed-curve {label}")) if progress else None)
        done("speed-curve", time.perf_counter() - t, None)
    if sensitivity:
        from .sensitivity import load_sensitivity, run_sensitivity

        start("sensitivity")
        t = time.perf_counter()
        d = root / "sensitivity"
        if not (run.resume and (d / "manifest.json").exists() and made_by(d, clean)) and not kept("sensitivity", seeded=False):
            d.mkdir(parents=True, exist_ok=True)
            run_sensitivity(load_sensitivity(), d, replace(run, progress=None), base=clean)
        done("sensitivity", time.perf_counter() - t, None)
    from .report import write_report

    return write_report(root)
