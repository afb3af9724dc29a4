"""Servoing parts: the interaction matrix against finite differences, singular
configurations, the inverse-depth estimator, and the control law on a free-flying camera."""

import json

import numpy as np
import pytest

from p5cli.servo import (ControlLaw, InverseDepthEstimator, SingularityError, check_configuration,
                         interaction_matrix, point_interaction, reduced, stability_measure)


def _skew(w):
    return np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])


def _project(P):
    return P[:, :2] / P[:, 2:3]


def test_interaction_matrix_matches_finite_differences():
    rng = np.random.default_rng(0)
    for _ in range(20):
        P = rng.uniform([-0.3, -0.3, 0.5], [0.3, 0.3, 2.0], (1, 3))
        twist = rng.normal(0, 0.2, 6)
        t, w = twist[:3], twist[3:]
        # a point fixed in the world, seen from a camera moving with (t, w): dP/dt = -t - w x P
        h = 1e-6
        P_next = P + h * (-t - np.cross(w, P))
        numeric = (_project(P_next) - _project(P))[0] / h
        x, y = _project(P)[0]
        assert np.allclose(point_interaction(x, y, P[0, 2]) @ twist, numeric, rtol=1e-4, atol=1e-7)


def test_singular_configurations_are_reported():
    with pytest.raises(SingularityError, match="collinear"):
        check_configuration([[0.0, 0.0], [0.1, 0.1], [0.2, 0.2]], [1, 1, 1])
    with pytest.raises(SingularityError, match="equations"):
        check_configuration([[0.0, 0.1], [0.1, 0.0]], [1, 1])
    with pytest.raises(SingularityError, match="image centre"):
        check_configuration([[0.0, 0.0], [0.1, 0.0], [0.0, 0.1]], [1, 1, 1])
    assert check_configuration([[0.1, 0.1], [-0.1, 0.1], [-0.1, -0.1], [0.1, -0.12]], [1, 1.1, 0.9, 1]) < 1e4
    # the P-5's four motions: two points suffice
    assert check_configuration([[0.1, 0.05], [-0.1, -0.02]], [1, 1], columns=(0, 1, 2, 5)) < 1e4


def test_inverse_depth_converges_on_a_constant_depth_pass():
    Z_true, T = 0.8, 0.02
    est = InverseDepthEstimator(zeta0=1 / 2.0, p0=10.0, noise=1e-8)  # starts believing 2 m
    rng = np.random.default_rng(1)
    P = np.array([0.1, -0.05, Z_true])
    t = np.array([0.05, 0.02, 0.0])  # lateral translation: the depth stays Z_true
    for _ in range(60):
        x, y = P[:2] / P[2]
        P2 = P - T * t
        dy = P2[:2] / P2[2] - np.array([x, y]) + rng.normal(0, 1e-5, 2)
        est.update(x, y, dy, t, np.zeros(3), T)
        P = P2
    assert est.depth == pytest.approx(Z_true, rel=0.02)
    assert est.p < 1.0


def _simulate(world, pose_R, pose_t, des, columns, steps=200, T=0.05, Gl=0.0, delay=1):
    """A free-flying camera servoing ``world`` points to the desired features ``des``."""
    n_dof = len(columns)
    law = ControlLaw(np.eye(2 * len(world)), Gl * np.eye(n_dof), delay)
    pending = []
    errors, stab = [], []
    for _ in range(steps):
        P = (world - pose_t) @ pose_R  # camera-frame coordinates (R columns: camera axes in the world)
        y = _project(P)
        errors.append(np.linalg.norm(y - des))
        L = reduced(interaction_matrix(y, P[:, 2]), columns)
        J = T * L
        stab.append((stability_measure(J, law.Gw, law.Gl), stability_measure(J, law.Gw, law.Gl, on_range=True)))
        u = law.command(y.reshape(-1), des.reshape(-1), J)
        pending.append(u)
        u_now = pending.pop(0) if len(pending) >= delay else np.zeros(n_dof)
        twist = np.zeros(6)
        twist[list(columns)] = u_now
        v, w = twist[:3], twist[3:]
        pose_t = pose_t + T * pose_R @ v
        pose_R = pose_R @ (np.eye(3) + T * _skew(w))
        U, _, Vt = np.linalg.svd(pose_R)
        pose_R = U @ Vt
    return np.array(errors), np.array(stab).T


