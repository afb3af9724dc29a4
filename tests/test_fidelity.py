"""The thesis's mechanisms behind Table 4.2's events and the end of a move: the drive's
ratio law, the band-limited slow disturbances, the conditions as measured, the loops as
the thesis ran them, and the identification's pruning."""

import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from p5cli.cli import cli
from p5cli.kinematics import working_joints
from p5cli.plant import Plant
from p5cli.plant.arm import Smooth
from p5cli.plant.spec import SpecError


def test_a_smooth_process_has_its_std_and_no_white_derivative():
    """Smooth: the stationary std is sigma from the first sample on, and over a look's
    image spacing its second difference is far below a first-order process's of the same
    std and time constant (whose derivative is white)."""
    dt, tau, n, size = 1 / 120, 4.0, 12000, 64
    rng = np.random.default_rng(0)
    s = Smooth(rng, 1.0, tau, dt, size)
    xs = np.empty((n, size))
    for k in range(n):
        xs[k] = s.step(rng.standard_normal(size))
    assert np.std(xs[0]) == pytest.approx(1.0, abs=0.25)  # started from its stationary law
    assert np.std(xs) == pytest.approx(1.0, rel=0.1)
    lag = 34  # 17/60 s
    d2 = xs[2 * lag:] - 2 * xs[lag:-lag] + xs[:-2 * lag]
    a = math.exp(-dt / tau)  # the first-order process's: var(x(t+h) - x(t)) = 2 (1 - a^h), etc.
    ou = math.sqrt(2 * (3 - 4 * a ** lag + a ** (2 * lag)))
    assert np.sqrt(np.mean(d2 ** 2)) < ou / 4


def test_the_ratio_law_runs_the_leading_joint_at_v_max_until_the_move_completes(spec):
    """No slow-down zone (ramp_rad = 0, plant.toml's): every tick of a move sends the joint
    with the largest count error at exactly v_max, the others in the ratio of their errors;
    once complete the command is zero and the arm runs on through the velocity loop's lag
    and its gears (the overshoot and vibration at the conclusion of the move)."""
    assert spec.controller.ramp_rad == 0.0 and spec.controller.hold == "tolerance"
    with Plant(seed=1, spec=spec) as plant:
        plant.step(0.3)
        drive = plant.drive
        drive.command(working_joints(104.0, -10.0))
        lead = int(np.argmax(np.abs(drive.target_counts - drive.counts_of(drive.encoder_positions()))))
        vs = []
        while not drive.settled:
            plant.step(drive.tick_s)
            if not drive.settled:
                vs.append(np.abs(drive.v_cmd).max())
        assert len(vs) > 10 and np.allclose(vs, spec.controller.v_max_rad_s)
        e0 = (drive.target_counts - drive.counts_of(drive.encoder_positions()))[lead]  # inside the window, short of it
        after, cmd, E = [], [], []
        for _ in range(12):
            plant.step(drive.tick_s)
            err = drive.target_counts - drive.counts_of(drive.encoder_positions())
            after.append(err[lead])
            E.append(np.abs(err).max())
            cmd.append(np.abs(drive.v_cmd).max())
    assert abs(e0) <= spec.controller.tolerance_counts
    assert cmd[0] == 0  # complete: the CAMAC commands nothing ...
    assert np.ptp(after) >= 3  # ... yet the arm does not stop dead: it coasts and rings on its gears


def test_a_continuous_hold_needs_a_slow_down_zone_and_the_streaming_setup_has_one(spec):
    with pytest.raises(SpecError, match="needs ramp_rad > 0"):
        spec.with_overrides({"controller": {"hold": "continuous"}})
    s = spec.streaming()
    assert s.controller.hold == "continuous" and s.controller.ramp_rad == spec.controller.servo_ramp_rad > 0
    assert s.controller.v_max_rad_s == spec.controller.servo_v_max_rad_s


