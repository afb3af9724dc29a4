"""Grasping parts: the SSD tracker and its selection measure, the depth estimator's known
approach, the gripper closing on contact, and one grasp end to end on the plant."""

import math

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
    assert r["status"] == "ok", r["status"]
    phases = [row["phase"] for row in r["trace"]]
    assert list(dict.fromkeys(phases)) == ["align", "coarse reach", "fine features", "fine reach", "grasp"]
    assert r["phase_reached"] == "withdraw" and 2.0 < r["time_s"] < 8.0
    # the on-line depth ends within 1 cm of the truth, the approach ends near Z_goal
    last = [row for row in r["trace"] if row["phase"] == "fine reach"][-1]
    assert abs(last["z_est_cm"] - last["z_true_cm"]) < 1.0
    z_goal = spec.gripper.finger_length_cm - spec.mount.drop_cm - proto.grip_depth_cm
    assert abs(last["z_true_cm"] - z_goal) < 1.5
    # ||I - J M||_2 logged every frame that ran the law (the fine-features row marks a selection)
    stab = [row["stability"] for row in r["trace"] if row["phase"] != "fine features"]
    assert all(math.isfinite(v) and v <= 1.0 + 1e-9 for v in stab)
