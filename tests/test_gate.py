"""Gross images: the oracle's flags on measured errors, the predictors' gate on centres
alone, and the bound of an oracle that leaves them out."""

import math

import numpy as np
import pytest

from p5cli.estimation.bounds import look_bound, oracle_bound, prediction_only
from p5cli.estimation.gate import departures, gross_images, MIN_IMAGES, screen
from p5cli.estimation.predictors import make_predictor

SPACING = 17 / 60


def _look(n=8, common=3.0, fast=0.3):
    t = np.arange(n) * SPACING - (n - 1) * SPACING
    S = common ** 2 * np.ones((n, n)) + fast ** 2 * np.eye(n)
    return t, S, np.linalg.cholesky(S)


def test_a_gross_image_is_off_the_line_of_its_look_s_others_and_a_drift_is_not():
    ramp = np.linspace(-3.0, 3.5, 8)  # the arm drifting through the look: 6.5 px, no gross image
    ex = np.array([5.0 + 0.1 * np.sin(np.arange(8)), ramp, -9.0 + ramp / 4, np.r_[0.0, np.nan, np.zeros(6)]])
    ex[2, 5] += 20.0  # a jolt in the third look's sixth image
    ey = np.zeros_like(ex)
    ey[0, 7] = 4.0  # ... and in the first look's last, in y
    g = gross_images(ex, ey, 3.0)
    assert g.sum(axis=1).tolist() == [1, 0, 1, 0]  # a lost image (NaN): no verdict on that look
    assert g[0, 7] and g[2, 5]
    assert departures(ex[1:2]) == pytest.approx(np.zeros((1, 8)), abs=1e-9)


def test_a_look_too_short_for_the_screen_holds_no_gross_image_of_the_oracle_s():
    """A jolt in a 3-image look is counted as a departure, but neither the oracle nor the
    noise the predictors are told leave it out: no screen could find it there."""
    ex = np.array([[0.0, 9.0, 0.0]])
    assert gross_images(ex, np.zeros_like(ex), 3.0).sum() == 1
    assert not gross_images(ex, np.zeros_like(ex), 3.0, MIN_IMAGES).any()
    long = np.zeros((1, MIN_IMAGES))
    long[0, 2] = 9.0
    assert gross_images(long, np.zeros_like(long), 3.0, MIN_IMAGES)[0, 2]


def track(t, kind):
    if kind == "line":
        return np.column_stack([35.0 * t, 2.0 * t])
    a = 1.1 + 0.159 * t
    return np.column_stack([190.0 * np.cos(a), 190.0 * np.sin(a)])


@pytest.mark.parametrize("kind", ["line", "circle"])
def test_the_screen_finds_a_gross_image_and_leaves_a_clean_look_whole(kind):
    """A 15 px jolt in one image of eight is found wherever it falls; clean lines and a
    circle's 2 s arc (which is no parabola) are left whole in at least 97 looks of 100."""
    rng = np.random.default_rng(3)
    t, S, L = _look()
    clean_drops = 0
    for k in range(100):
        z = track(t, kind) + np.column_stack([L @ rng.normal(size=8), L @ rng.normal(size=8)])
        clean_drops += screen(t, z, (S, S), 25.0) is not None
        i = k % 8
        z[i, 0] += 15.0
        assert screen(t, z, (S, S), 25.0) == i
    assert clean_drops <= 3
    assert screen(t[:5], track(t[:5], kind), (S[:5, :5], S[:5, :5]), 25.0) is None  # too short to tell


def test_a_gated_predictor_ignores_the_gross_image_and_is_the_predictor_without_it():
    t, S, _ = _look()
    z = track(t, "line")
    bad = z.copy()
    bad[6, 0] -= 37.0
    for name in ("cv", "ca", "circle", "select", "imm"):
        gated = make_predictor(name, 0.3, noise=(S, S), gate=25.0).fit(t, bad)
        assert gated.dropped == 6
        keep = np.arange(8) != 6
        alone = make_predictor(name, 0.3, noise=(S[np.ix_(keep, keep)],) * 2).fit(t[keep], z[keep])
        assert np.allclose(gated.predict(9.0)[0], alone.predict(9.0)[0])
        assert np.linalg.norm(gated.predict(9.0)[0] - track(np.array([9.0]), "line")[0]) < 3.0  # the imm lags ~2 px
    ungated = make_predictor("cv", 0.3).fit(t, bad).predict(9.0)[0]
    assert np.linalg.norm(ungated - track(np.array([9.0]), "line")[0]) > 20.0


def test_the_oracle_bound_averages_the_sub_looks_it_keeps():
    t, S, _ = _look()
    n = prediction_only(S)
    whole = look_bound("linear-x", t, 9.0, n, n)
    assert oracle_bound("linear-x", t, 9.0, n, n, {(): 32}) == pytest.approx(whole)
    keep = np.arange(8) != 7
    sub = prediction_only(S[np.ix_(keep, keep)])
    last = look_bound("linear-x", t[keep], 9.0, sub, sub)["mse"]
    mixed = oracle_bound("linear-x", t, 9.0, n, n, {(): 30, (7,): 2})
    assert mixed["mse"] == pytest.approx((30 * whole["mse"] + 2 * last) / 32)
    assert last > whole["mse"]  # losing the last image costs: the oracle's bound is not free
    assert math.isfinite(oracle_bound("circular", t, 9.0, n, n, {(): 3, (2,): 1}, 190.0, 0.159)["mse"])