@pytest.mark.parametrize("key, value", [("linear_speed_px_s", 36.6), ("linear_speed_px_s", 31.6),
                                        ("circle_rpm", 1.6), ("circle_radius_cm", 12.0)])
def test_the_conditions_stay_within_the_thesis_s_figures(spec, key, value):
    with pytest.raises(SpecError, match="outside its admissible range"):
        spec.with_overrides({"targets": {key: value}})


def test_a_change_threshold_at_the_line_s_own_displacement_is_refused_and_the_circle_s_is_not(spec):
    """The listing calls an object still when |DX| and |DY| (INTEGER, images 1 to 3) are
    both below the threshold: it must sit below the line's whole-pixel displacement (Table
    4.2's linear rows are the estimate's), for a circular run too (one program); the circle
    may be called still, which is what the threshold decides there."""
    from dataclasses import replace

    from p5cli.protocols.intercept import (LINEAR, check_change_threshold, circular_displacement_px,
                                           largest_change_px, linear_displacement_px)

    look = LINEAR.default_settings()
    slow = spec.with_overrides({"targets": {"linear_speed_px_s": 31.7}})
    d13 = linear_displacement_px(slow, look)
    assert d13 == pytest.approx(31.7 * 2 * 17 / 60 / 2)  # two 17/60 s spacings, zoomed px
    assert largest_change_px(slow, look) == 7
    check_change_threshold(slow, replace(look, change_px=7), ("linear-x",))
    for motions in (("linear-x",), ("circular",)):
        with pytest.raises(SpecError, match="would call the moving object still; use at most 7"):
            check_change_threshold(slow, replace(look, change_px=8), motions)
    fast = spec.with_overrides({"targets": {"linear_speed_px_s": 36.5}})
    assert largest_change_px(fast, look) == 9  # the range's top: the fastest admissible line
    r = spec.targets.circle_radius_cm * spec.camera.px_per_cm_full / 2
    w = 2 * math.pi * spec.targets.circle_rpm / 60
    assert circular_displacement_px(spec, look) == pytest.approx(2 * r * math.sin(w * 17 / 60) / math.sqrt(2))
    check_change_threshold(spec, replace(look, change_px=6), ("circular",))  # above the circle's ~5.1 px: admitted
    check_change_threshold(slow, replace(look, change_px=9, estimator="cv"), ("linear-x", "circular"))  # not the listing


def test_the_thesis_s_sigma_r_is_read_with_its_decimal_point():
    from p5cli.reference import READINGS, thesis_tables, thesis_value

    assert thesis_value("repeatability", "100 trials", "std_r") == 3.5
    raw = pd.read_csv(__import__("importlib.resources").resources.files("p5cli.data") / "thesis_tables.csv")
    assert float(raw[(raw.table == "repeatability") & (raw.quantity == "std_r")].value.iloc[0]) == 35.0
    t = thesis_tables()
    assert "lost decimal point" in t[(t.table == "repeatability") & (t.quantity == "std_r")].note.iloc[0]
    assert len(READINGS) == 1


