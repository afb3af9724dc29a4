"""Kinematics against independent references (thesis Table 3.1, p. 51-57)."""

import math

import numpy as np
import pytest

from p5cli.kinematics import (
    JOINT_LIMITS_RAD, UnreachableError, dh_matrix, dh_table, fk, fk_chain, home_joints, ik,
    working_joints, working_pose,
)

RNG = np.random.default_rng(1985)


def _dh_product(q, d5=0.0):
    T = np.eye(4)
    for th, (al, a, d) in zip(q, dh_table(d5)):
        # Rot(z, th) Trans(z, d) Trans(x, a) Rot(x, al), composed from elementary matrices
        Rz = np.eye(4); Rz[:2, :2] = [[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]]
        Tz = np.eye(4); Tz[2, 3] = d
        Tx = np.eye(4); Tx[0, 3] = a
        Rx = np.eye(4); Rx[1:3, 1:3] = [[math.cos(al), -math.sin(al)], [math.sin(al), math.cos(al)]]
        T = T @ Rz @ Tz @ Tx @ Rx
    return T


def _random_q(n):
    lo, hi = JOINT_LIMITS_RAD[:, 0], JOINT_LIMITS_RAD[:, 1]
    return lo + (hi - lo) * RNG.random((n, 5))


@pytest.mark.parametrize("d5", [0.0, 7.5])
def test_fk_equals_dh_product_and_printed_formula(d5):
    for q in _random_q(200):
        printed = fk(q, d5)
        assert np.allclose(printed, _dh_product(q, d5), atol=1e-10)
        assert np.allclose(printed, fk_chain(q, d5)[-1], atol=1e-10)


def test_dh_matrix_is_rigid():
    A = dh_matrix(0.3, math.pi / 2, 60.0, 65.0)
    R = A[:3, :3]
    assert np.allclose(R @ R.T, np.eye(3)) and math.isclose(np.linalg.det(R), 1.0)


def test_home_matches_thesis_solution():
    # Table 3.1: elbow-up home solution (0, 57.3, -101.3, 43.9, 0) deg
    phome = (90.0, 0.0, 60.0)  # the listing's PHOME
    assert np.allclose(np.degrees(home_joints(phome)), [0, 57.3, -101.3, 43.9, 0], atol=0.05)
    assert np.allclose(fk(home_joints(phome))[:3, 3], [90, 0, 60], atol=1e-9)


@pytest.mark.parametrize("elbow", ["up", "down"])
def test_ik_round_trip_over_workspace(elbow):
    n = 0
    for x in np.linspace(35, 150, 12):
        for y in np.linspace(-80, 80, 9):
            for z in (30.0, 60.0, 90.0):
                # the working pose and a tilted approach in the arm's vertical plane
                # (a five-joint arm cannot take an arbitrary orientation)
                tilt = fk([math.atan2(y, x), 0.0, 0.0, RNG.uniform(-1.0, 1.0), RNG.uniform(-2, 2)])
                T = tilt.copy()
                T[:3, 3] = (x, y, z)
                for target in (working_pose(x, y, z), T):
                    try:
                        q = ik(target, elbow=elbow)
                    except UnreachableError:
                        continue
                    assert np.allclose(fk(q), target, atol=1e-9), (x, y, z, elbow)
                    s3 = math.sin(q[2])
                    assert (s3 <= 1e-12) if elbow == "up" else (s3 >= -1e-12)
                    n += 1
    assert n > 300  # most of the grid is reachable


def test_ik_recovers_joint_angles_of_forward_reach():
    for q in _random_q(500):
        T = fk(q)
        if math.cos(q[0]) * T[0, 3] + math.sin(q[0]) * T[1, 3] <= 1.0:
            continue  # wrist behind the waist axis: th1 + pi branch
        elbow = "up" if math.sin(q[2]) < 0 else "down"
        q_back = ik(T, elbow=elbow, check_limits=False)
        assert np.allclose(fk(q_back), T, atol=1e-9)


@pytest.mark.parametrize("xyz", [(200, 0, 60), (0, 0, 300), (150, 100, 60), (0, 0, 65)])
def test_far_or_near_poses_raise_unreachable(xyz):
    with pytest.raises(UnreachableError, match="reach"):
        working_joints(*xyz)


def test_unreachable_is_value_error_and_names_distance():
    with pytest.raises(ValueError) as exc:
        working_joints(250, 0)
    assert "cm" in str(exc.value) and "140" in str(exc.value)


def test_working_pose_keeps_camera_axes_fixed():
    for x, y in [(90, 0), (60, 40), (120, -50)]:
        q = working_joints(x, y)
        T = fk(q)
        assert np.allclose(T[:3, :3], working_pose(x, y)[:3, :3], atol=1e-12)
        assert math.isclose(q[4], q[0], abs_tol=1e-12)  # th5 = th1
        assert math.isclose(q[1] + q[2] + q[3], 0.0, abs_tol=1e-12)  # th234 = 0


def test_ik_rejects_bad_arguments():
    with pytest.raises(ValueError):
        ik(np.eye(4), elbow="sideways")
    with pytest.raises(ValueError):
        ik(np.full((4, 4), np.nan))


def test_jacobian_matches_finite_differences_and_gives_camera_twists():
    """The link-5 Jacobian against finite differences of fk at random poses; at a working
    pose joint_rates makes a pure translation (and a turn about the vertical) exactly."""
    from p5cli.kinematics import fk, jacobian, joint_rates, working_joints

    rng = np.random.default_rng(2)
    h = 1e-6
    for _ in range(10):
        q = working_joints(rng.uniform(70, 110), rng.uniform(-20, 20), rng.uniform(20, 60)) + rng.normal(0, 0.05, 5)
        J = jacobian(q)
        T0 = fk(q)
        for i in range(5):
            dq = np.zeros(5)
            dq[i] = h
            T1 = fk(q + dq)
            assert np.allclose(J[:3, i], (T1[:3, 3] - T0[:3, 3]) / h, atol=1e-3)
            R = T1[:3, :3] @ T0[:3, :3].T
            w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2 * h)
            assert np.allclose(J[3:, i], w, atol=1e-5)
    q = working_joints(95.0, 5.0, 40.0)
    for v, w in [([2.0, -1.0, 3.0], [0.0, 0.0, 0.0]), ([0.0, 0.0, 0.0], [0.0, 0.0, 0.2])]:
        assert np.allclose(jacobian(q) @ joint_rates(q, v, w), np.concatenate([v, w]), atol=1e-9)
