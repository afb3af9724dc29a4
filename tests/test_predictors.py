"""Every predictor on synthetic tracks with known truth, the bounds against Monte Carlo,
and the selector picking the right model."""

import math

import numpy as np
import pytest

from p5cli.estimation.bounds import crlb_circular, crlb_linear
from p5cli.estimation.predictors import make_predictor, PREDICTORS, Selector

DT = 0.25


def linear_track(t, v=(36.0, -12.0), p0=(-40.0, 25.0)):
    return np.column_stack([p0[0] + v[0] * t, p0[1] + v[1] * t])


def circle_track(t, r=162.6, w=2 * math.pi * 1.5 / 60, th0=0.4, c=(5.0, -3.0)):
    return np.column_stack([c[0] + r * np.cos(th0 + w * t), c[1] + r * np.sin(th0 + w * t)])


@pytest.mark.parametrize("name", ["thesis-text", "cv", "ca", "circle", "select"])
def test_exact_linear_track_is_predicted_exactly(name):
    n = 3 if name == "thesis-text" else 9
    t = np.arange(n) * DT
    p = make_predictor(name, sigma_px=1.0).fit(t, linear_track(t))
    for T in (3.0, 9.0):
        assert np.allclose(p.predict(t[-1] + T)[0], linear_track(np.array([t[-1] + T]))[0], atol=1e-4), name


@pytest.mark.parametrize("name", ["circle", "select"])
def test_exact_circle_is_predicted_exactly(name):
    """(The selector takes the circle when its curvature stands out of the noise it is told:
    0.05 px here.)"""
    t = np.arange(9) * DT
    p = make_predictor(name, sigma_px=0.05).fit(t, circle_track(t))
    for T in (3.0, 9.0):
        assert np.allclose(p.predict(t[-1] + T)[0], circle_track(np.array([t[-1] + T]))[0], atol=1e-6)


def test_linear_models_miss_the_circle_and_the_circle_fit_does_not():
    rng = np.random.default_rng(2)
    t = np.arange(9) * DT
    z = circle_track(t) + rng.normal(0, 0.9, (len(t), 2))
    truth = circle_track(np.array([t[-1] + 9.0]))[0]
    err = {n: np.linalg.norm(make_predictor(n, 0.9).fit(t, z).predict(t[-1] + 9.0)[0] - truth)
           for n in ("cv", "circle")}
    assert err["circle"] < 0.25 * err["cv"]


def test_noisy_cv_prediction_matches_its_covariance_and_the_bound():
    rng = np.random.default_rng(3)
    t = np.arange(9) * DT
    T, sigma = 3.0, 0.9
    errs, covs = [], []
    for _ in range(2000):
        z = linear_track(t) + rng.normal(0, sigma, (len(t), 2))
        xy, cov = make_predictor("cv", sigma).fit(t, z).predict(t[-1] + T)
        errs.append(xy - linear_track(np.array([t[-1] + T]))[0])
        covs.append(cov)
    rms = math.sqrt(np.mean(np.sum(np.square(errs), axis=1)))
    bound = crlb_linear(t, t[-1] + T, sigma)
    assert rms == pytest.approx(bound, rel=0.06)              # the LS line is efficient
    assert math.sqrt(np.trace(np.mean(covs, axis=0))) == pytest.approx(bound, rel=0.02)


def test_circle_bound_against_monte_carlo():
    rng = np.random.default_rng(4)
    t = np.arange(9) * 0.25
    sigma, T = 0.9, 3.0
    w = 2 * math.pi * 1.5 / 60
    errs = []
    for _ in range(800):
        z = circle_track(t, th0=0.0, c=(0.0, 0.0)) + rng.normal(0, sigma, (len(t), 2))
        xy, _ = make_predictor("circle", sigma).fit(t, z).predict(t[-1] + T)
        errs.append(np.linalg.norm(xy - circle_track(np.array([t[-1] + T]), th0=0.0, c=(0.0, 0.0))[0]))
    rms = math.sqrt(np.mean(np.square(errs)))
    bound = crlb_circular(t, t[-1] + T, sigma, 162.6, w)
    assert bound <= rms * 1.1 and rms < 1.6 * bound          # near the bound, never far below it