def test_a_row_s_loops_run_as_a_chain_that_carries_prev(tmp_path, calibration_file):
    """loops = "chain": one plant per row, the arm moved home between loops, PREV carried
    (each loop's PREV is where the last loop sent the arm); the chain's first loop is the
    trial run alone; the same numbers on 1 and 2 workers."""
    outs = {}
    for w in (1, 2):
        out = tmp_path / f"w{w}"
        res = CliRunner().invoke(cli, ["intercept-linear", "--trials", 3, "--horizon", "3", "--out", str(out),
                                       "--calibration", str(calibration_file), "--plant", "documented", "--workers", str(w)])
        assert res.exit_code == 0, res.output
        outs[w] = pd.read_csv(out / "trials.csv")
    t = outs[1]
    pd.testing.assert_frame_equal(t.drop(columns=["calc_wall_s"]), outs[2].drop(columns=["calc_wall_s"]))
    for _, g in t.groupby("row"):
        g = g.sort_values("trial")
        assert g.home_s.iloc[0] == 0 and (g.home_s.iloc[1:] > 0).all() and g.t_start_s.is_monotonic_increasing
        sent = g[g.status == "ok"]
        assert len(sent) >= 2
        assert np.allclose(sent.prev_x_cm, sent.target_x_cm) and np.allclose(sent.prev_y_cm, sent.target_y_cm)
    from p5cli.protocols.intercept import intercept_trial, look_tasks, LINEAR
    from p5cli.calibration import load_calibration
    from p5cli.plant import load_spec
    from dataclasses import replace

    spec = load_spec("documented")
    look = replace(LINEAR.default_settings(), horizons_s=(3.0,), trials=1, motions=("linear-y",))
    alone = intercept_trial(look_tasks(spec, load_calibration(calibration_file), look, 0)[0])
    first = t[(t.row == "linear y T=3") & (t.trial == 0)].iloc[0]
    assert alone.err_x == first.err_x and alone.err_y == first.err_y and alone.seed == first.seed


def test_the_static_run_measures_its_within_burst_second_difference(tmp_path):
    out = tmp_path / "si"
    res = CliRunner().invoke(cli, ["static-imaging", "--trials", 3, "--out", str(out), "--held-series", "0,0"])
    assert res.exit_code == 0, res.output
    bursts = pd.read_csv(out / "bursts.csv")
    assert len(bursts) == 10 * 20 and set(bursts.columns) >= {"row", "burst", "d2_x", "d2_y", "d2i_x", "d2i_y"}
    assert (bursts.d2i_x == bursts.d2i_x.round()).all()  # INTEGER centres: whole-pixel second differences
    s = pd.read_csv(out / "summary.csv").set_index("row")
    a = s.loc["average"]
    assert a.bursts == 200 and a.d2_rms_x == pytest.approx(s.drop("average").d2_rms_x.mean())
    for q in ("x", "y"):
        assert np.isclose(s.loc["1A", f"d2_rms_{q}"], np.sqrt(np.mean(bursts[bursts.row == "1A"][f"d2_{q}"] ** 2)))
        assert s.loc["1A", f"events_{q}"] == (bursts[bursts.row == "1A"][f"d2i_{q}"] != 0).mean()


def test_the_summary_counts_events_and_medians_beside_the_means():
    from p5cli.output import comparison
    from p5cli.protocols.intercept import summarise_table

    rows = []
    for i, (ex, ey, d2x) in enumerate([(1, 20, 0), (1, 22, 0), (60, 21, 2), (2, 19, 0)]):
        rows.append({"row": "linear y T=5", "motion": "linear", "axis": "y", "horizon": 5.0, "status": "ok",
                     "err_x": ex, "err_y": ey, "d2_x": d2x, "d2_y": 0, "branch": "estimate" if i else "catch-up"})
    s = summarise_table(pd.DataFrame(rows))
    r = s.iloc[0]
    assert r.events_x == 0.25 and r.events_y == 0 and r.median_err_x == 1.5 and r.mean_err_x == 16
    assert r.catch_up == 0.25
    comp = comparison("intercept-linear", "4.2", s).set_index("quantity")
    assert comp.at["mean_err_x", "event_fraction"] == 0.25 and comp.at["mean_err_x", "median_simulated"] == 1.5
    assert math.isnan(comp.at["std_x", "event_fraction"])


