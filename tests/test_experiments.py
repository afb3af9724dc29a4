"""Table 4.1, repeatability and timing end to end through the CLI, on small trial counts,
and the analysis they rest on."""

import json

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from p5cli.cli import cli
from p5cli.protocols import static_imaging as stat

CONTRACT = ("trials.csv", "summary.csv", "comparison.csv", "manifest.json")


@pytest.fixture
def run():
    runner = CliRunner()
    return lambda *args: runner.invoke(cli, [str(a) for a in args])


def _files(out):
    return {name: (out / name) for name in CONTRACT}


def test_static_imaging_end_to_end(run, tmp_path):
    out = tmp_path / "si"
    res = run("static-imaging", "--trials", 6, "--out", out, "--seed", 3, "--held-series", "2,24")
    assert res.exit_code == 0, res.output
    for f in _files(out).values():
        assert f.exists()
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary.row) == [f"{p}{r}" for p in range(1, 6) for r in "AB"] + ["average"]
    for q in stat.QUANTITIES:
        assert q in summary.columns
    runs = summary[summary.row != "average"]
    # the disk is imaged where the thesis saw it (placement through the pinhole model)
    for r in runs.itertuples():
        tx, ty = stat.thesis_position_px(int(r.row[0]))
        assert abs(r.mean_x - tx) < 1.5 and abs(r.mean_y - ty) < 1.5, r
    # a held pose: a few pixels at most (the thesis's claim, every sigma below a pixel, is
    # tests/test_tables.py's strict xfail: the identified plant's held pose misses it)
    assert (runs[["std_x", "std_y", "std_R"]] < 3.0).all().all()
    assert summary.set_index("row").at["average", "std_x"] == pytest.approx(runs.std_x.mean())
    comp = pd.read_csv(out / "comparison.csv")
    assert list(comp.columns) == ["experiment", "row", "quantity", "simulated", "thesis", "ratio"]
    assert len(comp) == 63 and comp.simulated.notna().all()
    assert np.allclose(comp.ratio, comp.simulated / comp.thesis)
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == 10 * 6 * 5 and set(trials.method) == {"crosshairs", "crosshairs-half", "turtle",
                                                                  "filtered-turtle", "moments"}
    assert (trials.status == "ok").all()
    # Table 4.1's cross-hairs are the listing's INTEGER zoomed pixels; the half-pixel ones are another method
    xh = trials[trials.method == "crosshairs"]
    assert (xh.x == xh.x.round()).all() and (xh.y == xh.y.round()).all()
    half = trials[trials.method == "crosshairs-half"]
    assert (half.x != half.x.round()).any() or (half.y != half.y.round()).any()
    methods = pd.read_csv(out / "methods.csv")
    assert set(methods.method) == set(trials.method) and len(methods) == 5 * 11
    for name in ("acf.csv", "allan.csv", "acf.png", "allan.png"):
        assert (out / name).stat().st_size > 0
    acf = pd.read_csv(out / "acf.csv")
    lag0 = acf[acf.lag == 0].acf.dropna()  # undefined (NaN) where a short run never moved: INTEGER centres often do not
    assert len(lag0) >= 1 and np.allclose(lag0, 1.0)
    man = json.loads((out / "manifest.json").read_text())
    assert man["counts_by_status"] == {"ok": 60} and man["seed"] == 3 and man["sim_seconds"] > 0
    # the held pose's two series: back to back from one snap period (a frame's readout, 1/30 s), one a second up to a quarter of 24 s
    allan = pd.read_csv(out / "allan.csv")
    held = allan[allan.series == "held"]
    assert set(held.row) == {"held-fast", "held-slow"} and set(allan.series) == {"table", "held"}
    assert held.tau_s.min() == pytest.approx(1 / 30, rel=0.01) and held.tau_s.max() == pytest.approx(4.0, rel=0.01)
    assert (held[held.row == "held-fast"].tau_s < 1.0).all() and (held.allan_dev_px > 0).all()
    assert len(trials[trials.row.str.startswith("held")]) == 0  # never a row of Table 4.1


