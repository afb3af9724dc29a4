"""The noise inside a look: still-disk looks as a Table 4.2 trial takes them, each image's
error against the calibrated pixel of the disk's true place, and the moments
compare-estimators reads."""

import numpy as np
import pandas as pd
import pytest
from click.testing import CliRunner

from p5cli.calibration import load_calibration
from p5cli.cli import cli
from p5cli.kinematics import fk, home_joints
from p5cli.protocols.intercept import LookSettings
from p5cli.protocols.look_noise import covariance_table, look_errors, noise_matrices, summarise_noise
from p5cli.settings import load_settings

GROSS = load_settings(LookSettings, "intercept").gross_px


def test_the_calibration_s_inverse_maps_back(spec, calibration_file):
    cal = load_calibration(calibration_file, spec)
    T = fk(home_joints(spec.geometry.home_xyz_cm))
    for px in ((0.0, 0.0), (80.0, -60.0), (-120.0, 100.0)):
        xy = cal.table_point(px, T)
        assert cal.pixel_of(xy, T) == pytest.approx(px, abs=1e-9)


@pytest.fixture(scope="module")
def still(tmp_path_factory, calibration_file):
    out = tmp_path_factory.mktemp("ln") / "ln"
    res = CliRunner().invoke(cli, ["look-noise", "--trials", "6", "--out", str(out), "--calibration",
                                   str(calibration_file), "--plant", "documented", "--workers", "2"])
    assert res.exit_code == 0, res.output
    return out


def test_a_look_measures_each_image_against_the_disk_s_true_pixel(still):
    trials = pd.read_csv(still / "trials.csv")
    # 6 looks of 3 images and 6 of 8 (look-noise.toml's two looks) per motion, one row per image
    assert len(trials) == 4 * (6 * 3 + 6 * 8) and (trials.status == "ok").all()
    assert set(trials.motion) == {"still", "linear-x", "linear-y", "circular"}
    assert set(trials.groupby(["look", "motion"]).burst.nunique()) == {6}
    # a still disk stays put; a moving one moves by its speed between images
    g = trials[(trials.images == 8) & (trials.burst == 0)].sort_values("image")
    still, line = g[g.motion == "still"], g[g.motion == "linear-x"]
    assert still.object_x_cm.nunique() == 1 and line.object_x_cm.diff().abs().iloc[1:].gt(0.5).all()
    # the last image is at 0 s, the images 17/60 s apart (the field sync of a 0.25 s wait)
    t = trials[(trials.images == 8) & (trials.burst == 0) & (trials.motion == "still")].sort_values("image").t_s.to_numpy()
    assert t[-1] == 0 and np.allclose(np.diff(t), 17 / 60, atol=1e-6)
    # errors of a few px: the centre is found where the calibration puts the disk
    e = np.hypot(trials.fractional_x - trials.true_x, trials.fractional_y - trials.true_y)
    assert e.max() < 20
    # INTEGER zoomed centres: full-frame px on the even grid the listing's x2 makes
    assert np.allclose(trials.integer_x % 2, 0) and np.allclose(trials.integer_y % 2, 0)


def test_the_moments_are_those_of_the_errors(still):
    trials = pd.read_csv(still / "trials.csv")
    cov = pd.read_csv(still / "covariance.csv")
    assert np.allclose(cov.moment_px2, covariance_table(trials, [(3, 0.25), (8, 0.25)], GROSS).moment_px2)
    Sx, Sy = noise_matrices(cov, 8, 0.25, "fractional")
    e, _ = look_errors(trials, 8, 0.25, "fractional", gross_px=GROSS)  # the moving looks without a gross image, pooled
    s = summarise_noise(trials, [(3, 0.25), (8, 0.25)], GROSS).set_index("row")
    line = s.loc["fractional 8 images 0.25 s moving"]
    assert len(e) == line.looks == 18 - line.gross_looks and Sx.shape == (8, 8)
    assert np.allclose(Sx, e.T @ e / len(e)) and np.allclose(Sy, Sy.T)
    assert line.rms_x == pytest.approx(np.sqrt(np.mean(np.diag(Sx))))
    assert line.common_x >= 0 and line.fast_x >= 0
    assert s.loc["fractional 8 images 0.25 s still"].looks + s.loc["fractional 8 images 0.25 s still"].gross_looks == 6
    with pytest.raises(KeyError, match="it holds"):
        noise_matrices(cov, 5, 0.25, "fractional")


def test_the_committed_run_s_largest_gross_image_replays_as_a_hold_correction_s_jolt():
    """The committed look-noise run's worst gross image, replayed from its seed on the run's
    plant and calibration: the same centres come back, the drive began a hold correction
    within the mount's ring before that image's exposure, and the images before it are on
    their look's line (the centre finder is not at fault: the camera was tilted)."""
    from dataclasses import replace
    from pathlib import Path

    from p5cli.estimation.gate import departures
    from p5cli.experiment import Context
    from p5cli.plant import load_spec
    from p5cli.protocols import EXPERIMENTS
    from p5cli.protocols.look_noise import RING_S, noise_look

    ref = Path(__file__).resolve().parents[1] / "results"
    trials = pd.read_csv(ref / "look-noise" / "trials.csv")
    g = trials[trials.images == 8].assign(ex=lambda d: d.fractional_x - d.true_x)
    dev = g.groupby(["motion", "burst"]).ex.apply(lambda e: np.abs(departures(e.to_numpy()[None])).max())
    motion, burst = dev.idxmax()
    look = g[(g.motion == motion) & (g.burst == burst)].sort_values("image")
    exp = EXPERIMENTS["look-noise"]
    spec = load_spec()
    cal = load_calibration(ref / "calibration" / "calibration.json", spec)
    ctx = Context(spec, 0, exp.default_settings(spec=spec), cal, {})
    task = next(t for t in exp.tasks(ctx) if (t.motion, t.burst, t.look.images) == (motion, burst, 8))
    rows = noise_look(replace(task, seed=int(look.seed.iloc[0])))["rows"]
    again = pd.DataFrame(rows)
    assert np.allclose(again.fractional_x, look.fractional_x) and np.allclose(again.fractional_y, look.fractional_y)
    k = int(np.argmax(np.abs(departures(look.ex.to_numpy()[None]))[0]))
    assert dev.max() > 10 and 0 <= again.since_correction_s.iloc[k] <= RING_S
    before = look.ex.to_numpy()[:k]
    assert len(before) < 3 or np.abs(departures(before[None])).max() < 1.5
