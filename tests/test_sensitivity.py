"""p5 sensitivity: the design file's checks, the factors' mapping onto the plant, and a
small end-to-end run whose common random numbers show in exact zeros."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from p5cli.cli import cli
from p5cli.plant.spec import SpecError, reference_plant
from p5cli.plant.spec import load_spec
from p5cli.report import effects_sentence
from p5cli.points import point_setup
from p5cli.sensitivity import design, inactive_statistics, load_sensitivity
from p5cli.settings import settings_path

TINY = """
method = "morris"
trajectories = 2
levels = 2
seed = 1
[counts]
static_measurements = 3
static_runs = ["A"]
repeatability_trials = 2
intercept_trials = 2
[factors]
"plant.targets.linear_speed_px_s" = [32.0, 36.0]
"plant.targets.circle_rpm" = [1.45, 1.55]
"""


def test_the_default_design_spans_admissible_ranges_only():
    cfg = load_sensitivity()
    ranges = reference_plant()["ranges"]
    assert len(cfg.factors) >= 10 and cfg.points == cfg.trajectories * (len(cfg.factors) + 1)
    for f in cfg.factors:
        key = f.name.split(".")[2].split("[")[0]
        if f.name.startswith("plant.") and key in ranges:
            assert ranges[key][0] <= f.lower < f.upper <= ranges[key][1], f
    X = design(cfg)
    assert X.shape == (cfg.points, len(cfg.factors)) and np.array_equal(X, design(cfg))  # seeded
    lo, hi = np.array([f.lower for f in cfg.factors]), np.array([f.upper for f in cfg.factors])
    assert (X >= lo - 1e-12).all() and (X <= hi + 1e-12).all()


@pytest.mark.parametrize("change, needle", [
    ('"plant.camera.read_noise_grey" = [2.0, 50.0]', "outside its admissible range"),
    ('"plant.camera.fps" = [20.0, 40.0]', "has no admissible range"),
    ('"plant.camera.nokey" = [1.0, 2.0]', "plant.toml has no [camera] nokey"),
    ('"camera.fps" = [1.0, 2.0]', "must be plant.SECTION.KEY"),
    ('"plant.play.backlash_rad[4:9]" = [0.0, 0.001]', "has 5 elements"),
    ('"plant.camera.read_noise_grey" = [9.0, 3.0]', "lower < upper"),
])
def test_a_bad_factor_is_refused(tmp_path, change, needle):
    p = tmp_path / "s.toml"
    p.write_text(TINY + change + "\n")
    with pytest.raises(SpecError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        load_sensitivity(p)


def test_a_bad_design_is_refused(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(TINY.replace("levels = 2", "levels = 3"))
    with pytest.raises(SpecError, match="levels must be even"):
        load_sensitivity(p)
    p.write_text(TINY.replace("intercept_trials = 2", "intercept_trials = 0"))
    with pytest.raises(SpecError, match=r"\[counts\] intercept_trials must be a whole number >= 2"):
        load_sensitivity(p)


def test_factors_set_the_elements_they_name(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(TINY + '"plant.play.backlash_rad[0:1]" = [0.0, 0.004]\n"plant.play.backlash_rad[1:5]" = [0.0, 0.004]\n'
                 '"settings.intercept.change_px" = [1, 7]\n')
    cfg = load_sensitivity(p)
    spec, settings = point_setup(cfg.factors, [36.0, 1.5, 0.001, 0.003, 4.6])
    assert spec.play.backlash_rad == (0.001, 0.003, 0.003, 0.003, 0.003)
    assert spec.targets.linear_speed_px_s == 36.0 and spec.targets.circle_rpm == 1.5
    assert settings == {"intercept": {"change_px": 5}}  # a whole-number setting is rounded
    assert settings_path("sensitivity").exists()


@pytest.mark.slow
def test_a_small_sensitivity_run_end_to_end(tmp_path):
    """Two conditions that touch disjoint rows: with common random numbers the circle's
    speed has no effect at all on the linear rows, nor the line's on the circular ones."""
    spec_file = tmp_path / "s.toml"
    spec_file.write_text(TINY)
    out = tmp_path / "sensitivity"
    res = CliRunner().invoke(cli, ["sensitivity", "--settings", str(spec_file), "--out", str(out), "--workers", "1"])
    assert res.exit_code == 0, res.output
    effects = pd.read_csv(out / "effects.csv")
    assert list(effects.columns[:6]) == ["statistic", "parameter", "mu_star", "mu_star_conf", "sigma", "mu"]
    assert set(effects.parameter) == {"plant.targets.linear_speed_px_s", "plant.targets.circle_rpm"}
    assert (effects.points == 6).all() and (effects.intercept_trials_per_row == 2).all()
    means = effects.statistic.str.contains("intercept") & effects.statistic.str.contains("mean_err")
    assert effects[means].noise_se.notna().all() and effects[~means].noise_se.isna().all()
    stats = set(effects.statistic)
    assert {"static-imaging | average | std_x", "repeatability | 100 trials | std_x",
            "timing | 1000 runs | robot_move_time"} <= stats
    assert not any("calculation_time" in s for s in stats)  # wall-clock, not the plant's
    e = effects.set_index(["statistic", "parameter"]).mu_star
    linear = [s for s in stats if s.startswith("intercept-linear")]
    circular = [s for s in stats if s.startswith("intercept-circular")]
    # every Table 4.2 statistic that every point gave (a row of 2 trials with one lost has no std)
    values = pd.read_csv(out / "values.csv")
    given = {c for c in values.columns if c.startswith("intercept") and values[c].notna().all()}
    assert set(linear) | set(circular) == given and len(linear) == 32 and len(circular) >= 12
    assert all(e[s, "plant.targets.circle_rpm"] == 0 for s in linear)
    assert all(e[s, "plant.targets.linear_speed_px_s"] == 0 for s in circular)
    assert any(e[s, "plant.targets.linear_speed_px_s"] > 0 for s in linear)  # ... while its own speed moves them
    assert any(e[s, "plant.targets.circle_rpm"] > 0 for s in circular)
    values = pd.read_csv(out / "values.csv")
    points = pd.read_csv(out / "points.csv")
    assert len(values) == len(points) == 6 and (out / "effects.png").stat().st_size > 0
    man = json.loads((out / "manifest.json").read_text())
    assert man["points"] == 6 and man["method"].startswith("morris")
    assert len(inactive_statistics(effects)) == 8
    # REPORT.md quotes it for a run of the plant it was measured around, and only for that one
    run = tmp_path / "intercept-linear"
    run.mkdir()
    (run / "manifest.json").write_text(json.dumps({"spec": load_spec().as_dict()}))
    words = effects_sentence(tmp_path, run, "intercept-linear", lambda row, q: q == "mean_err_y", "it")
    assert "the largest effects on it are targets.linear_speed_px_s" in words and "circle_rpm (0)" in words
    other = effects_sentence(tmp_path, out / "points" / "000" / "intercept-linear", "intercept-linear",
                             lambda row, q: True, "it")
    assert "another plant" in other
    # --resume keeps every finished point
    before = (out / "points" / "000" / "intercept-linear" / "trials.csv").stat().st_mtime_ns
    res = CliRunner().invoke(cli, ["sensitivity", "--settings", str(spec_file), "--out", str(out), "--workers", "1",
                                   "--resume"])
    assert res.exit_code == 0, res.output
    assert (out / "points" / "000" / "intercept-linear" / "trials.csv").stat().st_mtime_ns == before
    assert pd.read_csv(out / "effects.csv").equals(effects)


