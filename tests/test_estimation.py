"""The thesis's three-image estimator (pp. 62-66) in both variants, and the catch-up guard."""

import numpy as np
import pytest

from p5cli.estimation import catch_up_hold, thesis_predict


@pytest.mark.parametrize("variant", ["text", "listing"])
def test_constant_velocity_track_is_extrapolated_exactly(variant):
    # 36 px/s, 0.25 s apart: integer steps, so the listing's truncation changes nothing
    obs = np.array([[10.0, -20.0], [19.0, -20.0], [28.0, -20.0]])
    for T in (3.0, 5.0, 9.0):
        assert np.allclose(thesis_predict(obs, 0.25, T, variant), [28.0 + 36.0 * T, -20.0])


def test_text_variant_is_the_equations():
    rng = np.random.default_rng(1)
    for _ in range(20):
        obs = rng.uniform(-200, 200, (3, 2))
        dt, T = 0.25, rng.uniform(1, 9)
        x1, x2, x3 = obs
        v1, v2 = (x2 - x1) / dt, (x3 - x2) / dt
        err = x3 - (2 * x2 - x1)
        # each of the three predictions reduces to x3 + vavg T
        want = x3 + (v1 + v2) / 2 * T + err * T / dt
        assert np.allclose(thesis_predict(obs, dt, T, "text"), want)


def test_listing_truncates_centres_toward_zero():
    a = thesis_predict([[10.9, -5.9], [19.9, -5.9], [28.9, -5.9]], 0.25, 3.0, "listing")
    b = thesis_predict([[10.0, -5.0], [19.0, -5.0], [28.0, -5.0]], 0.25, 3.0, "listing")
    assert np.array_equal(a, b)
    assert np.array_equal(a, np.trunc(a))


def test_listing_agrees_with_text_for_positive_x_error():
    # ERRX3 = +2, ERRY3 = 0: ANG = ATAN(0) = 0, so the correction is (T/dT) ERRX3 in x
    obs = np.array([[0.0, 0.0], [9.0, 0.0], [20.0, 0.0]])
    T = 3.0
    text, listing = thesis_predict(obs, 0.25, T, "text"), thesis_predict(obs, 0.25, T, "listing")
    assert text[0] > 20 + 36 * T  # the correction pushes ahead
    assert abs(listing[0] - text[0]) <= 2 and listing[1] == 0


def test_listing_flips_the_correction_for_negative_x_error():
    # ERRX3 = -2, ERRY3 = 0: E cos(ATAN(0)) = +E, where the text adds (T/dT)(-2)
    obs = np.array([[0.0, 0.0], [9.0, 0.0], [16.0, 0.0]])
    T = 3.0
    text, listing = thesis_predict(obs, 0.25, T, "text"), thesis_predict(obs, 0.25, T, "listing")
    corr_text = text[0] - (16 + (36 + 28) / 2 * T)
    assert corr_text == pytest.approx(-2 * T / 0.25, abs=1e-9)
    assert listing[0] > text[0] + 2 * T / 0.25  # flipped: +24 instead of -24


def test_listing_zero_x_error_adds_magnitude_to_y():
    # ERRX3 = 0, ERRY3 = -3: ANG = pi/2, so y gains +(T/dT) 3 where the text subtracts it
    obs = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, -3.0]])
    T = 1.0
    listing = thesis_predict(obs, 0.25, T, "listing")
    text = thesis_predict(obs, 0.25, T, "text")
    assert text[1] < -3 and listing[1] > 0
    assert listing[0] == 0


@pytest.mark.parametrize("obs, dt, T, needle", [
    (np.zeros((2, 2)), 0.25, 3, "shape"),
    (np.full((3, 2), np.nan), 0.25, 3, "finite"),
    (np.zeros((3, 2)), 0.0, 3, "dt"),
    (np.zeros((3, 2)), 0.25, -1, "horizon"),
])
def test_bad_input_raises(obs, dt, T, needle):
    with pytest.raises(ValueError, match=needle):
        thesis_predict(obs, dt, T)