def test_bounds_grow_with_horizon_and_shrink_with_looks():
    t3 = np.arange(3) * DT
    t9 = np.arange(9) * DT
    b = [crlb_linear(t3, t3[-1] + T, 1.0) for T in (3, 5, 9)]
    assert b[0] < b[1] < b[2]
    assert crlb_linear(t9, t9[-1] + 9, 1.0) < b[2]
    # three images 0.25 s apart: sigma^2/3 + (T + dT)^2 sigma^2/(2 dT^2) per axis
    T = 9.0
    assert b[2] == pytest.approx(math.sqrt(2 * (1 / 3 + (T + DT) ** 2 / (2 * DT ** 2))), rel=1e-9)


def test_selector_picks_the_right_model():
    rng = np.random.default_rng(5)
    t = np.arange(9) * DT
    picks = [make_predictor("select", 0.9).fit(t, linear_track(t) + rng.normal(0, 0.9, (9, 2))).chosen.name
             for _ in range(50)]
    assert picks.count("cv") >= 40, picks
    t = np.arange(12) * 0.5
    picks = [make_predictor("select", 0.9).fit(t, circle_track(t, w=0.5) + rng.normal(0, 0.9, (12, 2))).chosen.name
             for _ in range(50)]
    assert picks.count("circle") >= 48, picks


@pytest.mark.parametrize("name", PREDICTORS)
def test_bad_tracks_raise_value_errors(name):
    p = make_predictor(name)
    for t, z in ((np.arange(3.0), np.zeros((2, 2))), (np.array([0.0, 0.0, 1.0]), np.zeros((3, 2))),
                 (np.arange(3.0), np.full((3, 2), np.nan))):
        with pytest.raises(ValueError):
            p.fit(t, z)


def test_unknown_predictor():
    with pytest.raises(ValueError, match="choose from"):
        make_predictor("particle")


def _correlated(n, rng, common=3.0, fast=0.3, drift=0.6):
    """A look's errors as the plant makes them (``p5 look-noise``): mostly common to the
    look, a settle's drift, a small fast part; and their second moments."""
    t = np.arange(n) * 17 / 60 - (n - 1) * 17 / 60
    S = common ** 2 * np.ones((n, n)) + fast ** 2 * np.eye(n) + drift ** 2 * np.outer(t, t)
    L = np.linalg.cholesky(S)
    return t, S, lambda: np.column_stack([L @ rng.normal(size=n), L @ rng.normal(size=n)])


def test_the_selector_keeps_lines_under_the_look_s_own_noise_and_finds_circles():
    """Told the look's moments, the likelihood-ratio test at the chi-square's 0.1% point
    keeps the line in about 999 looks of 1000 for Gaussian noise (the residual rule it
    replaced took a circle whenever the fit's residuals fell by a fifth) and still finds
    the circle."""
    rng = np.random.default_rng(11)
    t, S, noise = _correlated(8, rng)
    told = [make_predictor("select", 0.3, noise=(S, S), select=10.8).fit(t, linear_track(t) + noise())
            .chosen.name for _ in range(300)]
    assert told.count("cv") >= 297
    circles = [make_predictor("select", 0.3, noise=(S, S), select=10.8)
               .fit(t, circle_track(t, r=190.0, w=0.159) + noise()).chosen.name for _ in range(100)]
    assert circles.count("circle") >= 95