def test_repeatability_end_to_end(run, tmp_path, calibration_file):
    out = tmp_path / "rep"
    res = run("repeatability", "--trials", 4, "--out", out, "--calibration", calibration_file, "--plant", "documented")
    assert res.exit_code == 0, res.output
    # the thesis's row label names its 100 trials; the line says how many this run's numbers come from
    assert all("100 trials" in line and "(4 ran)" in line for line in res.output.splitlines() if "std_" in line)
    trials = pd.read_csv(out / "trials.csv")
    assert len(trials) == 4 and (trials.status == "ok").all()
    # the laser lands on the disk: where the move ended in its tolerance and the home move before it
    assert (np.hypot(trials.err_x, trials.err_y) < 20).all()  # on the disk, inside its 40 px diameter
    assert (trials.move_s > 0.2).all()
    summary = pd.read_csv(out / "summary.csv")
    assert {"std_x", "std_y", "std_r", "mean_err_x"} <= set(summary.columns)
    comp = pd.read_csv(out / "comparison.csv")
    assert set(comp.quantity) == {"std_x", "std_y", "std_r"} and comp.simulated.notna().all()


def test_timing_end_to_end(run, tmp_path, calibration_file):
    """Timing reads the interception runs' looks and moves: run i is trial i // 12 of the
    row motions[i % 3], horizons_s[(i // 3) % 4]; asking for more runs than they hold is a
    usage error that names the allowed count."""
    lin, circ, out = tmp_path / "lin", tmp_path / "circ", tmp_path / "tim"
    for cmd, folder in (("intercept-linear", lin), ("intercept-circular", circ)):
        res = run(cmd, "--trials", 1, "--horizon", 3, "--out", folder, "--calibration", calibration_file, "--plant", "documented")
        assert res.exit_code == 0, res.output
    res = run("timing", "--trials", 4, "--out", tmp_path / "none", "--linear", lin, "--circular", circ,
              "--settings", _timing_toml(tmp_path))
    assert res.exit_code == 2 and "allowed: 1..3 runs" in res.output and not (tmp_path / "none").exists()
    res = run("timing", "--out", tmp_path / "none", "--linear", lin, "--circular", circ)  # T = 5, 7, 9 missing
    assert res.exit_code == 2 and "holds no trials of linear-x at T=5 s" in res.output
    res = run("run", "timing", "--trials", 3, "--out", out, "--linear", lin, "--circular", circ,
              "--settings", _timing_toml(tmp_path))
    assert res.exit_code == 0, res.output
    trials = pd.read_csv(out / "trials.csv")
    assert list(trials.motion) == ["linear-x", "linear-y", "circular"] and (trials.status == "ok").all()
    src = pd.concat([pd.read_csv(lin / "trials.csv"), pd.read_csv(circ / "trials.csv")]).set_index("seed")
    assert np.allclose(trials.robot_move_time_s, src.loc[trials.seed, "move_s"])
    assert np.allclose(trials.calculation_time_s, src.loc[trials.seed, "calc_wall_s"])
    assert (trials.calculation_time_s > 0).all() and (trials.calculation_time_s < 1).all()
    moved = trials[~trials.hold]
    assert ((moved.robot_move_time_s > 0.2) & (moved.robot_move_time_s < 3)).all()
    comp = pd.read_csv(out / "comparison.csv").set_index("quantity")
    assert comp.at["robot_move_time", "simulated"] == pytest.approx(moved.robot_move_time_s.mean())
    assert (out / "timing.png").exists()
    # no plant of its own: its manifest names the plant its inputs ran on (the documented one, not the default)
    from p5cli.plant.spec import load_spec

    assert json.loads((out / "manifest.json").read_text())["spec"] == load_spec("documented").as_dict()


def _timing_toml(tmp_path):
    path = tmp_path / "timing.toml"
    path.write_text('runs = 3\nmotions = ["linear-x", "linear-y", "circular"]\nhorizons_s = [3.0]\n')
    return path


def test_workers_give_the_same_trials(run, tmp_path, calibration_file):
    a, b = tmp_path / "one", tmp_path / "two"
    for out, w in ((a, 1), (b, 2)):
        res = run("repeatability", "--trials", 3, "--out", out, "--calibration", calibration_file, "--plant", "documented", "--workers", w)
        assert res.exit_code == 0, res.output
    assert (a / "trials.csv").read_text() == (b / "trials.csv").read_text()


def test_missing_calibration_names_the_command(run, tmp_path):
    res = run("repeatability", "--trials", 1, "--out", tmp_path / "t", "--calibration", tmp_path / "none.json")
    assert res.exit_code == 1 and "p5 calibrate" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "t" / "trials.csv").exists()


def test_existing_results_are_not_overwritten(run, tmp_path):
    out = tmp_path / "si"
    out.mkdir()
    (out / "summary.csv").write_text("keep\n")
    res = run("static-imaging", "--trials", 2, "--out", out)
    assert res.exit_code == 2 and "--force" in res.output
    assert (out / "summary.csv").read_text() == "keep\n"