def test_unknown_variant():
    with pytest.raises(ValueError, match="listing, text"):
        thesis_predict(np.zeros((3, 2)), 0.25, 3, variant="fortran")


def test_catch_up_guard():
    assert not catch_up_hold((10, 10), None)
    assert catch_up_hold((91.9, 1.9), (90.0, 0.0))
    assert not catch_up_hold((92.1, 0.0), (90.0, 0.0))
    assert not catch_up_hold((90.0, -2.5), (90.0, 0.0))


# ------------------------------------------------ the listing as it ran (worked by hand)
from p5cli.estimation.thesis import catch_up, listing_estimate, listing_p  # noqa: E402


def test_listing_integer_division_drops_the_y_correction():
    """PBUF (100,50), (104,50), (110,51), dT 0.25 s, T 3 s.  x: VELX2 = 16, VELX3 = 24,
    EAV(1) = (108 + 108)/2 = 108, ERRX3 = 2, (VELX2 + VELX3)/2 = 20, ESTX14 = ESTX24 = ESTX34
    = 170; y: VELY2 = 0, VELY3 = 4, ERRY3 = 1, ESTY4 = 57.  E = sqrt(24^2 + 12^2) = 26.83 and
    ANG = ATAN(FLOAT(1/2)) = ATAN(0) = 0: x gets all of E, y nothing (the text's equations
    would add 24 and 12).  P = (2*196 - 256, 2*57 - 240)."""
    branch, eav = listing_estimate([(100, 50), (104, 50), (110, 51)], 0.25, 3.0, change_px=2)
    assert (branch, eav) == ("estimate", (196, 57))
    assert listing_p(eav).tolist() == [136.0, -126.0]


def test_listing_negative_xerr_flips_both_corrections():
    """PBUF (100,50), (104,50), (106,53): ERRX3 = 106 - 108 = -2, ESTX4 = 142; ERRY3 = 3,
    ESTY4 = 71.  E = 12 sqrt(13) = 43.27, ANG = ATAN(FLOAT(3/(-2))) = ATAN(-1): x gets
    +30.59 and y -30.59, where the text's equations give -24 and +36."""
    branch, eav = listing_estimate([(100, 50), (104, 50), (106, 53)], 0.25, 3.0, change_px=2)
    assert (branch, eav) == ("estimate", (172, 40))
    text = thesis_predict(np.array([[100, 50], [104, 50], [106, 53]], dtype=float), 0.25, 3.0, "text")
    assert text.tolist() == pytest.approx([142 - 24, 71 + 36])


def test_listing_change_test_sends_a_still_object_to_its_last_centre():
    """DELTAX = DELTAY = 1 (image 3 minus image 1): below the threshold on both axes the
    object is still and the estimate is image 3's centre; one axis moving is enough to
    estimate (the moving rows' inactive axis never changes)."""
    assert listing_estimate([(120, 60), (121, 60), (121, 61)], 0.25, 5.0, change_px=2) == ("still", (121, 61))
    assert listing_estimate([(120, 60), (121, 60), (121, 61)], 0.25, 5.0, change_px=1)[0] == "estimate"
    assert listing_estimate([(120, 60), (124, 60), (129, 60)], 0.25, 5.0, change_px=2)[0] == "estimate"
    with pytest.raises(ValueError, match="INTEGER"):
        listing_estimate([(120.5, 60), (121, 60), (121, 61)], 0.25, 5.0, change_px=2)


def test_catch_up_keeps_prev_inside_the_box_and_moves_it_outside():
    prev = (90.0, 0.0)
    p, new_prev = catch_up((91.5, -1.9), prev)
    assert p.tolist() == [90.0, 0.0] and new_prev.tolist() == [90.0, 0.0]
    p, new_prev = catch_up((92.0, 0.5), prev)  # 2.0 cm in x is not "less than 2.0"
    assert p.tolist() == [92.0, 0.5] and new_prev.tolist() == [92.0, 0.5]