def test_the_imm_follows_a_line_and_a_circle_without_being_told_which():
    rng = np.random.default_rng(12)
    t, S, noise = _correlated(8, rng)
    imm = dict(accel_std=0.5, manoeuvre_std=5.0, turn_std=0.01, switch=0.01, start_cv=0.8, start_turn=0.1,
               turn_prior_std=0.15)

    def rms(name, track, T=3.0):
        truth = track(np.array([T]))[0]
        e = [make_predictor(name, 0.3, noise=(S, S), imm=imm).fit(t, track(t) + noise()).predict(T)[0] - truth
             for _ in range(60)]
        return math.sqrt(np.mean(np.sum(np.square(e), axis=1)))

    def circle(tt):
        return circle_track(tt, r=190.0, w=0.159)

    assert rms("imm", linear_track) < 1.5 * rms("cv", linear_track)
    assert rms("imm", circle) < 0.5 * rms("cv", circle)
    p = make_predictor("imm", 0.3, noise=(S, S), imm=imm).fit(t, circle(t) + noise())
    assert p.mu[2] > 0.9  # the turn's probability after a circle's look (cv, manoeuvre, turn)
    q = make_predictor("imm", 0.3, noise=(S, S), imm=imm).fit(t, linear_track(t) + noise())
    assert q.mu[0] > q.mu[2]  # and the line's after a line's


def test_a_bend_in_a_line_s_look_goes_to_the_manoeuvre_not_the_turn():
    """A line's look (35 px/s along x) with the errors, less their mean, of one moving look of
    a look-noise run that held a hold correction: its y errors bend by 2 px and its last x
    error jumps.  The manoeuvre model takes it, so the 9 s prediction misses by less than
    half as much as an IMM whose third model is no manoeuvre (the line and the turn alone,
    which reads the bend as a turn)."""
    t = np.arange(8) * (17 / 60) - 7 * (17 / 60)
    S = 20.0 * np.ones((8, 8)) + 0.1 * np.eye(8)
    e = np.column_stack([[0.03, -0.29, -0.32, -0.06, -0.51, -0.66, -0.5, 2.3],
                         [0.79, 0.52, 0.32, -0.79, -1.12, -1.33, 0.6, 1.02]])
    z = np.column_stack([35.0 * t, 0 * t]) + e
    truth = np.array([35.0 * 9, 0.0])
    imm = dict(accel_std=0.5, manoeuvre_std=10.0, turn_std=0.01, switch=0.01, start_cv=0.88, start_turn=0.02,
               turn_prior_std=0.1)
    three = make_predictor("imm", 0.3, noise=(S, S), imm=imm).fit(t, z)
    two = make_predictor("imm", 0.3, noise=(S, S), imm=dict(imm, manoeuvre_std=0.5)).fit(t, z)
    miss3, miss2 = (float(np.hypot(*(p.predict(9.0)[0] - truth))) for p in (three, two))
    assert three.mu[2] < 0.5 and miss3 < 0.5 * miss2, (three.mu, miss3, miss2)


def test_the_selector_refuses_a_circle_that_does_not_explain_the_look_either():
    """A held motor's correction during a line's look (the camera's ramp of 6 px and its
    step back) is bent, so a circle beats the line's chi-square by far more than the
    threshold; but the circle fits it far beyond the look's noise too, and the selector
    keeps the line.  Without the misfit test it would take the circle."""
    rng = np.random.default_rng(3)
    t, S, noise = _correlated(8, rng)
    saw = np.zeros((8, 2))
    saw[:, 1] = [0.0, 1.2, 2.4, 3.6, 4.8, 6.0, 0.0, 0.0]
    for _ in range(20):
        z = linear_track(t, v=(34.7, 0.0)) + saw + noise()
        kept = make_predictor("select", 0.3, noise=(S, S), select=25.0).fit(t, z)
        assert kept.ratio > 25.0 and kept.circle_chi2 > kept.misfit_limit == pytest.approx(50.21, abs=0.01)
        assert kept.chosen.name == "cv" and kept.choice == "line (circle misfit)"
        assert Selector(0.3, (S, S), 25.0, misfit_level=1e9).fit(t, z).choice == "circle"
    gated = make_predictor("select", 0.3, noise=(S, S), select=25.0, gate=25.0)
    assert gated.fit(t, circle_track(t, r=190.0, w=0.159) + noise()).choice == "circle"  # the gate passes it on
    assert make_predictor("cv", 0.3).fit(t, linear_track(t)).choice is None
