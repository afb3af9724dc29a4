"""Fuzzing with hypothesis.  The centre finders, the grasp's blob and SSD tracker, the
calibration fit and the predictors get random and adversarial inputs (empty, full,
striped, checkerboard and noise images; NaN, huge and duplicate values) and must return
a valid answer or raise their documented error, never crash.  Examples come from the
profile conftest.py loads (derandomised and without a deadline unless
HYPOTHESIS_PROFILE=random): no test here times itself; what a frame costs is
benchmarks/bench_frames.py's figure, and that it is bounded is checked by counting work
in test_vision.py."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from p5cli.calibration import CalibrationError, fit_affine
from p5cli.estimation.predictors import PREDICTORS, make_predictor
from p5cli.estimation.thesis import thesis_predict
from p5cli.vision import find_blob
from p5cli.servo.tracker import FeatureTracker, TrackerError, match, select_features
from p5cli.vision import centres
from p5cli.vision.centres import MAX_OBJECTS, METHODS, UnusableFrame

H, W = 240, 256


def _pattern(kind: str, seed: int, period: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:H, 0:W]
    if kind == "empty":
        return np.zeros((H, W), bool)
    if kind == "full":
        return np.ones((H, W), bool)
    if kind == "rows":
        return (r // period) % 2 == 0
    if kind == "cols":
        return (c // period) % 2 == 0
    if kind == "checker":
        return ((r // period) + (c // period)) % 2 == 0
    if kind == "noise":
        return rng.random((H, W)) < rng.uniform(0.01, 0.99)
    if kind == "disk":  # one disk, anywhere, even cut by the border
        cy, cx = rng.uniform(-20, H + 20), rng.uniform(-20, W + 20)
        return (r - cy) ** 2 + (c - cx) ** 2 < rng.uniform(1, 60) ** 2
    if kind == "pixel":
        img = np.zeros((H, W), bool)
        img[rng.integers(H), rng.integers(W)] = True
        return img
    raise AssertionError(kind)


KINDS = st.sampled_from(["empty", "full", "rows", "cols", "checker", "noise", "disk", "pixel"])


@given(kind=KINDS, seed=st.integers(0, 2 ** 16), period=st.integers(1, 40), method=st.sampled_from(METHODS))
def test_centre_finders_return_points_in_the_image_or_nothing(kind, seed, period, method):
    img = _pattern(kind, seed, period)
    try:
        found = centres(img, method=method)
    except UnusableFrame:  # the documented refusal of a frame no centre can be read from
        assert kind not in ("empty", "disk", "pixel")
        return
    assert isinstance(found, list) and len(found) <= MAX_OBJECTS
    for x, y in found:
        assert math.isfinite(x) and math.isfinite(y)
        assert -0.5 <= x <= W - 0.5 and -0.5 <= y <= H - 0.5
    if kind == "empty":
        assert found == []


@given(shape=st.sampled_from([(0, 0), (5,), (3, 4, 2), (1, 1), (2, 300)]), method=st.sampled_from(METHODS))
def test_centre_finders_on_odd_shapes(shape, method):
    img = np.zeros(shape, bool)
    try:
        found = centres(img, method=method)
    except ValueError as exc:
        assert "2-D" in str(exc)
    else:
        assert found == []


@given(kind=KINDS, seed=st.integers(0, 2 ** 16), period=st.integers(1, 40))
def test_grasp_blob_and_tracker_on_adversarial_frames(kind, seed, period):
    binary = _pattern(kind, seed, period)
    blob = find_blob(binary, 20)
    if blob is not None:
        (cx, cy), area, (r0, r1, c0, c1), (angle, ratio) = blob
        assert 0 <= cx < W and 0 <= cy < H and area >= 20 and 0 <= r0 < r1 <= H and 0 <= c0 < c1 <= W
        assert -np.pi / 2 <= angle <= np.pi / 2 and ratio >= 1.0
    grey = np.where(binary, 230, 15).astype(np.uint8)
    pts = select_features(grey, (0, H, 0, W), 6, margin=13)
    assert pts.shape[1] == 2 and len(pts) <= 6
    tr = FeatureTracker(half=3, search=10)
    tr.select(grey, (0, H, 0, W), 6)
    moved = tr.update(np.roll(grey, (2, -3), axis=(0, 1)))
    assert np.all(np.isfinite(moved)) and len(moved) <= len(tr.kept)


@given(p=st.tuples(st.one_of(st.floats(-1e9, 1e9), st.just(float("nan"))),
                  st.one_of(st.floats(-1e9, 1e9), st.just(float("nan")))))
def test_match_refuses_points_it_cannot_use(p):
    img = np.zeros((H, W))
    if not all(math.isfinite(v) for v in p):
        with pytest.raises((TrackerError, ValueError, OverflowError)):
            match(img, img, p, 3, 8)
        return
    try:
        q, res = match(img, img, p, 3, 8)
    except TrackerError:
        return
    assert np.all(np.isfinite(q)) and res >= 0


finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
wild = st.one_of(finite, st.just(float("nan")), st.just(float("inf")), st.just(1e300), st.just(-1e300))


@given(n=st.integers(0, 14), data=st.data())
def test_calibration_fit_answers_or_says_why(n, data):
    cam = np.array(data.draw(st.lists(st.tuples(wild, wild), min_size=n, max_size=n)), dtype=float).reshape(-1, 2)
    l5 = np.array(data.draw(st.lists(st.tuples(wild, wild), min_size=n, max_size=n)), dtype=float).reshape(-1, 2)
    if data.draw(st.booleans()) and n >= 2:  # duplicate points
        cam[1] = cam[0]
    try:
        fit = fit_affine(cam, l5)
    except CalibrationError:
        return
    with np.errstate(all="ignore"):
        assert n >= 3 and np.all(np.isfinite(cam)) and np.all(np.isfinite(l5))
    assert len(fit.map.coefficients) == 6


@given(name=st.sampled_from(PREDICTORS), n=st.integers(0, 10), data=st.data())
def test_predictors_answer_or_raise_value_error(name, n, data):
    times = data.draw(st.lists(st.one_of(st.floats(-5, 0, allow_nan=False), st.just(float("nan"))),
                               min_size=n, max_size=n))
    if data.draw(st.booleans()):
        times = sorted(times)
    if data.draw(st.booleans()) and n >= 2:
        times[1] = times[0]  # duplicate times
    z = np.array(data.draw(st.lists(st.tuples(wild, wild), min_size=n, max_size=n)), dtype=float).reshape(-1, 2)
    horizon = data.draw(st.floats(0, 60))
    try:
        with np.errstate(all="ignore"):
            pred, cov = make_predictor(name, sigma_px=0.9).fit(np.array(times, dtype=float), z).predict(horizon)
    except (ValueError, np.linalg.LinAlgError):
        return
    assert np.shape(pred) == (2,)
    t = np.array(times, dtype=float)
    assert np.all(np.isfinite(t)) and np.all(np.diff(t) > 0)  # only clean times get an answer


@given(obs=arrays(float, (3, 2), elements=wild), dt=st.one_of(st.floats(-1, 1), st.just(float("nan"))),
       horizon=st.floats(-10, 60))
def test_thesis_estimator_answers_or_raises_value_error(obs, dt, horizon):
    try:
        out = thesis_predict(obs, dt, horizon)
    except ValueError:
        return
    assert np.all(np.isfinite(obs)) and dt > 0 and horizon >= 0
    assert np.shape(out) == (2,)
