"""CI's table checks on a quick reproduction: every expected row and column, the thesis's
claims, and agreement with the committed reference run (results/) within statistical
bounds derived from the trial counts.

Bounds: a mean of n_q quick trials against the reference's mean over n_r trials differs
by at most Z standard errors, SE = s sqrt(1/n_q + 1/n_r) with s the reference's standard
deviation; a standard deviation s by at most Z SE with SE(s) = sqrt((m4 - s^4)/n)/(2 s)
(the delta method, with the reference's fourth central moment m4, so heavy tails widen
it), combined over both counts.  Z = 4: about 6e-5 two-sided per check for a normal
statistic.  The quick trials use the same derived seeds as the reference's first trials,
so the bounds are conservative.
"""

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from p5cli.reference import thesis_tables

REFERENCE = Path(__file__).resolve().parents[1] / "results"
Z = 4.0


def _read(root, name, f):
    return pd.read_csv(root / name / f)


def _se_mean(x: pd.Series, n_q: int) -> float:
    x = x.dropna()
    return float(x.std(ddof=1) * math.sqrt(1 / n_q + 1 / len(x)))


def _se_std(x: pd.Series, n_q: int) -> float:
    x = x.dropna()
    s = x.std(ddof=1)
    m4 = float(np.mean((x - x.mean()) ** 4))
    per = math.sqrt(max(m4 - s ** 4, 0.0)) / (2 * s) if s > 0 else 0.0
    return per * math.sqrt(1 / n_q + 1 / len(x))


def test_reference_run_is_committed_and_complete():
    for name in ("static-imaging", "repeatability", "timing", "intercept-linear", "intercept-circular", "kalman",
                 "look-noise", "compare-estimators", "shape-bias", "laser-depth", "servo", "grasp"):
        for f in ("trials.csv", "summary.csv", "comparison.csv", "manifest.json"):
            assert (REFERENCE / name / f).exists(), (name, f)
    assert (REFERENCE / "REPORT.md").exists()
    lin = _read(REFERENCE, "intercept-linear", "summary.csv")
    assert (lin.trials == 100).all()
    assert (_read(REFERENCE, "static-imaging", "summary.csv").query("row != 'average'").n_ok
            + _read(REFERENCE, "static-imaging", "summary.csv").query("row != 'average'").n_lost == 1000).all()


@pytest.mark.parametrize("name, table", [("static-imaging", "4.1"), ("repeatability", "repeatability"),
                                         ("timing", "timing"), ("intercept-linear", "4.2"),
                                         ("intercept-circular", "4.2")])
def test_every_thesis_row_and_quantity_is_there(quick_results, name, table):
    comp = _read(quick_results, name, "comparison.csv")
    ref = thesis_tables()
    ref = ref[ref.table == table]
    if name == "intercept-linear":
        ref = ref[ref.row.str.startswith("linear")]
    if name == "intercept-circular":
        ref = ref[ref.row.str.startswith("circular")]
    assert set(zip(comp.row, comp.quantity)) == set(zip(ref.row, ref.quantity))
    assert comp.simulated.notna().all() and np.allclose(comp.ratio, comp.simulated / comp.thesis)
    summary = _read(quick_results, name, "summary.csv")
    assert set(ref.quantity) <= set(summary.columns) and set(ref.row) <= set(summary.row)


@pytest.mark.xfail(strict=True, reason="known miss: the identified plant's held pose scatters about twice the "
                   "thesis's (the fit's trade-off against the other training rows, results/identify/train.csv)")
def test_thesis_claim_table_41_about_a_pixel(quick_results):
    """Table 4.1: every standard deviation about a pixel at most (the thesis's own reach
    1.16 px).  Strict: once the plant holds it, this fails and the claim moves back into
    test_thesis_claims."""
    t41 = _read(quick_results, "static-imaging", "summary.csv")
    assert (t41[["std_x", "std_y", "std_R"]].dropna() < 1.5).all().all()