def test_pruning_skips_the_interception_runs_of_a_candidate_that_cannot_be_best(tmp_path, monkeypatch):
    import p5cli.identify as identify

    ran = []

    def fake_run(factors, x, counts, experiments, seed, folder, run, base=None):
        ran.append(tuple(experiments))

    stats = pd.Series({"repeatability | 100 trials | std_x": 100.0, "repeatability | 100 trials | std_y": 0.5})
    monkeypatch.setattr(identify, "run_plant_point", fake_run)
    monkeypatch.setattr(identify, "point_statistics", lambda folder, exps, static_rows="average", events=False: stats)
    monkeypatch.setattr(identify, "training_move_time", lambda folder, exps: 0.8)
    training = ["repeatability | 100 trials | std_x", "intercept-linear | linear y T=5 | std_x"]
    exps = {"repeatability": {}, "intercept-linear": {"horizons_s": (5.0,)}}
    counts = {"static_measurements": 2, "static_runs": ["A"], "repeatability_trials": 40, "intercept_trials": 24}
    _, pruned = identify.run_candidate((), [], counts, exps, 0, tmp_path, None, None, training, prune_above=1.0)
    assert pruned and ran == [("repeatability",)]  # sigma_x 50x the thesis's: no interception run
    ran.clear()
    _, pruned = identify.run_candidate((), [], counts, exps, 0, tmp_path, None, None, training, prune_above=1e9)
    assert not pruned and ran == [("repeatability",), ("repeatability", "intercept-linear")]


def test_the_speed_curve_runs_the_linear_rows_at_each_speed(tmp_path, calibration_file):
    """Each speed's linear rows with the run's seed, one line per row and axis beside the
    thesis's numbers; a speed the plant refuses (here: one that takes the disk out of a
    narrowed field) is a line with the reason; REPORT's section reads the file."""
    from p5cli.calibration import load_calibration
    from p5cli.plant.spec import DOCUMENTED_PLANT_TOML, load_spec
    from p5cli.runner import RunOptions
    from p5cli.report import speed_curve_section
    from p5cli.speed_curve import SpeedCurveSettings, run_speed_curve

    spec = load_spec(DOCUMENTED_PLANT_TOML)
    s = SpeedCurveSettings(speeds_px_s=(31.7, 36.0), horizons_s=(3.0,), trials=2)
    out = tmp_path / "speed-curve"
    curve = run_speed_curve(spec, load_calibration(calibration_file), 0, out, RunOptions(2, None, False), s)
    assert (curve.refused.fillna("") == "").all()
    good = curve[curve.speed_px_s == 36.0]
    assert set(curve.speed_px_s) == {31.7, 36.0} and len(good) == 4  # two rows x two axes per speed
    assert set(good.role) == {"active", "inactive"} and good.thesis_mean_err.notna().all()
    assert ((good.event_fraction >= 0) & (good.event_fraction <= 1)).all()
    t = pd.read_csv(out / "v36_00" / "trials.csv")
    assert (json_spec(out / "v36_00")["targets"]["linear_speed_px_s"] == 36.0) and len(t) == 4
    assert (out / "speed-curve.png").stat().st_size > 0
    text = "\n".join(speed_curve_section(tmp_path))
    assert "| 36 | linear y T=3 | x (inactive) |" in text and "| 31.7 | linear x T=3 | x (active) |" in text


def json_spec(folder):
    import json

    return json.loads((folder / "manifest.json").read_text())["spec"]


def test_the_reproduction_labels_every_part_of_its_steps():
    """The progress line of a step's part (the speed curve's speeds, the sweeps') counts as
    its step: a reproduction with the speed curve once stopped at its first speed on a
    label it could not place."""
    from p5cli.cli import step_label
    from p5cli.reproduce import reproduce_steps

    steps = reproduce_steps(True, ("grasp-sweep",), speed_curve=True)
    k = steps.index("speed-curve") + 1
    assert step_label(steps, "speed-curve 31.7 px/s") == f"[{k}/{len(steps)}] speed-curve 31.7 px/s"
    assert step_label(steps, "grasp-sweep") == f"[{steps.index('grasp-sweep') + 1}/{len(steps)}] grasp-sweep"
    with pytest.raises(ValueError):
        step_label(reproduce_steps(), "speed-curve 31.7 px/s")  # not a step of a run without it
