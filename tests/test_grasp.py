"""Grasping parts: the SSD tracker and its selection measure, the depth estimator's known
approach, the gripper closing on contact, and one grasp end to end on the plant."""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

from p5cli.kinematics import working_joints
from p5cli.plant import GraspScene, Plant, Static
from p5cli.servo import InverseDepthEstimator
from p5cli.servo.tracker import FeatureTracker, TrackerError, confidence, match, remove_impulses, select_features


def _texture(seed=1, shape=(240, 256)):
    rng = np.random.default_rng(seed)
    tex = ndimage.gaussian_filter(rng.normal(0, 1, shape), 2.0)
    img = np.zeros(shape)
    img[60:180, 60:200] = (128 + 60 * tex / tex.std()).clip(0, 255)[60:180, 60:200]
    return img


def test_tracker_follows_a_shifted_textured_patch():
    img = _texture()
    shift = np.array([3.4, -2.7])  # rows, cols; sub-pixel
    moved = ndimage.shift(img, shift, order=3)
    tr = FeatureTracker(half=3, search=8)
    p0 = tr.select(img, (70, 170, 70, 190), 8)
    assert len(p0) == 8
    p1 = tr.update(moved)
    assert tr.kept.all()
    d = p1 - p0
    assert np.allclose(d.mean(axis=0), shift, atol=0.1)
    assert np.all(np.abs(d - shift) < 0.35)
    # and back over several frames: the displacements accumulate
    back = ndimage.shift(img, shift + [2.0, 2.0], order=3)
    p2 = tr.update(back)
    assert np.allclose((p2 - p0).mean(axis=0), shift + 2.0, atol=0.15)


def test_tracker_drops_a_feature_whose_patch_is_gone():
    img = _texture()
    tr = FeatureTracker(half=3, search=8, max_residual=0.6)
    pts = tr.select(img, (70, 170, 70, 190), 4)
    blank = img.copy()
    r, c = pts[0].astype(int)
    blank[r - 12:r + 13, c - 12:c + 13] = 128.0  # the first feature's neighbourhood painted over
    tr.update(blank)
    assert not tr.kept[0] and tr.kept[1:].sum() >= 2


def test_confidence_separates_flat_edge_and_corner():
    flat = np.full((40, 40), 100.0)
    edge = np.zeros((40, 40))
    edge[:, 20:] = 200.0
    corner = np.zeros((40, 40))
    corner[20:, 20:] = 200.0
    assert confidence(flat, (20, 20)) == 0.0
    assert confidence(edge, (20, 20)) < 1e-9  # flat along the edge: no 2-D structure
    assert confidence(corner, (20, 20)) > 100.0
    # selection takes the corner, not the edge
    pts = select_features(corner + edge * 0, (5, 35, 5, 35), 1, min_confidence=20.0)
    assert np.allclose(pts[0], (20, 20), atol=2)
    with pytest.raises(TrackerError, match="edge"):
        confidence(corner, (1, 1))


def test_match_is_refused_near_the_edge_and_impulses_are_removed():
    img = _texture()
    with pytest.raises(TrackerError, match="too close"):
        match(img, img, (3, 3), 3, 8)
    dirty = img.copy()
    dirty[100, 100], dirty[120, 150] = 255.0, 0.0
    clean = remove_impulses(dirty)
    assert abs(clean[100, 100] - img[100, 100]) < 40 and abs(clean[120, 150] - img[120, 150]) < 40
    assert np.array_equal(clean[:50], dirty[:50])  # the rest untouched