@pytest.mark.parametrize("args, needle", [(["--trials", "0"], "trials"), (["--workers", "0"], "workers"),
                                          (["--seed", "x"], "seed"), (["--held-series", "3"], "FAST,SLOW"),
                                          (["--held-series", "3,-1"], ">= 0")])
def test_bad_experiment_options(run, tmp_path, args, needle):
    res = run("static-imaging", "--out", tmp_path / "o", *args)
    assert res.exit_code == 2 and needle in res.output


def test_acf_and_allan_tell_white_from_slow_noise():
    rng = np.random.default_rng(0)
    white = rng.normal(0, 1, 2000)
    walk = np.cumsum(rng.normal(0, 0.1, 2000))
    assert abs(stat._acf(white, 5)[1]) < 0.1 and stat._acf(walk, 5)[1] > 0.9
    aw = dict(stat._allan(white, 0.1))
    # white noise averages down as 1/sqrt(tau)
    assert aw[1.6] / aw[0.1] == pytest.approx(0.25, rel=0.3)
    # gaps are tolerated
    gappy = white.copy()
    gappy[::7] = np.nan
    assert np.isfinite(stat._acf(gappy, 3)).all()


def test_shape_bias_shows_the_cross_hairs_bias_and_its_removal(run, tmp_path):
    out = tmp_path / "shapes"
    res = run("shape-bias", "--trials", 4, "--out", out)
    assert res.exit_code == 0, res.output
    s = pd.read_csv(out / "summary.csv").set_index(["shape", "method"])
    rect = "rectangle 4 x 1.5 cm at 30 deg"
    # chord midpoints are pulled off a turned rectangle; boundary and area centroids are not
    assert s.loc[(rect, "crosshairs"), "off_moments"] > 3.0
    for m in ("turtle", "filtered-turtle"):
        assert s.loc[(rect, m), "off_moments"] < 1.0
    for m in ("turtle", "filtered-turtle"):
        assert s.loc[("disk", m), "off_moments"] < 1.0
    # every method is near the pinhole truth on the disk; the cross-hairs' INTEGER centres
    # truncate, so theirs lies within a pixel below it on each axis
    assert (s.loc["disk"].drop(index="crosshairs").bias < 1.0).all()
    cross = s.loc[("disk", "crosshairs")]
    assert -1.3 < cross.bias_x < 0.3 and -1.3 < cross.bias_y < 0.3 and cross.off_moments < 1.5
    assert (out / "shapes.png").exists() and len(pd.read_csv(out / "trials.csv")) == 3 * 4 * 4


def test_unknown_object_shape_is_refused(spec):
    from p5cli.plant import Shape

    with pytest.raises(ValueError, match="disk, square or rectangle"):
        Shape("triangle", kind="triangle")


def test_laser_depth_holds_the_height_over_a_step_and_a_ramp(run, tmp_path, calibration_file):
    out = tmp_path / "ld"
    res = run("laser-depth", "--out", out, "--calibration", calibration_file, "--plant", "documented")
    assert res.exit_code == 0, res.output
    trials = pd.read_csv(out / "trials.csv")
    assert set(trials.surface) == {"step 5 cm", "ramp 6 cm over 12 cm"} and (trials.status == "ok").all()
    s = pd.read_csv(out / "summary.csv").set_index("row")
    # the arm climbs the 5 and 6 cm reliefs: without the laser the standoff error would reach them
    assert (s.standoff_error_rms_cm < 0.5).all() and (s.standoff_error_max_cm < 2.0).all()
    high = trials[trials.surface_under_camera_cm >= 5.0]
    assert (high.z_cmd_cm > 64.0).all()
    assert (out / "laser-depth.png").exists()


def test_static_imaging_trials_scale_its_held_series_and_bursts():
    """A shorter run asks for shorter held-pose series and fewer bursts; --held-series wins."""
    from p5cli.protocols.static_imaging import EXPERIMENT as static

    s = static.default_settings()
    short = static.configure(s, {"trials": s.measurements // 20})
    assert short.held_series_s == pytest.approx(tuple(v / 20 for v in s.held_series_s))
    assert short.bursts == max(1, round(s.bursts / 20))
    given = static.configure(s, {"trials": 50, "held_series_s": (5.0, 6.0)})
    assert given.held_series_s == (5.0, 6.0) and given.bursts == s.bursts
    assert static.configure(s, {"trials": 2 * s.measurements}).held_series_s == s.held_series_s
    assert static.configure(s, {}) == s
