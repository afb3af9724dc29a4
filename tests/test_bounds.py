"""The bound under a look's measured noise: generalised least squares and universal kriging
against Monte Carlo, the white-noise special case, the families' biases, and the circle's
identifiability."""

import math

import numpy as np
import pytest

from p5cli.estimation.bounds import (crlb_linear, family_error, look_bound, prediction_only, rate_identified)
from p5cli.estimation.gls import (fast_variance, gls_fit, gls_variance, kriging_mse, kriging_weights, polynomial,
                                  rms_interval)

SPACING = 17 / 60  # the field-synced image spacing of a 0.25 s wait, s


def look_times(n: int) -> np.ndarray:
    return np.arange(n) * SPACING - (n - 1) * SPACING


def look_noise(n: int, common: float = 3.0, fast: float = 0.3, drift: float = 0.0) -> np.ndarray:
    """Second moments of a look's errors: a part common to the look, a white part and a
    settle's drift (a ramp whose slope varies look to look), px^2."""
    t = look_times(n)
    return common ** 2 * np.ones((n, n)) + fast ** 2 * np.eye(n) + drift ** 2 * np.outer(t, t)


def test_white_noise_is_the_old_cramer_rao_bound():
    t = look_times(3)
    S = np.eye(3)
    assert 2 * gls_variance(polynomial(t, 1), S, polynomial([9.0], 1)[0]) == pytest.approx(crlb_linear(t, 9.0, 1.0) ** 2)
    assert family_error("cv", "linear-x", t, 9.0, prediction_only(S), prediction_only(S))[0] == pytest.approx(
        crlb_linear(t, 9.0, 1.0) ** 2, rel=1e-5)


def test_a_common_part_moves_the_prediction_by_itself_and_no_more():
    """Noise common to a look shifts a line's intercept, not its slope: the prediction's
    variance is the common variance plus the white part's, whatever T."""
    t, n = look_times(8), 8
    for T in (3.0, 9.0):
        both = gls_variance(polynomial(t, 1), look_noise(n, 3.0, 0.3), polynomial([T], 1)[0])
        white = gls_variance(polynomial(t, 1), 0.3 ** 2 * np.eye(n), polynomial([T], 1)[0])
        assert both == pytest.approx(9.0 + white, rel=1e-4)


def test_kriging_is_the_smallest_unbiased_mean_square_and_monte_carlo_agrees():
    """For e, e_f jointly Gaussian with known moments, the kriging weights give the smallest
    E (e_f - a'e)^2 over unbiased weights (a random unbiased perturbation only adds), and
    their empirical mean square matches the formula."""
    rng = np.random.default_rng(4)
    n, T = 5, 5.0
    t = look_times(n)
    S = look_noise(n, 2.0, 0.4, 0.5)
    k = 0.8 * 2.0 * 2.0 * np.ones(n)  # the final error shares most of the common part
    sff = 2.5 ** 2
    X, g = polynomial(t, 1), polynomial([T], 1)[0]
    a = kriging_weights(X, S, k, g)[:, 0]
    best = kriging_mse(X, S, k, sff, g)
    assert X.T @ a == pytest.approx(g)
    null = np.linalg.svd(X.T)[2][2:]  # directions that keep X'a = g
    for _ in range(20):
        b = a + null.T @ rng.normal(0, 0.3, n - 2)
        assert sff - 2 * b @ k + b @ S @ b > best
    C = np.block([[S, k[:, None]], [k[None, :], np.array([[sff]])]])
    draws = rng.multivariate_normal(np.zeros(n + 1), C, 40000)
    emp = np.mean((draws[:, -1] - draws[:, :-1] @ a) ** 2)
    assert emp == pytest.approx(best, rel=0.03)
    # the prediction alone (k = 0, s_ff = 0) is the generalised least-squares variance
    assert kriging_mse(X, S, np.zeros(n), 0.0, g) == pytest.approx(gls_variance(X, S, g), rel=1e-6)


def test_a_line_on_a_circle_pays_its_bias_and_the_circle_does_not():
    t = look_times(8)
    S = prediction_only(look_noise(8))
    mse_cv, bias_cv = family_error("cv", "circular", t, 9.0, S, S, 190.0, 0.159)
    mse_circle, bias_circle = family_error("circle", "circular", t, 9.0, S, S, 190.0, 0.159)
    assert bias_circle == 0 and bias_cv > 100 ** 2 and mse_cv > mse_circle
    b = look_bound("circular", t, 9.0, S, S, 190.0, 0.159)
    assert b["family"] == "circle" and b["mse"] == pytest.approx(mse_circle)
    # on a line the circle's extra parameter (the curvature) only adds variance
    assert look_bound("linear-x", t, 9.0, S, S, 190.0, 0.159)["family"] == "cv"
    assert family_error("circle", "linear-x", t, 9.0, S, S)[0] > family_error("cv", "linear-x", t, 9.0, S, S)[0]


def test_three_images_do_not_identify_a_circle_eight_do():
    for n, identified in ((3, False), (8, True)):
        S = look_noise(n)
        assert rate_identified(look_times(n), S, S, 190.0, 0.159) is identified


def test_the_fast_part_is_what_consecutive_differences_see():
    S = look_noise(8, common=4.0, fast=0.3)
    assert fast_variance(S) == pytest.approx(0.09, rel=1e-9)


def test_gls_fit_recovers_a_line_under_correlated_noise():
    rng = np.random.default_rng(7)
    t = look_times(8)
    S = look_noise(8, 3.0, 0.3, 0.5)
    L = np.linalg.cholesky(S)
    slopes = [gls_fit(polynomial(t, 1), 30.0 * t + L @ rng.normal(size=8), S)[0][1] for _ in range(400)]
    sd = math.sqrt(gls_variance(polynomial(t, 1), S, [0.0, 1.0]))
    assert abs(np.mean(slopes) - 30.0) < 4 * sd / 20 and np.std(slopes) == pytest.approx(sd, rel=0.15)


def test_an_rms_interval_covers_its_true_value_95_percent_of_the_time():
    rng = np.random.default_rng(8)
    hits = 0
    for _ in range(2000):
        rms = math.sqrt(np.mean(rng.normal(0, 2.0, 32) ** 2))
        lo, hi = rms_interval(rms, 32)
        hits += lo <= 2.0 <= hi
    assert 0.93 < hits / 2000 < 0.97
