"""Calibration: the least-squares fit, and the thesis's procedure in the plant."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from p5cli.calibration import (
    CALIBRATION_FILE, PARTIAL_FILE, CalibrationError, base_error_cm, fit_affine, load_calibration,
    run_calibration,
)
from p5cli.cli import cli

TRUE = np.array([[0.0621, 0.0011, 0.3], [-0.0008, 0.0619, -0.2]])


def _pairs(n, rng, noise=0.0):
    cam = rng.uniform(-240, 240, (n, 2))
    l5 = cam @ TRUE[:, :2].T + TRUE[:, 2] + rng.normal(0, noise, (n, 2))
    return cam, l5


def test_fit_recovers_exact_map():
    cam, l5 = _pairs(12, np.random.default_rng(0))
    fit = fit_affine(cam, l5)
    assert np.allclose(fit.map.coefficients, [*TRUE[0], *TRUE[1]], atol=1e-12)
    assert max(fit.mse_cm2) < 1e-20
    assert np.allclose(fit.inversion_check, np.eye(3), atol=1e-9)
    assert np.allclose(fit.map.inverse().apply(fit.map.apply(cam)), cam, atol=1e-9)


def test_fit_within_noise():
    rng = np.random.default_rng(1)
    cam, l5 = _pairs(200, rng, noise=0.05)
    fit = fit_affine(cam, l5)
    pred = fit.map.apply(cam)
    truth = cam @ TRUE[:, :2].T + TRUE[:, 2]
    assert np.sqrt(np.mean((pred - truth) ** 2)) < 0.02  # well inside the 0.05 cm noise
    assert all(0.0015 < m < 0.0035 for m in fit.mse_cm2)  # ~ noise^2 = 0.0025


@pytest.mark.parametrize("cam, l5, needle", [
    (np.zeros((2, 2)), np.zeros((2, 2)), "at least 3"),
    (np.zeros((4, 2)), np.zeros((3, 2)), "4 camera points but 3"),
    (np.zeros((4, 3)), np.zeros((4, 3)), "(N, 2)"),
    (np.array([[0, 0], [1, 1], [2, 2], [3, 3.0]]), np.ones((4, 2)), "collinear"),
    (np.array([[0, 0], [1, np.nan], [2, 0]]), np.ones((3, 2)), "finite"),
])
def test_degenerate_inputs_raise(cam, l5, needle):
    with pytest.raises(CalibrationError, match=needle.replace("(", r"\(").replace(")", r"\)")):
        fit_affine(cam, l5)


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory, spec):
    out = tmp_path_factory.mktemp("cal")
    fit = run_calibration(out, spec, seed=0)
    return out, fit


def test_procedure_map_carries_pixels_to_base(calibrated, spec):
    out, fit = calibrated
    cal = load_calibration(out / CALIBRATION_FILE)
    data = json.loads((out / CALIBRATION_FILE).read_text())
    assert len(data["points"]) == 12 and not (out / PARTIAL_FILE).exists()
    assert (out / "manifest.json").exists()
    # at the 12 points: the fit's residuals (link-5 = base distances, cm)
    res = np.hypot(*fit.residuals_cm.T)
    assert np.sqrt(np.mean(res ** 2)) < 0.1
    # at held-out points, through the whole chain pixel -> link 5 -> base
    errs = [base_error_cm(cal, spec, 50 + i, obj, rob) for i, (obj, rob) in enumerate(
        [((95.0, 5.0), (90.0, 0.0)), ((100.0, -5.0), (104.0, -2.0)), ((70.0, 20.0), (75.0, 15.0)),
         ((112.0, -28.0), (110.0, -30.0)), ((84.0, 9.0), (90.0, 0.0))])]
    assert np.sqrt(np.mean(np.square(errs))) < 0.1, errs
    assert max(errs) < 0.2, errs
    # the scale is the plant's: ~1/16 cm per full-frame px
    assert abs(cal.map.a - 1 / spec.camera.px_per_cm_full) < 0.002


def test_interrupted_calibration_resumes_to_the_same_numbers(calibrated, spec, tmp_path):
    out_full, _ = calibrated
    out = tmp_path / "cal"
    assert run_calibration(out, spec, seed=0, stop_after=5) is None
    partial = json.loads((out / PARTIAL_FILE).read_text())
    assert len(partial["points"]) == 5 and not (out / CALIBRATION_FILE).exists()
    other = CliRunner().invoke(cli, ["calibrate", "--out", str(out), "--seed", "0"])  # the identified plant's
    assert other.exit_code == 1 and "other settings" in other.output and "Traceback" not in other.output
    res = CliRunner().invoke(cli, ["calibrate", "--out", str(out), "--seed", "0", "--plant", "documented"])
    assert res.exit_code == 0, res.output
    assert "resumed" in res.output
    a = json.loads((out / CALIBRATION_FILE).read_text())
    b = json.loads((out_full / CALIBRATION_FILE).read_text())
    assert a["coefficients"] == b["coefficients"] and a["points"] == b["points"]


def test_resume_refuses_other_settings(spec, tmp_path):
    run_calibration(tmp_path, spec, seed=0, points=4, stop_after=1)
    with pytest.raises(CalibrationError, match="other settings"):
        run_calibration(tmp_path, spec, seed=1, points=4)


def test_reduced_run_through_cli(tmp_path):
    res = CliRunner().invoke(cli, ["calibrate", "--out", str(tmp_path / "c"), "--points", "4"])
    assert res.exit_code == 0, res.output
    assert len(json.loads((tmp_path / "c" / CALIBRATION_FILE).read_text())["points"]) == 4
    again = CliRunner().invoke(cli, ["calibrate", "--out", str(tmp_path / "c"), "--points", "4"])
    assert again.exit_code == 2 and "--force" in again.output


@pytest.mark.parametrize("content, needle", [(None, "not found"), ("{not json", "corrupt"),
                                             ('{"coefficients": {}}', "corrupt")])
def test_bad_calibration_files(tmp_path, content, needle):
    path = tmp_path / "calibration.json"
    if content is not None:
        path.write_text(content)
    with pytest.raises(CalibrationError, match=needle):
        load_calibration(path)


def test_pointer_target_carries_the_laser_onto_the_seen_point():
    from p5cli.calibration import Calibration, CameraToLink5
    from p5cli.kinematics import fk, working_joints

    cal = Calibration(CameraToLink5(1 / 16, 0.0, 0.0, 0.0, 1 / 16, 0.0), np.array([64.0, 0.0]), "<test>")
    T05 = fk(working_joints(90.0, 0.0))
    # the table point under the camera axis is link 5's own (x, y)
    assert np.allclose(cal.table_point([0.0, 0.0], T05), T05[:2, 3], atol=1e-9)
    # a point seen at the laser's pixel needs no move
    assert np.allclose(cal.pointer_target([64.0, 0.0], T05), T05[:2, 3], atol=1e-9)
    # 16 px right is +1 cm link-5 x = base x; 16 px down is +1 cm link-5 y = base -y
    assert np.allclose(cal.pointer_target([80.0, 16.0], T05), T05[:2, 3] + [1.0, -1.0], atol=1e-9)