@pytest.mark.parametrize("n_points", [3, 4])
def test_six_column_law_converges_on_a_free_flying_camera(n_points):
    world = np.array([[0.1, 0.1, 1.0], [-0.1, 0.1, 1.05], [-0.1, -0.1, 0.95], [0.12, -0.1, 1.0]])[:n_points]
    des = _project(world - np.array([0.0, 0.0, 0.0]))  # seen from the origin, looking along z
    R0 = np.eye(3) + 0.1 * _skew([0.05, -0.04, 0.3])
    U, _, Vt = np.linalg.svd(R0)
    errors, stab = _simulate(world, U @ Vt, np.array([0.03, -0.02, -0.1]), des, (0, 1, 2, 3, 4, 5))
    assert errors[-1] < 1e-4 * errors[0] + 1e-9
    full, acting = stab
    assert (full <= 1 + 1e-9).all() and (acting < 1.0).all()
    if n_points == 3:  # a square J: the paper's measure itself is below 1
        assert (full < 1.0).all()


def test_p5_four_column_law_with_delay_converges():
    world = np.array([[0.1, 0.05, 0.0], [-0.1, -0.03, 0.0], [0.02, 0.1, 0.0]]) + [0.0, 0.0, 0.55]
    des = _project(world)
    Rz = np.array([[np.cos(0.2), -np.sin(0.2), 0], [np.sin(0.2), np.cos(0.2), 0], [0, 0, 1]])
    errors, stab = _simulate(world, Rz, np.array([0.04, 0.03, -0.08]), des, (0, 1, 2, 5), steps=300, Gl=0.01,
                             delay=2)
    assert errors[-1] < 1e-3 * errors[0]
    full, acting = stab
    assert (full <= 1 + 1e-9).all() and (acting < 1.0).all()


def test_servo_end_to_end_on_the_plant(tmp_path, calibration_file):
    import pandas as pd
    from click.testing import CliRunner

    from p5cli.cli import cli

    out = tmp_path / "servo"
    res = CliRunner().invoke(cli, ["servo", "--target", "static", "--target", "circular", "--duration", "6",
                                   "--law", "paper", "--speed", "1", "--out", str(out),
                                   "--calibration", str(calibration_file), "--plant", "documented"])
    assert res.exit_code == 0, res.output
    s = pd.read_csv(out / "summary.csv").set_index("row")
    assert list(s.index) == ["static paper", "circular paper 1x"] and (s.status == "ok").all()
    # the laser reaches the still disk (from 3 cm away) well within 5 s and stays within a few px
    assert s.at["static paper", "time_to_1px_s"] < 5.0 and s.at["static paper", "steady_max_px"] < 5.0
    # it follows the circle with a small steady lag, far below look-then-move's tens of px
    assert s.at["circular paper 1x", "steady_rms_px"] < 8.0
    trace = pd.read_csv(out / "trials.csv")
    for col in ("t_s", "law", "speed", "err_px", "u_x_cm_s", "depth_est_cm", "depth_true_cm", "stability"):
        assert col in trace.columns
    assert (trace.stability <= 1.0 + 1e-9).all() and (out / "servo.png").exists()
    # the command's headline: a line per run with its steady error and when it came within 1 px
    line = next(li for li in res.output.splitlines() if li.strip().startswith("static paper:"))
    assert f"steady {s.at['static paper', 'steady_rms_px']:.3g} px RMS" in line and "within 1 px at" in line


