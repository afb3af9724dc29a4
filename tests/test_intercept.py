"""Table 4.2's look-then-move trials end to end, the thesis's observations on a reduced
run, and the Kalman figures built on them."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from p5cli.cli import cli

# one xdist worker runs this module, so its reduced Table 4.2 (a module fixture) is made once
pytestmark = pytest.mark.xdist_group("test_intercept")

TRIAL_COLUMNS = {"trial", "seed", "motion", "axis", "horizon", "status", "err_x", "err_y"}


def _run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


@pytest.fixture(scope="module")
def reduced(tmp_path_factory, calibration_file):
    """A reduced Table 4.2: 8 trials per row at T = 3 and 9 s, linear both axes and circular."""
    root = tmp_path_factory.mktemp("t42")
    for cmd, name in (("intercept-linear", "lin"), ("intercept-circular", "circ")):
        res = _run(cmd, "--trials", 8, "--horizon", "3,9", "--out", root / name, "--calibration", calibration_file, "--plant", "documented",
                   "--seed", 11)
        assert res.exit_code == 0, res.output
    return root


def test_outputs_follow_the_contract(reduced):
    lin = reduced / "lin"
    trials = pd.read_csv(lin / "trials.csv")
    assert TRIAL_COLUMNS <= set(trials.columns) and len(trials) == 4 * 8
    assert set(trials.status) <= {"ok", "lost", "unreachable"}
    summary = pd.read_csv(lin / "summary.csv")
    assert list(summary.row) == ["linear y T=3", "linear y T=9", "linear x T=3", "linear x T=9"]
    for col in ("mean_err_x", "mean_err_y", "std_x", "std_y", "mean_signed_err_x", "std_signed_y", "ok"):
        assert col in summary.columns
    # the mean error is the mean absolute error, as the manifest says
    g = trials[(trials.row == "linear x T=9") & (trials.status == "ok")]
    s = summary.set_index("row").loc["linear x T=9"]
    assert s.mean_err_x == pytest.approx(g.err_x.abs().mean()) and s.mean_signed_err_x == pytest.approx(g.err_x.mean())
    man = json.loads((lin / "manifest.json").read_text())
    assert "absolute" in man["summary_columns"]["mean_err_x"] or "|err_x|" in man["summary_columns"]["mean_err_x"]
    comp = pd.read_csv(lin / "comparison.csv")
    assert set(comp.row) == set(summary.row) and len(comp) == 4 * 4 and comp.thesis.notna().all()
    assert (lin / "table-4.2.png").stat().st_size > 0


def test_images_are_a_field_sync_apart(reduced):
    trials = pd.read_csv(reduced / "lin" / "trials.csv")
    # snap, wait 0.25 s, snap: the next vertical sync after 0.25 s + one frame of readout
    assert np.allclose(trials.t3_s - trials.t1_s, 2 * 17 / 60, atol=1e-9)


def test_the_thesis_observations_that_the_plant_reproduces(reduced):
    lin = pd.read_csv(reduced / "lin" / "summary.csv").set_index("row")
    circ = pd.read_csv(reduced / "circ" / "summary.csv").set_index("row")
    trials = pd.read_csv(reduced / "lin" / "trials.csv").query("status == 'ok'")
    for axis in ("x", "y"):
        other = "y" if axis == "x" else "x"
        active = lin.loc[[f"linear {axis} T=3", f"linear {axis} T=9"], f"mean_err_{axis}"]
        # error grows with T
        assert active.iloc[1] > active.iloc[0]
        # the inactive direction's error is below the active one's: on 8 trials per row the median |error|,
        # since the listing's INTEGER centres make a row's errors a few values and a rare pixel flip in a
        # burst (times T/dT) one far off, which decides an 8-trial mean (tests/test_tables.py checks the means)
        rows = trials[trials.axis == axis].groupby("row")
        assert (rows[f"err_{other}"].apply(lambda e: e.abs().median())
                < rows[f"err_{axis}"].apply(lambda e: e.abs().median())).all()
    # circular motion: error grows with T and is worse than linear at T = 9 s
    c3, c9 = (math.hypot(circ.at[f"circular T={t}", "mean_err_x"], circ.at[f"circular T={t}", "mean_err_y"])
              for t in (3, 9))
    assert c9 > 2 * c3
    assert c9 > lin.at["linear x T=9", "mean_err_x"] and c9 > lin.at["linear y T=9", "mean_err_y"]


def test_run_intercept_alias_and_measured_latency(tmp_path, calibration_file):
    out = tmp_path / "c"
    res = _run("run", "intercept", "--motion", "circular", "--horizon", 5, "--trials", 2, "--out", out,
               "--calibration", calibration_file, "--plant", "documented", "--latency", "measured", "--estimator", "thesis-text")
    assert res.exit_code == 0, res.output
    trials = pd.read_csv(out / "trials.csv")
    assert list(trials.row.unique()) == ["circular T=5"] and (trials.motion == "circular").all()
    # the sim waited this machine's wall time for the calculation (no bound on it: a loaded machine is slower)
    assert np.allclose(trials.latency_s, trials.calc_wall_s) and (trials.latency_s > 0).all()
    assert json.loads((out / "manifest.json").read_text())["settings"]["estimator"] == "thesis-text"


def test_a_horizon_the_arm_cannot_meet_is_late_and_in_the_statistics(tmp_path, calibration_file):
    """T = 1 ms: the calculation's latency and the move take longer, so the final snap is
    not at the predicted time; such a trial is flagged late, its error measured and in the
    statistics (the thesis's program would have tabulated it), and said."""
    out = tmp_path / "late"
    res = _run("intercept-linear", "--axis", "x", "--horizon", "0.001,3", "--trials", 1, "--out", out,
               "--calibration", calibration_file, "--plant", "documented")
    assert res.exit_code == 0, res.output
    trials = pd.read_csv(out / "trials.csv").set_index("horizon")
    assert (trials.status == "ok").all()
    assert trials.at[0.001, "late"] and not trials.at[3.0, "late"]
    assert trials.at[0.001, "t_final_s"] - trials.at[0.001, "t3_s"] > 0.5  # the snap came after the move, ~1 s late
    s = pd.read_csv(out / "summary.csv").set_index("horizon")
    assert s.at[0.001, "late"] == 1 and s.at[0.001, "ok"] == 1 and s.at[3.0, "late"] == 0
    assert s.at[0.001, "mean_err_x"] == pytest.approx(abs(trials.at[0.001, "err_x"]))
    assert "linear x T=0.001: 1 of 1 trials measured; 1 of the measured late" in res.output
    assert "linear x T=3:" not in res.output


@pytest.mark.parametrize("args, needle", [
    (["--horizon", "0"], "horizon"), (["--horizon", "abc"], "horizon"), (["--horizon", "61"], "horizon"),
    (["--horizon", "3,-1"], "horizon"), (["--latency", "soon"], "latency"), (["--estimator", "kalman"], "estimator"),
    (["--axis", "z"], "axis"), (["--trials", "0"], "trials"),
])
def test_bad_intercept_options(tmp_path, args, needle):
    res = _run("intercept-linear", "--out", tmp_path / "o", *args)
    assert res.exit_code == 2 and needle in res.output and "Traceback" not in res.output
    assert not (tmp_path / "o" / "trials.csv").exists()


def test_kalman_figures(tmp_path, reduced):
    static = tmp_path / "si"
    assert _run("static-imaging", "--trials", 5, "--out", static, "--held-series", "0,0").exit_code == 0
    out = tmp_path / "kal"
    res = _run("kalman", "--linear", reduced / "lin", "--static", static, "--out", out)
    assert res.exit_code == 0, res.output
    for n in (1, 2, 3):
        assert (out / f"figure-4.{n}.png").stat().st_size > 0 and (out / f"figure-4.{n}.csv").exists()
    f41 = pd.read_csv(out / "figure-4.1.csv")
    curve = f41.dropna(subset=["filter_var_px2"])
    assert (np.diff(curve.filter_var_px2) > 0).all()  # variance grows with prediction time
    assert set(f41.dropna(subset=["var_x_px2"]).prediction_time_s) == {3.0, 9.0}
    f42 = pd.read_csv(out / "figure-4.2.csv")
    assert 85 <= len(f42) <= 90 and f42.obs_x.notna().all()
    f43 = pd.read_csv(out / "figure-4.3.csv")
    # the filter locks on within a few iterations; the linear predictor on the circle does not
    assert f42.residual_px.iloc[8:].mean() < 3.0
    assert f43.err_px.mean() > 5 * f42.residual_px.iloc[8:].mean()


def test_kalman_needs_the_linear_run(tmp_path):
    res = _run("kalman", "--linear", tmp_path / "none", "--static", tmp_path / "none", "--out", tmp_path / "k")
    assert res.exit_code == 1 and "p5 intercept-linear" in res.output and "Traceback" not in res.output


def test_other_predictors_and_longer_looks(tmp_path, calibration_file):
    out = tmp_path / "cv"
    res = _run("intercept-linear", "--axis", "x", "--estimator", "cv", "--images", 6, "--interval", 0.1,
               "--horizon", 3, "--trials", 2, "--out", out, "--calibration", calibration_file, "--plant", "documented")
    assert res.exit_code == 0, res.output
    trials = pd.read_csv(out / "trials.csv")
    assert (trials.estimator == "cv").all() and (trials.images == 6).all()
    # snap, wait 0.1 s, snap: the next sync after 1/30 + 0.1 s is 8/60 s later
    assert np.allclose(trials.t3_s - trials.t1_s, 5 * 8 / 60, atol=1e-9)
    # timestamps, not the nominal dT: the constant-velocity filter has no 13% speed error
    assert (np.hypot(trials.err_x, trials.err_y) < 10).all()


def test_thesis_estimator_refuses_other_image_counts(tmp_path):
    res = _run("intercept-linear", "--images", 5, "--out", tmp_path / "o")
    assert res.exit_code == 2 and "exactly 3 images" in res.output


def test_compare_estimators(tmp_path, reduced, calibration_file):
    static, noise = tmp_path / "si", tmp_path / "ln"
    assert _run("static-imaging", "--trials", 8, "--out", static, "--held-series", "0,0").exit_code == 0
    assert _run("look-noise", "--trials", 3, "--out", noise, "--calibration", calibration_file,
                "--plant", "documented").exit_code == 0
    out = tmp_path / "cmp"
    res = _run("run", "compare-estimators", "--trials", 1, "--out", out, "--static", static, "--look-noise", noise,
               "--calibration", calibration_file, "--plant", "documented", "--workers", 2)
    assert res.exit_code == 0, res.output
    table = pd.read_csv(out / "estimators.csv")
    cols = "estimator,motion,horizon,images,interval,trials,mean_err,rms_err,bound,efficiency".split(",")
    assert list(table.columns[:len(cols)]) == cols
    assert set(table.motion) == {"linear-x", "linear-y", "circular"}
    assert set(table.estimator) == {"thesis", "thesis-text", "cv", "ca", "circle", "select", "imm", "truth"}
    # 8 estimators x 3 motions x 2 horizons x 2 looks, less the thesis's two without a longer look
    assert len(table) == 84 and (table.trials == 1).all()
    # each cell scores its predictions on prediction_factor (4) looks per trial, the first moving the arm
    assert (table[table.estimator == "truth"].pred_trials == 4).all() and (table.pred_trials <= 4).all()
    assert (table[table.estimator.str.startswith("thesis")].images == 3).all()
    # the truth branch aims at the object's true place: no prediction error, its final error its own bound
    truth = table[table.estimator == "truth"]
    assert (truth.pred_rms == 0).all() and np.allclose(truth.bound, truth.rms_err)
    # one trial per cell is too few for a look's own moments: no final bound, said by its count; the
    # prediction's bound takes the look-noise run's moments, so it stands
    others = table[table.estimator != "truth"]
    assert (table.moments_from <= 1).all() and others.bound.isna().all() and others.bound_pred_own.isna().all()
    assert (others.bound_pred > 0).all() and (others.bound_looks > 1).all()
    # the white-noise bound beside shrinks with the longer look and grows with T
    b = table.groupby(["motion", "horizon", "images"]).bound_white.first()
    assert b["linear-x", 9.0, 8] < b["linear-x", 9.0, 3] and b["linear-x", 3.0, 3] < b["linear-x", 9.0, 3]
    trials = pd.read_csv(out / "trials.csv")
    # every record carries its look's per-image errors and the true place's pixel at T
    n = trials.images.to_numpy()
    assert all(len(v.split()) == k for v, k in zip(trials.look_err_x, n))
    assert np.isfinite(trials.true_x).all()
    # the looks alone measured no final error and took less sim time than the trials that moved
    alone = trials.status == "look-only"
    assert alone.sum() == 3 * 84 and trials[alone].err_x.isna().all()
    assert trials[alone].sim_s.max() < trials[~alone].sim_s.min()
    assert (out / "estimators.png").stat().st_size > 0


def test_a_look_without_its_moments_is_a_usage_error(tmp_path, calibration_file):
    static, noise = tmp_path / "si", tmp_path / "ln"
    assert _run("static-imaging", "--trials", 4, "--out", static, "--held-series", "0,0").exit_code == 0
    (noise).mkdir()
    pd.DataFrame([{"look": "5 images 0.25 s", "images": 5, "interval_s": 0.25, "centre": "fractional", "axis": "x",
                   "i": 0, "j": 0, "moment_px2": 1.0, "looks": 2}]).to_csv(noise / "covariance.csv", index=False)
    res = _run("compare-estimators", "--trials", 1, "--out", tmp_path / "cmp", "--static", static,
               "--look-noise", noise, "--calibration", calibration_file, "--plant", "documented")
    assert res.exit_code == 2 and "run p5 look-noise with these looks" in res.output
    assert not (tmp_path / "cmp").exists()


def test_the_rows_outside_the_statistics_are_said_even_where_a_count_is_missing():
    """A faults column only the rows with faults give (NaN on the others) is read as none."""
    from p5cli.protocols.intercept import LINEAR

    summary = pd.DataFrame([{"row": "linear x T=3", "horizon": 3.0, "trials": 4, "ok": 3, "lost": 0, "unreachable": 0,
                             "faults": 1.0},
                            {"row": "linear x T=5", "horizon": 5.0, "trials": 4, "ok": 4, "lost": 0, "unreachable": 0,
                             "faults": np.nan}])
    assert LINEAR.echo(summary) == ["  linear x T=3: 3 of 4 trials measured; 1 faults"]


def test_the_worst_line_look_replays_with_the_base_link_held_in_its_backlash(monkeypatch):
    """The committed compare-estimators' line-x trial at 8 images and T = 9 s whose look's y
    errors span most among the trials that moved the arm, replayed from its seed: the same
    look comes back.  Before the links had bearing friction this look held a knee (its base
    link floated in its gear's dead band until the drifting motor took it up, and the IMM
    read the knee as a manoeuvre, one look spanning twice any other's); now the base link
    stands where its bearing holds it while the motor creeps through the band, and moves
    only once the teeth take it up, so no look bends beyond the others' scatter."""
    from dataclasses import replace
    from pathlib import Path

    from p5cli.calibration import load_calibration
    from p5cli.experiment import Context
    from p5cli.plant import load_spec
    from p5cli.protocols import EXPERIMENTS
    import p5cli.protocols.intercept.trial as trial_module

    ref = Path(__file__).resolve().parents[1] / "results"
    t = pd.read_csv(ref / "compare-estimators" / "trials.csv")
    cell = t[(t.motion == "linear") & (t.axis == "x") & (t.horizon == 9) & (t.images == 8)]
    looks = cell[(cell.estimator == "truth") & (cell.status != "look-only")].set_index("trial")  # the 32 that moved
    span = looks.look_err_y.map(lambda v: float(np.ptp(np.array(v.split(), dtype=float)))).sort_values()
    worst = int(span.index[-1])
    assert span.iloc[-1] < 2 * span.iloc[-2], span.tail()  # no look bends beyond the others' scatter
    truth = looks.loc[worst]
    exp = EXPERIMENTS["compare-estimators"]
    spec = load_spec()
    cal = load_calibration(ref / "calibration" / "calibration.json", spec)
    ctx = Context(spec, 0, exp.default_settings(spec=spec), cal,
                  {"look-noise": ref / "look-noise", "static-imaging": ref / "static-imaging"})
    task = next(b.look for b in exp.tasks(ctx) if b.look.settings.images == 8 and b.look.horizon_s == 9.0
                and b.look.trial == worst and b.look.motion == "linear-x")
    seen = {"delta": []}
    plain = trial_module.look_images

    def look_images(plant, look, given=None):  # the look, and each image's base link-minus-motor angle
        d, snap = plant.drive, plant.snap_clean
        starts = len(d.correction_starts)

        def snap_clean(*args):
            seen["delta"].append(float(d.arm_positions()[0] - d.motor_positions()[0]))
            seen.setdefault("link", []).append(float(d.arm_positions()[0]))
            return snap(*args)

        plant.snap_clean = snap_clean
        try:
            out = plain(plant, look, given)
        finally:
            plant.snap_clean = snap
        seen["corrections"], seen["h"] = len(d.correction_starts) - starts, d._gear_h[0]
        return out

    monkeypatch.setattr(trial_module, "look_images", look_images)
    rec, _ = trial_module._intercept(replace(task, settings=replace(task.settings, estimator="truth")), None)
    ey = np.array(rec.look_err_y.split(), dtype=float)
    assert np.allclose(ey, np.array(truth.look_err_y.split(), dtype=float), atol=1e-3)
    # the motor may creep (its tachometer's offset) through the dead band; the link stays where its
    # bearing holds it while the band is open, and moves only once the teeth take it up
    delta, link = np.abs(seen["delta"]), np.array(seen["link"])
    open_band = delta < 0.995 * seen["h"]
    assert open_band[0] and np.ptp(link[open_band]) < 1e-5, (seen["delta"], seen["link"])


def test_a_look_alone_predicts_what_its_moving_trial_predicted():
    """compare-estimators' looks alone (``look_only_trial``) score the predictions of trials
    that never move the arm: run on a trial that does move, the look alone gives each
    estimator the same look, prediction and calculation branch as the moving trial's own
    record, with status look-only, no final error and only the look's sim time."""
    from dataclasses import replace
    from pathlib import Path

    from p5cli.calibration import load_calibration
    from p5cli.experiment import Context
    from p5cli.plant import load_spec
    from p5cli.protocols import EXPERIMENTS
    from p5cli.protocols.intercept.trial import branch_trial, LOOK_ONLY

    ref = Path(__file__).resolve().parents[1] / "results"
    exp = EXPERIMENTS["compare-estimators"]
    spec = load_spec()
    ctx = Context(spec, 0, replace(exp.default_settings(spec=spec), horizons_s=(3.0,), motions=("linear-y",)),
                  load_calibration(ref / "calibration" / "calibration.json", spec),
                  {"look-noise": ref / "look-noise", "static-imaging": ref / "static-imaging"})
    tasks = exp.tasks(ctx)
    assert sum(not t.move for t in tasks) == 3 * sum(t.move for t in tasks)  # prediction_factor 4
    assert min(t.look.trial for t in tasks if not t.move) == 128  # looks_from
    task = next(t for t in tasks if t.move and t.look.settings.images == 3 and t.look.trial == 1)
    moved, alone = branch_trial(task), branch_trial(replace(task, move=False))
    assert [r.estimator for r in alone] == [r.estimator for r in moved] == list(task.estimators)
    for m, a in zip(moved, alone):
        assert m.status == "ok" and a.status == LOOK_ONLY and math.isnan(a.err_x)
        assert (a.pred_x, a.pred_y, a.branch, a.look_err_x, a.look_err_int_y) == (m.pred_x, m.pred_y, m.branch,
                                                                                  m.look_err_x, m.look_err_int_y)
        assert a.true_x == m.true_x and m.sim_s - a.sim_s >= task.look.horizon_s - 1e-9  # no wait for T
    assert len({(r.pred_x, r.pred_y) for r in alone}) > 3  # the estimators did differ
    branches = {r.estimator: r.branch for r in alone}
    assert branches["select"] == "estimate line" and branches["cv"] == "estimate"  # 3 images: too few for a circle


def test_the_ratio_table_holds_a_predictor_to_each_cell_s_best_fixed_model():
    """ratios.csv: per cell the RMS ratio over the looks where both predicted, against the
    fixed model with the cell's lowest RMS, and per motion the root mean square of its
    cells' ratios; the paired bootstrap's interval collapses where the ratio is the same
    on every look and spans the ratio where it is not."""
    from p5cli.protocols.compare_estimators import ratio_table

    rng = np.random.default_rng(3)
    rows = []
    for T, factor in ((3.0, 2.0), (9.0, None)):
        for k in range(40):
            miss = {"cv": 2.5 if k == 7 else 1.0 + rng.random(), "ca": 5.0, "circle": 6.0}  # 7: the worst look
            miss["imm"] = factor * miss["cv"] if factor else miss["cv"] * rng.uniform(0.5, 2.0)
            miss["select"] = np.nan if k == 0 else miss["cv"]  # one look without a prediction
            rows += [{"motion_name": "linear-x", "horizon": T, "images": 8, "trial": k, "estimator": e,
                      "pred_x": m, "pred_y": 0.0, "true_x": 0.0, "true_y": 0.0, "look_correction": k == 7}
                     for e, m in miss.items()]
    r = ratio_table(pd.DataFrame(rows), seed=0).set_index(["predictor", "horizon"], drop=False)
    a, b = r.loc[("imm", 3.0)], r.loc[("imm", 9.0)]
    assert a.best_fixed == "cv" and a.looks == 40 and a.ratio == pytest.approx(2.0)
    assert a.ratio_low == pytest.approx(2.0) and a.ratio_high == pytest.approx(2.0)
    cv = pd.DataFrame(rows).query("horizon == 3.0 and estimator == 'cv'").pred_x.to_numpy()
    assert (a.worst_trial, a.worst_correction) == (7, True)  # imm's excess, 3 cv^2, is largest where cv is
    assert a.worst_share == pytest.approx(2.5 ** 2 / np.sum(cv ** 2))
    assert math.isnan(r.loc[("select", 3.0)].worst_share)  # select is cv here: no excess to share
    assert b.ratio_low < b.ratio < b.ratio_high and b.ratio_high - b.ratio_low > 0.1
    assert r.loc[("select", 3.0)].looks == 39 and r.loc[("select", 3.0)].ratio == pytest.approx(1.0)
    whole = r[(r.predictor == "imm") & (r.images == 0)].iloc[0]
    assert whole.cells == 2 and whole.looks == 80
    assert whole.ratio == pytest.approx(np.sqrt((4.0 + b.ratio ** 2) / 2))


def test_a_prediction_factor_below_one_is_refused():
    from p5cli.protocols.compare_estimators import CompareSettings
    from p5cli.settings import SettingsError

    with pytest.raises(SettingsError, match="prediction_factor must be a whole number of at least 1"):
        CompareSettings(("cv",), ("linear-x",), (3.0,), ((3, 0.25),), 4, 0)
    assert CompareSettings(("cv",), ("linear-x",), (3.0,), ((3, 0.25),), 4, 3).scored == 12


def test_looks_alone_start_at_looks_from_and_never_repeat_a_moving_trial():
    from p5cli.protocols.compare_estimators import CompareSettings
    from p5cli.settings import SettingsError

    base = (("cv",), ("linear-x",), (3.0,), ((3, 0.25),), 4, 3)
    assert CompareSettings(*base).indices == list(range(12))
    assert CompareSettings(*base, looks_from=128).indices == [0, 1, 2, 3] + list(range(128, 136))
    assert CompareSettings(*base, looks_from=2).indices == list(range(12))  # the moving trials reach it
    with pytest.raises(SettingsError, match="looks_from must be a trial index"):
        CompareSettings(*base, looks_from=-1)