def test_thesis_claims(quick_results):
    lin = _read(quick_results, "intercept-linear", "summary.csv").set_index("row")
    circ = _read(quick_results, "intercept-circular", "summary.csv").set_index("row")
    for axis, other in (("x", "y"), ("y", "x")):
        active = lin.loc[[f"linear {axis} T={t}" for t in (3, 5, 7, 9)], f"mean_err_{axis}"].to_numpy()
        inactive = lin.loc[[f"linear {axis} T={t}" for t in (3, 5, 7, 9)], f"mean_err_{other}"].to_numpy()
        assert inactive.sum() < active.sum()          # the inactive direction errs less
        assert active[-1] > active[0]                  # error grows with T
    mag = [math.hypot(circ.at[f"circular T={t}", "mean_err_x"], circ.at[f"circular T={t}", "mean_err_y"])
           for t in (3, 5, 7, 9)]
    assert mag[-1] > mag[0]
    for t in (5, 7, 9):                                # circular worse than linear from T = 5 s
        assert mag[(t - 3) // 2] > max(lin.at[f"linear x T={t}", "mean_err_x"], lin.at[f"linear y T={t}", "mean_err_y"])


def test_quick_run_keeps_the_thesis_s_findings(quick_results):
    """The thesis's qualitative findings that the identified plant keeps (REPORT.md's claims
    table); the numbers themselves are held by the bands of tests/thesis_bands.py."""
    lin = _read(quick_results, "intercept-linear", "summary.csv").set_index("row")
    for axis in ("x", "y"):
        active = [lin.at[f"linear {axis} T={t}", f"mean_err_{axis}"] for t in (3, 5, 7, 9)]
        assert active[-1] > active[1] > active[0] * 0.99  # the error grows with T on the moving axis
    t41 = _read(quick_results, "static-imaging", "summary.csv").set_index("row")
    assert t41.at["average", "std_y"] < t41.at["average", "std_x"]  # Table 4.1: sigma_y below sigma_x


@pytest.mark.parametrize("name", ["intercept-linear", "intercept-circular"])
def test_table_42_agrees_with_the_reference_run(quick_results, name):
    """The quick run's Table 4.2 is the reference's on the same (first) trials: its trials
    are the reference's (the identity test below), and the summary made from them is the
    one the reference's trials give.  (A band from the quick run's statistical width does
    not fit: the listing's INTEGER errors are a few values and a rare far one.)"""
    q = _read(quick_results, name, "summary.csv").set_index("row")
    rt = _read(REFERENCE, name, "trials.csv")
    for row in q.index:
        g = rt[(rt.row == row) & (rt.trial < int(q.at[row, "trials"])) & (rt.status == "ok")]
        assert int(q.at[row, "ok"]) == len(g), row
        for a in ("x", "y"):
            e = g[f"err_{a}"].abs()
            assert q.at[row, f"mean_err_{a}"] == pytest.approx(e.mean()), (row, a)
            assert q.at[row, f"std_{a}"] == pytest.approx(e.std(ddof=1)), (row, a)


def test_repeatability_and_timing_agree_with_the_reference_run(quick_results):
    q = _read(quick_results, "repeatability", "summary.csv").iloc[0]
    r = _read(REFERENCE, "repeatability", "summary.csv").iloc[0]
    rt = _read(REFERENCE, "repeatability", "trials.csv").query("status == 'ok'")
    for a in ("x", "y", "r"):
        e = rt[f"err_{a}"]
        assert abs(q[f"mean_err_{a}"] - r[f"mean_err_{a}"]) <= Z * _se_mean(e, int(q.ok)), a
        assert abs(q[f"std_{a}"] - r[f"std_{a}"]) <= Z * _se_std(e, int(q.ok)), a
    q = _read(quick_results, "timing", "summary.csv").iloc[0]
    r = _read(REFERENCE, "timing", "summary.csv").iloc[0]
    rt = _read(REFERENCE, "timing", "trials.csv")
    moves = rt[(rt.status == "ok") & ~rt.hold.astype(bool)].robot_move_time_s
    assert abs(q.robot_move_time - r.robot_move_time) <= Z * _se_mean(moves, int(q.moves))
    assert q.calculation_time > 0  # wall time on whatever machine runs the tests: no upper bound


def test_static_imaging_agrees_with_the_reference_run(quick_results):
    # a quick run sees the first seconds of each reference run: its scatter is correlated
    # over seconds (acf.csv), so the effective count can be ~1 and the bound is Z reference sigmas
    q = _read(quick_results, "static-imaging", "summary.csv").set_index("row").drop("average")
    r = _read(REFERENCE, "static-imaging", "summary.csv").set_index("row").drop("average")
    for row in q.index:
        for a in ("x", "y"):
            assert abs(q.at[row, f"mean_{a}"] - r.at[row, f"mean_{a}"]) <= Z * r.at[row, f"std_{a}"], (row, a)


def test_readme_headline_is_the_committed_run():
    import importlib.util

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("update_readme", root / "scripts" / "update_readme.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    text = (root / "README.md").read_text()
    assert mod.render(text, REFERENCE) == text, "run scripts/update_readme.py after a reference run"


def test_closed_loop_reference_meets_its_targets():
    """The committed servo and grasp runs: static servo below 1 px within 5 s; a row per
    Table 4.2 motion, law and speed (1x, 2x, 4x); the feed-forward law cancels the moving
    targets' lag (below the paper's law at the thesis's speeds, and under a quarter of the
    paper's at 4x, where the paper's lag has grown with the speed) and its depth is within 5% of the true after the
    first second at every speed, where the paper's depth runs off (the 1 px steady goal is
    the known miss below); grasp success at least 95% on the still puck and 90% on the
    bar (held across its short side), and with the spread at least 95% about the thesis's
    speed and 80% about twice it on the moving targets; 75 attempts per target with their
    drawn conditions."""
    servo = _read(REFERENCE, "servo", "summary.csv").set_index("row")
    assert servo.at["static paper", "time_to_1px_s"] <= 5.0
    moving = ("linear", "linear-y", "circular")
    rows = {f"{t} {law} {v}x" for t in moving for law in ("paper", "feedforward") for v in (1, 2, 4)}
    assert rows <= set(servo.index)
    rms = servo.steady_rms_px
    for t in moving:
        assert rms[f"{t} feedforward 1x"] < rms[f"{t} paper 1x"]
        assert rms[f"{t} paper 4x"] > 2.0 * rms[f"{t} paper 1x"]  # the paper's lag grows with the speed
        assert rms[f"{t} feedforward 4x"] < 0.25 * rms[f"{t} paper 4x"]  # the feed-forward's stays a small part
        for v in (1, 2, 4):
            assert servo.at[f"{t} feedforward {v}x", "depth_err_after_1s_pct"] < 5.0
        assert servo.at[f"{t} paper 1x", "depth_err_after_1s_pct"] > 5.0
    summary = pd.read_csv(REFERENCE / "grasp" / "summary.csv", keep_default_na=False, na_values=[""])
    assert list(summary.columns[:9]) == ["target", "condition", "bin", "trials", "successes", "success_rate",
                                         "ci_low", "ci_high", "mean_time_s"]
    grasp = summary[summary.condition == "all"].set_index("target")
    assert (grasp.trials == 75).all() and set(grasp.index) == {"static", "linear", "circular", "bar"}
    assert (summary.ci_low <= summary.success_rate).all() and (summary.success_rate <= summary.ci_high).all()
    assert grasp.at["static", "success_rate"] >= 0.95 and grasp.at["bar", "success_rate"] >= 0.90
    # the bar is held across its short side
    t = _read(REFERENCE, "grasp", "trials.csv")
    bar = t[(t.target == "bar") & (t.status == "ok")]
    assert (bar.grip_cm < 2.0 + 0.5).all() and len(bar)
    speed = summary[summary.condition == "speed"].set_index(["target", "bin"])
    for tg in ("linear", "circular"):  # with the spread: about the thesis's speed, and about twice it
        assert speed.at[(tg, "0.5-1.5"), "success_rate"] >= 0.95
        assert speed.at[(tg, "1.5-2.5"), "success_rate"] >= 0.80
    trials = _read(REFERENCE, "grasp", "trials.csv")
    assert list(trials.columns[:6]) == ["trial", "seed", "target", "status", "time_s", "phase_reached"]
    assert not trials.duplicated(["target", "trial"]).any() and len(trials) == 300
    # the drawn conditions are in trials.csv and inside experiments/grasp.toml's ranges
    from p5cli.protocols.grasp import EXPERIMENT as GRASP

    s = GRASP.default_settings()
    for col, (lo, hi) in (("speed", s.speed_range), ("diameter_cm", s.diameter_range_cm), ("light", s.light_range),
                          ("mass_kg", s.mass_range_kg), ("friction", s.friction_range)):
        v = trials[col].dropna()
        assert len(v) and v.between(lo, hi).all() and v.max() - v.min() > 0.5 * (hi - lo), col


@pytest.mark.xfail(strict=True, reason="known miss: the streaming drive's small commands stick and slip against "
                   "the links' bearing friction (docs/plant.md), a floor of a pixel or more on the line along y "
                   "and the circle")
def test_closed_loop_reference_holds_moving_targets_to_a_pixel():
    """The goal the identified plant misses: the feed-forward law's steady RMS at most 1 px
    on every moving target at the thesis's speed.  Strict: once it holds, this fails and the
    goal moves back into the test above."""
    rms = _read(REFERENCE, "servo", "summary.csv").set_index("row").steady_rms_px
    for t in ("linear", "linear-y", "circular"):
        assert rms[f"{t} feedforward 1x"] <= 1.0, t


def test_grasp_speed_sweep_reference():
    """The committed speed sweep: every target, law and speed of experiments/grasp.toml's
    ladder with sweep_trials attempts, rates inside their Wilson intervals; the
    feed-forward law keeps its grasps to a higher speed than the paper's on both motions."""
    from p5cli.protocols.grasp import EXPERIMENT as GRASP

    s = GRASP.default_settings()
    summary = pd.read_csv(REFERENCE / "grasp-sweep" / "summary.csv", keep_default_na=False, na_values=[""])
    assert len(summary) == 2 * 2 * len(s.sweep_speeds) and (summary.trials == s.sweep_trials).all()
    assert (summary.ci_low <= summary.success_rate).all() and (summary.success_rate <= summary.ci_high).all()
    limits = pd.read_csv(REFERENCE / "grasp-sweep" / "limits.csv").set_index(["target", "law"])
    top = max(s.sweep_speeds)
    for tg in ("linear", "circular"):
        half = {law: limits.at[(tg, law), "speed_at_50pct"] for law in ("paper", "feedforward")}
        half = {law: (top if math.isnan(v) else v) for law, v in half.items()}
        assert half["feedforward"] > half["paper"], tg


def test_no_committed_predictor_beats_its_bound_beyond_its_interval():
    """The committed compare-estimators: in every cell whose look identifies the models,
    no predictor's RMS lies below its bound beyond the RMS's interval (family-wise 95%
    over the cells: Bonferroni), for the prediction's own error and, where every final
    snap measured its trial, the final error; the truth branch is its own bound; and the
    white-noise bound it replaced overstated the look's noise (it is larger)."""
    from p5cli.estimation.gls import rms_interval

    t = pd.read_csv(REFERENCE / "compare-estimators" / "estimators.csv", keep_default_na=False, na_values=[""])
    pred = t[(t.estimator != "truth") & (t.bound_note.fillna("") == "") & t.bound_pred.notna()]
    assert len(pred) >= 0.8 * (t.estimator != "truth").sum()
    level = 1 - 0.05 / len(pred)
    for r in pred.itertuples():
        assert rms_interval(r.pred_rms, int(r.pred_trials), level)[1] >= r.bound_pred, (r.estimator, r.motion, r.horizon, r.images)
        if not np.isnan(r.efficiency):
            assert rms_interval(r.rms_err, int(r.ok), level)[1] >= r.bound, (r.estimator, r.motion, r.horizon,
                                                                              r.images, "final")
    truth = t[t.estimator == "truth"]
    assert (truth.pred_rms == 0).all() and np.allclose(truth.efficiency, 1)
    assert (pred.bound_white > pred.bound_pred).mean() > 0.5


def test_committed_prediction_bounds_take_the_look_noise_run_s_moments():
    """The committed compare-estimators' prediction bound of each cell is the oracle bound
    under the committed look-noise run's moments (covariance.csv, many looks none of which
    are this cell's), with the cell's own share of gross images, recomputed here; its own
    looks' bound is beside it, from fewer looks than the look-noise run holds."""
    from p5cli.estimation.bounds import oracle_bound, prediction_only, FAMILIES
    from p5cli.protocols.compare_estimators import _image_times, look_moments
    from p5cli.protocols.intercept import LookSettings
    from p5cli.protocols.look_noise import noise_matrices
    from p5cli.settings import load_settings

    t = pd.read_csv(REFERENCE / "compare-estimators" / "estimators.csv", keep_default_na=False, na_values=[""])
    trials = pd.read_csv(REFERENCE / "compare-estimators" / "trials.csv")
    trials["motion_name"] = [f"{m}-{a}" if isinstance(a, str) and a else m for m, a in zip(trials.motion, trials.axis)]
    cov = pd.read_csv(REFERENCE / "look-noise" / "covariance.csv")
    gross_px = load_settings(LookSettings, "intercept").gross_px
    spec = json.loads((REFERENCE / "compare-estimators" / "manifest.json").read_text())["spec"]
    r_px = spec["targets"]["circle_radius_cm"] * spec["camera"]["px_per_cm_full"]
    w = 2 * math.pi * spec["targets"]["circle_rpm"] / 60
    cells = t[(t.estimator == "cv") & (t.bound_note.fillna("") == "")]
    assert len(cells) >= 8
    for r in cells.itertuples():
        cell = trials[(trials.estimator == "truth") & (trials.motion_name == r.motion) & (trials.horizon == r.horizon)
                      & (trials.images == r.images)]
        _, _, n, patterns = look_moments(cell, "fractional", gross_px)
        Sx, Sy = noise_matrices(cov, r.images, r.interval, "fractional")
        b = oracle_bound(r.motion, _image_times(cell, r.images), r.horizon, prediction_only(Sx), prediction_only(Sy),
                         patterns, r_px, w, FAMILIES)
        assert math.sqrt(b["mse"]) == pytest.approx(r.bound_pred, rel=1e-6), (r.motion, r.horizon, r.images)
        assert r.moments_from == n and r.bound_looks > 3 * n and r.bound_pred_own > 0


def test_committed_gross_images_follow_hold_corrections():
    """The committed look-noise run: the gross images it counts are the mount's jolts after a
    hold correction (most exposed within its ring of a correction's start), 8-image looks
    hold some and 3-image looks none, and the moments covariance.csv gives are of the
    looks without one (fewer looks than were taken where some held one)."""
    s = pd.read_csv(REFERENCE / "look-noise" / "summary.csv").set_index("row")
    long_, short = s.loc["fractional 8 images 0.25 s moving"], s.loc["fractional 3 images 0.25 s moving"]
    assert long_.gross_images > 0 and long_.gross_after_correction >= 0.8 * long_.gross_images
    assert short.gross_images == 0 and short.gross_max_px == 0
    cov = pd.read_csv(REFERENCE / "look-noise" / "covariance.csv")
    assert set(cov[(cov.images == 8) & (cov.centre == "fractional")].looks) == {long_.looks}


def test_committed_trials_gross_looks_held_a_hold_correction():
    """In the committed compare-estimators trials (held out from look-noise), every look with a
    gross image (``gate.gross_images`` on the records' look errors, intercept.toml's gross_px)
    is one during which the drive began a hold correction (``look_correction``, the CAMAC's own
    record), and 3-image looks hold neither."""
    from p5cli.estimation.gate import gross_images
    from p5cli.protocols.intercept import LookSettings
    from p5cli.settings import load_settings

    t = pd.read_csv(REFERENCE / "compare-estimators" / "trials.csv")
    truth = t[(t.estimator == "truth") & (t.status == "ok")]
    gross_px = load_settings(LookSettings, "intercept").gross_px
    for images, g in truth.groupby("images"):
        ex, ey = ([np.array(v.split(), dtype=float) for v in g[f"look_err_{a}"]] for a in "xy")
        gross = gross_images(np.array(ex), np.array(ey), gross_px).any(axis=1)
        if images == 3:
            assert not gross.any() and not g.look_correction.any()
        else:
            assert gross.sum() > 0 and (gross <= g.look_correction.to_numpy()).all()


def test_quick_grasp_runs_every_phase(quick_results):
    t = _read(quick_results, "grasp", "trials.csv")
    assert set(t.target) == {"static", "linear", "circular", "bar"}
    assert (t.status == "ok").sum() >= 7  # 2 attempts per target, at most one lost to chance
    trace = _read(quick_results, "grasp", "trace.csv")
    assert set(trace[trace.kept_as == "first"].phase) == {"align", "coarse reach", "fine features", "fine reach",
                                                          "grasp"}


#: The columns that identify a trial (or a measurement) in each experiment's trials.csv.
TRIAL_KEYS = {"static-imaging": ["row", "measurement", "method"], "repeatability": ["trial"], "timing": ["run"],
              "intercept-linear": ["row", "trial"], "intercept-circular": ["row", "trial"],
              "compare-estimators": ["estimator", "images", "row", "trial"], "look-noise": ["look", "motion", "burst", "image"],
              "shape-bias": ["shape", "measurement", "method"], "laser-depth": ["surface", "x_cm"],
              "servo": ["target", "law", "speed", "t_s"], "grasp": ["target", "trial"], "kalman": ["k"]}
#: Wall-clock columns: this machine's time, not the simulation's.
WALL_CLOCK = {"calc_wall_s", "calculation_time_s"}


@pytest.mark.parametrize("name", list(TRIAL_KEYS))
def test_quick_run_repeats_the_committed_trials(quick_results, name):
    """Every quick trial is one of the committed reference's (the same derived seed) and
    gives the same numbers: the committed results come from this code, and a change that
    moves a number shows here.  Only wall-clock columns may differ."""
    keys = TRIAL_KEYS[name]
    q = _read(quick_results, name, "trials.csv")
    r = _read(REFERENCE, name, "trials.csv")
    if name == "compare-estimators":  # select and imm are told the look-noise run's moments, which a quick
        # reproduction measures from fewer looks, and so is every fitted predictor's gate on a look long enough
        # for it: those trials differ by design
        from p5cli.estimation.gate import MIN_IMAGES
        from p5cli.estimation.predictors import GATED

        def told(t):
            return t.estimator.isin(["select", "imm"]) | (t.estimator.isin(GATED) & (t.images >= MIN_IMAGES))

        q, r = q[~told(q)], r[~told(r)]
    assert list(q.columns) == list(r.columns)
    m = q.merge(r, on=keys, how="left", suffixes=("", "_ref"), indicator=True)
    assert (m._merge == "both").all(), f"{(m._merge != 'both').sum()} quick trials are not in the reference"
    for c in q.columns:
        if c in keys or c in WALL_CLOCK:
            continue
        a, b = m[c], m[f"{c}_ref"]
        if pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b):
            same = np.isclose(a, b, rtol=1e-6, atol=1e-9, equal_nan=True)
        else:
            same = a.fillna("").astype(str) == b.fillna("").astype(str)
        assert same.all(), f"{name}.{c}: {(~same).sum()} of {len(m)} differ, first at {m.loc[~same, keys].iloc[0].to_dict()}"


def test_readme_embeds_a_committed_film():
    """The README shows one of the reference run's films, and it is a GIF of many frames."""
    import re

    from PIL import Image

    root = REFERENCE.parent
    films = re.findall(r"!\[[^\]]*\]\((results/films/[^)]+\.gif)\)", (root / "README.md").read_text())
    assert films, "README.md embeds no film from results/films/"
    with Image.open(root / films[0]) as im:
        assert im.n_frames > 10


@pytest.mark.parametrize("name", ["intercept-linear", "intercept-circular"])
def test_the_final_snap_is_taken_t_after_the_last_image(quick_results, name):
    """Table 4.2's error is measured T after the third image (ch. IV): in every trial of the
    quick run the final snap's time is t3 + T within half a frame (a late or early snap
    would shift every error along the motion)."""
    from conftest import reference_plant_file

    from p5cli.plant import load_spec

    fps = load_spec(reference_plant_file()).camera.fps
    t = _read(quick_results, name, "trials.csv")
    t = t[t.status == "ok"]
    assert len(t) and ((t.t_final_s - t.t3_s - t.horizon).abs() <= 0.5 / fps).all()


def test_committed_ratios_are_the_estimators_table_s():
    """The committed ratios.csv holds the selector and the IMM to the same best fixed model
    as estimators.csv's pred_rms gives, over the same looks (every look of the cell, the
    looks alone with the moving trials), each ratio inside its bootstrap interval."""
    t = pd.read_csv(REFERENCE / "compare-estimators" / "estimators.csv")
    r = pd.read_csv(REFERENCE / "compare-estimators" / "ratios.csv")
    cells = r[r.images > 0]
    assert len(cells) == 2 * t.groupby(["motion", "horizon", "images"]).ngroups
    for c in cells.itertuples():
        g = t[(t.motion == c.motion) & (t.horizon == c.horizon) & (t.images == c.images)].set_index("estimator")
        fixed = g.loc[["cv", "ca", "circle"]].pred_rms
        assert c.best_fixed == fixed.idxmin()
        assert c.looks == g.at[c.predictor, "pred_trials"] > g.at[c.predictor, "trials"]
        assert c.ratio == pytest.approx(g.at[c.predictor, "pred_rms"] / fixed.min(), rel=1e-9)
        assert c.ratio_low <= c.ratio <= c.ratio_high
    looks = pd.read_csv(REFERENCE / "compare-estimators" / "trials.csv")
    looks["motion_name"] = [f"{m}-{a}" if isinstance(a, str) else m for m, a in zip(looks.motion, looks.axis)]
    looks["sq"] = (looks.pred_x - looks.true_x) ** 2 + (looks.pred_y - looks.true_y) ** 2
    for c in cells.itertuples():  # the worst look is the one whose squared miss most exceeds the best fixed model's
        g = looks[(looks.motion_name == c.motion) & (looks.horizon == c.horizon) & (looks.images == c.images)]
        sq = g.pivot_table(index="trial", columns="estimator", values="sq")[[c.predictor, c.best_fixed]].dropna()
        assert c.worst_trial == (sq[c.predictor] - sq[c.best_fixed]).idxmax()
        assert c.worst_correction == bool(g[g.trial == c.worst_trial].look_correction.iloc[0])
    motions = r[r.images == 0].set_index(["predictor", "motion"])
    for (name, motion), m in motions.iterrows():
        own = cells[(cells.predictor == name) & (cells.motion == motion)]
        assert m.cells == len(own) and m.ratio == pytest.approx(math.sqrt((own.ratio ** 2).mean()))