def test_the_feedforward_law_cancels_a_moving_target_s_lag_and_its_depth_is_not_fooled(tmp_path,
                                                                                      reference_calibration):
    """On the reference plant's linear target at the thesis's speed and at twice it, the
    paper's law lags by px, a lag that grows with the speed, and its depth estimate runs off
    with the target's motion; the feed-forward law cancels the lag (its steady error is
    under 0.6 of the paper's at 1x and 2x, and under a fifth of the paper's lag at 2x) and
    its depth (from the outline during the dip)
    stays within 5% after 1 s."""
    import pandas as pd
    from click.testing import CliRunner

    from p5cli.cli import cli

    plant, calibration = reference_calibration
    out = tmp_path / "servo"
    res = CliRunner().invoke(cli, ["servo", "--target", "linear", "--duration", "10", "--speed", "1", "--speed", "2",
                                   "--out", str(out), "--calibration", str(calibration),
                                   "--plant", plant])
    assert res.exit_code == 0, res.output
    s = pd.read_csv(out / "summary.csv").set_index("row")
    assert json.loads((out / "manifest.json").read_text())["settings"]["laws"] == ["paper", "feedforward"]
    for v in ("1x", "2x"):
        paper, ff = s.loc[f"linear paper {v}"], s.loc[f"linear feedforward {v}"]
        assert paper.steady_rms_px > 3.0 and ff.steady_rms_px < 0.6 * paper.steady_rms_px
        assert ff.depth_err_after_1s_pct < 5.0 < paper.depth_err_after_1s_pct
    rms = s.steady_rms_px
    assert rms["linear paper 2x"] > 1.5 * rms["linear paper 1x"]  # the lag grows with the speed ...
    # ... the feed-forward's stays a small part of it (the bearings' stick-slip under small streamed
    # commands grows with the speed, a pixel at 2x, where the paper's lag grows by its whole size)
    assert rms["linear feedforward 2x"] < 0.2 * rms["linear paper 2x"]
    # a faster line covers the same path in less time
    assert s.at["linear paper 2x", "frames"] < 0.6 * s.at["linear paper 1x", "frames"]


def test_the_outline_depth_is_exact_on_a_pinhole_and_ignores_sliding():
    """ScaleDepth on a synthetic outline: a disk of radius R at depth Z0 - s (camera approach
    s, a 3 cm dip) seen at image distance rho, its radius grown by (1 + kappa rho) by its
    visible side while it slides in from the edge of the view.  Without noise the depth is
    within 0.5% (the first-order side term) without knowing R; leaving the side out of the
    model reads the sliding as depth (over 5% off); with the radius's 0.2% frame noise it is
    within 3%; without any approach the prior stands."""
    from p5cli.servo.depth import ScaleDepth

    R, Z0, kappa = 1.25, 55.0, 0.05

    def run(noise, seed, with_side=True, dip=1.5):
        rng = np.random.default_rng(seed)
        est = ScaleDepth(40.0, 0.002)
        for k in range(90):
            t = k / 30.0
            s = dip * (1.0 - np.cos(2.0 * np.pi * t)) if t < 1.0 else 0.0
            rho = 0.2 * max(0.0, 1.0 - t)
            a = R / (Z0 - s) * (1.0 + kappa * rho) * (1.0 + noise * rng.standard_normal())
            est.observe(a, s, rho if with_side else 0.0)
        return est.depth

    assert abs(run(0.0, 0) - Z0) < 0.005 * Z0
    assert abs(run(0.0, 0, with_side=False) - Z0) > 0.05 * Z0
    assert all(abs(run(0.002, seed) - Z0) < 0.03 * Z0 for seed in range(4))
    assert run(0.0, 0, dip=0.0) == pytest.approx(40.0, rel=0.02)


def test_the_target_motion_filter_follows_a_turning_target_from_a_moving_camera():
    """TargetMotion places the target on the table from the camera's position and the
    feature at its depth, so the camera's own motion (here a wobble the target does not
    share) cancels; a target on the thesis's circle at 4x its speed is followed with a
    velocity error of a few % of its speed, and the feed-forward command is that velocity
    in camera axes (camera y = -base y)."""
    from p5cli.servo.control import TargetMotion

    f = TargetMotion(10.0, 1.0e-4)
    w, r, Z, T = 0.63, 10.16, 55.0, 1.0 / 30
    errs = []
    for k in range(300):
        t = k * T
        target = r * np.array([np.cos(w * t), np.sin(w * t)])
        cam = 3.0 * np.array([np.sin(2.0 * t), np.cos(3.0 * t)])
        xy = (target - cam) / Z * np.array([1.0, -1.0])  # normalised coordinates, camera y = -base y
        v = f.update(cam, xy, Z, T)
        errs.append(np.linalg.norm(v - r * w * np.array([-np.sin(w * t), np.cos(w * t)])))
    assert max(errs[150:]) < 0.05 * r * w
    assert f.camera_command() == pytest.approx([v[0], -v[1]])


def test_an_unknown_law_is_refused():
    import dataclasses

    from p5cli.protocols.servo import EXPERIMENT
    from p5cli.settings import SettingsError

    with pytest.raises(SettingsError, match="laws must be some of paper, feedforward"):
        dataclasses.replace(EXPERIMENT.default_settings(), laws=("magic",))
    with pytest.raises(SettingsError, match="speeds must be"):
        dataclasses.replace(EXPERIMENT.default_settings(), speeds=(20.0,))
