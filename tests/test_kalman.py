"""Table 4.3's general discrete filter: against filterpy, against closed forms, and on
correlated process and measurement noise by Monte Carlo."""

import numpy as np
import pytest

from p5cli.estimation.kalman import GeneralKalman, constant_velocity, prediction_variance


def test_matches_filterpy_on_a_constant_velocity_track():
    from filterpy.kalman import KalmanFilter

    dt, q, r = 0.25, 3.0, 1.5
    Phi, Gamma, Vw, H = constant_velocity(dt, q)
    x0, V0 = np.array([0.0, 10.0]), np.diag([100.0, 100.0])
    ours = GeneralKalman(Phi, H, x0, V0, Gamma=Gamma, Vw=Vw, Vv=[[r * r]])
    ref = KalmanFilter(dim_x=2, dim_z=1)
    ref.F, ref.H, ref.Q, ref.R = Phi, H, Gamma @ Vw @ Gamma.T, np.array([[r * r]])
    ref.x, ref.P = x0.reshape(2, 1).copy(), V0.copy()
    rng = np.random.default_rng(4)
    for k in range(40):
        z = 36.0 * k * dt + rng.normal(0, r)
        ours.predict()
        ours.update([z])
        ref.predict()
        ref.update(np.array([[z]]))
        assert np.allclose(ours.x, ref.x.ravel(), atol=1e-9)
        assert np.allclose(ours.V, ref.P, atol=1e-9)


def test_known_bias_is_removed():
    Phi, Gamma, Vw, H = constant_velocity(0.25)
    kf = GeneralKalman(Phi, H, [0.0, 0.0], np.diag([1e6, 1e6]), Gamma=Gamma, Vw=Vw, Vv=[[1.0]])
    for k in range(10):
        kf.predict()
        kf.update([2.0 * k * 0.25 + 7.0], bias=[7.0])  # every reading 7 high, and the filter is told
    assert kf.x[0] == pytest.approx(2.0 * 9 * 0.25, abs=1e-3) and kf.x[1] == pytest.approx(2.0, abs=1e-3)


def test_three_images_then_pure_prediction_is_the_least_squares_line():
    # diffuse prior, no process noise: after three images the filter is the LS line fit,
    # and V(T) = Phi(T) V Phi(T)^T gives sigma^2/3 + (T + dt)^2 sigma^2 / (2 dt^2)
    dt, sigma = 0.25, 1.3
    Phi, Gamma, Vw, H = constant_velocity(dt)
    kf = GeneralKalman(Phi, H, [0.0, 0.0], np.diag([1e9, 1e9]), Gamma=Gamma, Vw=Vw, Vv=[[sigma ** 2]])
    kf.update([0.0])
    for z in (1.0, 2.0):
        kf.predict()
        kf.update([z])
    for T in (1.0, 3.0, 9.0):
        V = prediction_variance(kf.V, np.array([[1.0, T], [0.0, 1.0]]))
        assert V[0, 0] == pytest.approx(sigma ** 2 / 3 + (T + dt) ** 2 * sigma ** 2 / (2 * dt ** 2), rel=1e-6)


def test_pure_prediction_steps_equal_the_closed_form():
    Phi, Gamma, Vw, H = constant_velocity(0.25)
    V0 = np.array([[2.0, 0.3], [0.3, 0.5]])
    kf = GeneralKalman(Phi, H, [0.0, 1.0], V0, Gamma=Gamma, Vw=Vw)
    for _ in range(12):
        kf.predict()
    assert np.allclose(kf.V, prediction_variance(V0, np.linalg.matrix_power(Phi, 12)))
    assert np.allclose(kf.x, [3.0, 1.0])


def test_cross_covariance_is_used_and_the_variance_is_honest():
    """w(j) and v(j) correlated: the filter's V matches the Monte Carlo error covariance,
    and it beats the same filter told the noises are independent."""
    Phi, Gamma, Vw, H = constant_velocity(0.5, 1.0)
    Vv = np.array([[0.5]])
    Vwv = np.array([[0.5]])  # correlation 0.7
    joint = np.block([[Vw, Vwv], [Vwv.T, Vv]])
    L = np.linalg.cholesky(joint)
    rng = np.random.default_rng(7)
    n_runs, n_steps = 3000, 15
    err_full, err_naive, V_full = [], [], None
    for _ in range(n_runs):
        x = np.array([0.0, 1.0])
        full = GeneralKalman(Phi, H, x, np.eye(2) * 1e-9, Gamma=Gamma, Vw=Vw, Vv=Vv, Vwv=Vwv)
        naive = GeneralKalman(Phi, H, x, np.eye(2) * 1e-9, Gamma=Gamma, Vw=Vw, Vv=Vv)
        for _ in range(n_steps):
            w, v = L @ rng.normal(size=2)
            z = H @ x + v
            for f in (full, naive):
                f.update(z)
            x_next = Phi @ x + Gamma[:, 0] * w
            for f in (full, naive):
                f.predict()
            x = x_next
        err_full.append(x - full.x)
        err_naive.append(x - naive.x)
        V_full = full.V
    C = np.cov(np.array(err_full).T)
    assert np.allclose(C, V_full, rtol=0.12, atol=0.02)
    assert np.trace(np.cov(np.array(err_naive).T)) > 1.05 * np.trace(C)