def test_a_bad_sensitivity_file_is_one_line_and_leaves_nothing(tmp_path):
    bad = tmp_path / "s.toml"
    bad.write_text(TINY.replace('method = "morris"', 'method = "sobol"'))
    out = tmp_path / "o"
    res = CliRunner().invoke(cli, ["sensitivity", "--settings", str(bad), "--out", str(out)])
    assert res.exit_code == 1 and "method must be 'morris'" in res.output and "Traceback" not in res.output
    assert not out.exists()


def test_every_design_point_keeps_both_motions_in_view():
    """A point of the design is a plant the experiments accept: the line from its start box
    and the circle at the largest admissible radius stay in the camera's field at every
    point (a px/cm span up to the plant range's top once refused the identified circle)."""
    from p5cli.plant import load_spec
    from p5cli.protocols.intercept import CIRCULAR, check_in_view

    cfg = load_sensitivity(settings_path("sensitivity"))
    top = reference_plant()["ranges"]["circle_radius_cm"][1]
    base = load_spec().with_overrides({"targets": {"circle_radius_cm": top}})
    look = CIRCULAR.default_settings(spec=base)
    for x in design(cfg):
        spec, _ = point_setup(cfg.factors, x, base)
        check_in_view(spec, look, ["linear-x", "linear-y", "circular"])


def test_a_point_the_calibration_cannot_run_drops_its_whole_trajectory():
    """Morris's elementary effects need both ends of each step: a refused point takes its
    trajectory (factors + 1 consecutive points) out of the analysis, and only it."""
    from p5cli.sensitivity import complete_trajectories

    keep = complete_trajectories(4 * 6, 5, {7, 9})  # both in the second trajectory
    assert keep.tolist() == [True] * 6 + [False] * 6 + [True] * 12
    assert complete_trajectories(12, 2, {}).all()
    assert not complete_trajectories(6, 2, {0, 5}).any()
