"""The links' bearing friction (p5cli.plant.bearing): it stops a link's coast inside its
gear's backlash after a move, and a move still completes against it."""

import numpy as np
import pytest

from p5cli.kinematics import home_joints, working_joints
from p5cli.plant import Plant
from p5cli.plant.bearing import bearing_torques_Nm

QUIET = {"disturbance": {"tach_bias_std_rad_s": 0.0, "mount_drift_std_rad": 0.0,
                         "vibration_accel_std_rad_s2": 0.0, "hold_wander_std_rad": 0.0}}


def _coast_mrad(spec, seed: int) -> float:
    """How far the waist's link (joint 1) moves over the 1-1.5 s after a move home (mrad),
    with every held-pose disturbance off: what the link does in its backlash alone."""
    with Plant(seed=seed, spec=spec) as p:
        p.laser_on = False
        rng = np.random.default_rng(seed)
        p.move_to(working_joints(80.0 + rng.uniform(-8, 8), rng.uniform(-8, 8)))
        p.step(0.5)
        assert p.move_to(home_joints(spec.geometry.home_xyz_cm)).settled
        p.step(1.0)
        q0 = p.joints()[0]
        p.step(0.5)
        return abs(p.joints()[0] - q0) * 1e3


def test_the_torque_is_the_fraction_of_each_joint_s_limit(spec):
    frac = spec.arm.bearing_friction_frac
    assert 0.0 < frac <= 0.05
    assert np.allclose(bearing_torques_Nm(spec), frac * np.asarray(spec.controller.torque_limit_Nm))


def test_friction_stops_the_waist_coasting_in_its_backlash(spec):
    free = spec.with_overrides({**QUIET, "arm": {"bearing_friction_frac": 0.0}})
    held = spec.with_overrides(QUIET)
    seeds = range(6)
    coast_free = [_coast_mrad(free, s) for s in seeds]
    coast_held = [_coast_mrad(held, s) for s in seeds]
    assert max(coast_free) > 0.1  # without friction the unloaded waist coasts through its dead band
    assert max(coast_held) < 0.01  # with it the link stays where it stopped


@pytest.mark.parametrize("frac", [0.0, 0.05])
def test_a_long_move_completes_at_either_end_of_the_range(spec, frac):
    with Plant(seed=3, spec=spec.with_overrides({"arm": {"bearing_friction_frac": frac}})) as p:
        res = p.move_to(working_joints(120.0, -30.0))
        assert res.settled and res.duration_s < spec.controller.move_timeout_s
        assert np.allclose(p.link5_pose()[:2, 3], [120.0, -30.0], atol=0.5)