def test_depth_estimator_with_a_known_approach_tracks_a_closing_camera():
    """A camera approaching a point at 10 cm/s from 50 cm: the outline point at radius R
    moves by zeta a tz T each frame; with advance() the estimate follows Z down to 15 cm."""
    rng = np.random.default_rng(3)
    R, Z, T, tz = 2.0, 50.0, 1 / 30, 10.0
    est = InverseDepthEstimator(1 / 40.0, 1e-4, 1e-8, 1e-7)
    errs = []
    while Z > 15.0:
        a = R / Z
        Z_next = Z - tz * T
        a_next = R / Z_next + rng.normal(0, 2e-4)
        est.advance(tz * T)
        est.update(a, 0.0, [a_next - a, 0.0], [0, 0, tz], np.zeros(3), T)
        Z = Z_next
        errs.append(abs(est.depth - Z) / Z)
    assert errs[-1] < 0.05 and np.median(errs[len(errs) // 2:]) < 0.05


def test_gripper_closes_on_contact_and_lifts(spec):
    with Plant(seed=0, spec=spec, scene=GraspScene()) as plant:
        plant.place_object(Static(90.0, 0.0))
        plant.step(0.3)
        g = spec.gripper
        plant.move_to(working_joints(90.0, 0.0, g.finger_length_cm + 2.5))
        plant.gripper.close()
        plant.step(0.8)
        left, right = plant.gripper.contacts()
        assert "object" in left and "object" in right
        # stopped by the object, not shut: the jaws are one diameter apart (the puck may be pushed aside)
        gap_left = 2 * g.open_half_gap_cm - sum(plant.gripper.travel_cm())
        assert gap_left == pytest.approx(2 * spec.object.radius_cm, abs=0.1)
        z0 = plant.scene.object_pose_cm()[2, 3]
        plant.move_to(working_joints(90.0, 0.0, g.finger_length_cm + 12.5))
        plant.step(1.0)
        assert plant.scene.object_pose_cm()[2, 3] - z0 > 8.0
    with Plant(seed=0, spec=spec) as plain:
        assert plain.gripper is None  # the thesis's world has no hand


@pytest.mark.parametrize("target", ["static", "circular"])
def test_one_grasp_end_to_end(spec, target):
    from p5cli.protocols.grasp import EXPERIMENT, GraspTask, grasp_attempt

    proto = EXPERIMENT.default_settings()
    r = grasp_attempt(GraspTask(spec, 7, 0, target, True, proto))
    assert r.status == "ok", r.status
    phases = [row["phase"] for row in r.trace]
    assert list(dict.fromkeys(phases)) == ["align", "coarse reach", "fine features", "fine reach", "grasp"]
    assert r.phase_reached == "withdraw" and 2.0 < r.time_s < 8.0
    # the on-line depth ends within 1 cm of the truth, the approach ends near Z_goal
    last = [row for row in r.trace if row["phase"] == "fine reach"][-1]
    assert abs(last["z_est_cm"] - last["z_true_cm"]) < 1.0
    z_goal = spec.gripper.finger_length_cm - spec.mount.drop_cm - proto.grip_depth_cm
    assert abs(last["z_true_cm"] - z_goal) < 1.5
    # ||I - J M||_2 logged every frame that ran the law (the fine-features row marks a selection)
    stab = [row["stability"] for row in r.trace if row["phase"] != "fine features"]
    assert all(math.isfinite(v) and v <= 1.0 + 1e-9 for v in stab)


def test_wilson_interval_matches_its_closed_form():
    from p5cli.protocols.grasp import wilson

    assert wilson(100, 100)[0] == pytest.approx(0.963, abs=5e-4) and wilson(100, 100)[1] == 1.0
    assert wilson(0, 10)[0] == 0.0 and wilson(0, 10)[1] == pytest.approx(0.2775, abs=5e-4)
    lo, hi = wilson(5, 10)
    assert lo == pytest.approx(0.2366, abs=5e-4) and hi == pytest.approx(0.7634, abs=5e-4)
    assert all(np.isnan(wilson(0, 0)))


def test_each_attempt_draws_its_conditions_from_the_ranges():
    """Conditions inside experiments/grasp.toml's ranges, the ones a target does not use
    NaN, the same attempt seed the same conditions; and the plant of an attempt carries
    the drawn lamp and puck."""
    from p5cli.plant import load_spec
    from p5cli.protocols.grasp import EXPERIMENT, draw_conditions
    from p5cli.protocols.grasp.conditions import condition_spec

    s = EXPERIMENT.default_settings()
    rows = [draw_conditions(tg, np.random.default_rng(i), s) for tg in ("static", "linear", "circular")
            for i in range(200)]
    assert np.isnan(draw_conditions("bar", np.random.default_rng(0), s)["diameter_cm"])
    static, linear, circular = rows[:200], rows[200:400], rows[400:]
    assert all(np.isnan(c["speed"]) for c in static) and all(np.isnan(c["start_dx_cm"]) for c in circular)
    assert all(np.isnan(c["circle_radius_cm"]) for c in linear)
    for key, rng in (("speed", s.speed_range), ("diameter_cm", s.diameter_range_cm), ("light", s.light_range)):
        v = np.array([c[key] for c in linear])
        assert (v >= rng[0]).all() and (v <= rng[1]).all() and np.ptp(v) > 0.8 * (rng[1] - rng[0])
    assert draw_conditions("linear", np.random.default_rng(3), s) == linear[3]
    spec = load_spec("documented")
    c = linear[0]
    attempt = condition_spec(spec, c)
    assert attempt.object.radius_cm == pytest.approx(c["diameter_cm"] / 2)
    assert attempt.camera.light_ambient == pytest.approx(spec.camera.light_ambient * c["light"])
    assert attempt.gripper.object_mass_kg == pytest.approx(c["mass_kg"])


def test_the_bar_is_rolled_onto_its_short_side(spec):
    """A still bar lying across the hand's closing direction: the wrist rolls (joint 5
    turns by about the bar's heading) and the pads close 2 cm apart, across its short side;
    with the roll off the same attempt lifts it held across its long side: askew."""
    import dataclasses

    from p5cli.protocols.grasp import EXPERIMENT, GraspTask, draw_conditions, grasp_attempt

    s = EXPERIMENT.default_settings()
    seed = next(i for i in range(100, 200)
                if 60.0 < draw_conditions("bar", np.random.default_rng(i), s)["yaw_deg"] % 180.0 < 120.0)
    r = grasp_attempt(GraspTask(spec, seed, 0, "bar", True, s))
    assert r.status == "ok", r.status
    assert r.grip_cm == pytest.approx(2.0, abs=0.3)
    off = dataclasses.replace(s, roll_gain=0.0, roll_tol_rad=10.0)
    r = grasp_attempt(GraspTask(spec, seed, 0, "bar", False, off))
    assert r.status == "askew" and r.grip_cm > 3.0


def test_the_speed_sweep_summary_finds_the_50_percent_speed():
    """Per target and law the rate with its interval; the 50% point interpolated between
    the ladder's speeds, NaN with the top rate when it never falls that low."""
    import pandas as pd

    from p5cli.protocols.grasp import summarise_sweep

    rows = []
    for law, rates in (("paper", [1.0, 0.6, 0.2]), ("feedforward", [1.0, 1.0, 0.9])):
        for v, rate in zip((1.0, 2.0, 4.0), rates):
            k = int(round(rate * 10))
            rows += [{"target": "linear", "law": law, "speed": v, "status": "ok", "time_s": 4.0}] * k
            rows += [{"target": "linear", "law": law, "speed": v, "status": "timeout:align",
                      "time_s": np.nan}] * (10 - k)
    summary, limits = summarise_sweep(pd.DataFrame(rows))
    assert len(summary) == 6 and (summary.ci_low <= summary.success_rate).all()
    lim = limits.set_index("law")
    assert lim.at["paper", "speed_at_50pct"] == pytest.approx(2.0 + 0.1 / 0.4 * 2.0)
    assert np.isnan(lim.at["feedforward", "speed_at_50pct"]) and lim.at["feedforward", "rate_at_top"] == 0.9
    assert "timeout:align" in lim.at["paper", "failures_there"]


def test_find_blob_gives_the_major_axis_angle():
    """A 40 x 12 px bar turned by 30 deg (towards the rows, image y down): the angle
    comes back within a degree and the axis ratio near 40 / 12; a disk is round."""
    from p5cli.vision import find_blob

    rows, cols = np.mgrid[0:240, 0:256]
    a = np.radians(30.0)
    u = (cols - 128) * np.cos(a) + (rows - 120) * np.sin(a)
    v = -(cols - 128) * np.sin(a) + (rows - 120) * np.cos(a)
    angle, ratio = find_blob((np.abs(u) <= 20) & (np.abs(v) <= 6), 20).orientation
    assert np.degrees(angle) == pytest.approx(30.0, abs=1.0) and ratio == pytest.approx(40 / 12, rel=0.1)
    angle, ratio = find_blob(np.hypot(cols - 100, rows - 90) < 15, 20).orientation
    assert ratio < 1.05


def test_the_speed_sweep_is_its_own_experiment_with_the_grasps_attempts(tmp_path):
    """`p5 grasp-sweep` runs the grasp's own attempts (each seed derives from the grasp's
    name, so it draws the conditions it always drew) at each speed for both laws, into its
    own folder's contract files; a plain reproduction leaves it out, --with-grasp-sweep
    adds it."""
    import pandas as pd
    from click.testing import CliRunner

    from p5cli.cli import cli
    from p5cli.experiment import Context
    from p5cli.plant import load_spec
    from p5cli.protocols import reproduced
    from p5cli.protocols.grasp import SWEEP
    from p5cli.reproduce import reproduce_steps
    from p5cli.seeding import derive_seed

    spec = load_spec("documented")
    tasks = SWEEP.tasks(Context(spec, 7, SWEEP.default_settings(spec=spec)))
    s = SWEEP.default_settings(spec=spec)
    assert len(tasks) == 2 * 2 * len(s.sweep_speeds) * s.sweep_trials
    t = tasks[-1]
    assert (t.target, t.law, t.speed) == ("circular", "feedforward", s.sweep_speeds[-1])
    assert t.seed == derive_seed(7, "grasp", "sweep", "circular", s.sweep_trials - 1)
    assert SWEEP not in reproduced() and SWEEP in reproduced(("grasp-sweep",))
    assert "grasp-sweep" not in reproduce_steps() and "grasp-sweep" in reproduce_steps(also=("grasp-sweep",))

    settings = tmp_path / "grasp.toml"
    text = (Path(__file__).parents[1] / "p5cli" / "data" / "experiments" / "grasp.toml").read_text()
    settings.write_text(text.replace("sweep_speeds = [1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0, 12.0]",
                                     "sweep_speeds = [1.0, 8.0]"))
    out = tmp_path / "sweep"
    res = CliRunner().invoke(cli, ["grasp-sweep", "--plant", "documented", "--settings", str(settings),
                                   "--trials", "1", "--target", "linear", "--out", str(out)])
    assert res.exit_code == 0, res.output
    summary = pd.read_csv(out / "summary.csv")
    assert list(summary[["target", "law", "speed"]].itertuples(index=False, name=None)) == [
        ("linear", "paper", 1.0), ("linear", "paper", 8.0), ("linear", "feedforward", 1.0),
        ("linear", "feedforward", 8.0)]
    assert (out / "limits.csv").exists() and (out / "sweep.png").exists()
    assert len(pd.read_csv(out / "trials.csv")) == 4
    res = CliRunner().invoke(cli, ["reproduce", "--help"])
    assert "--with-grasp-sweep" in res.output


def test_the_grasp_headline_reads_as_a_rate_and_its_interval():
    import pandas as pd

    from p5cli.protocols.grasp import EXPERIMENT

    row = {"target": "static", "condition": "all", "trials": 5, "successes": 5, "success_rate": 1.0, "ci_low": 0.51,
           "ci_high": 1.0, "mean_time_s": 3.5, "failures": ""}
    (line,) = EXPERIMENT.echo(pd.DataFrame([row, {**row, "condition": "lamp"}]))
    assert line.strip() == "static: 5/5 grasped, 100% (95% interval 51% to 100%), mean time 3.50 s"
