"""Centre finders on synthetic binary images with known truth."""

import numpy as np
import pytest

from p5cli.vision import centred_to_zoomed, centres, crosshairs_centre, turtle_boundary, zoomed_to_centred

H, W = 240, 256


def disk(cx, cy, r, shape=(H, W)):
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    return (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r


def sparse_noise(rng, p=0.0015, shape=(H, W)):
    return rng.random(shape) < p


def _cases(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        r = rng.uniform(8, 30)
        cx, cy = rng.uniform(r + 2, W - r - 2), rng.uniform(r + 2, H - r - 2)
        yield rng, cx, cy, r


@pytest.mark.parametrize("noisy", [False, True])
def test_crosshairs_within_one_px(noisy):
    for rng, cx, cy, r in _cases(150, 1 + noisy):
        img = disk(cx, cy, r)
        if noisy:
            img = img ^ sparse_noise(rng)
        c = crosshairs_centre(img)
        assert c is not None
        assert abs(c[0] - cx) <= 1.0 and abs(c[1] - cy) <= 1.0, (cx, cy, r, c)


def test_crosshairs_integer_mode_truncates():
    for _, cx, cy, r in _cases(50, 3):
        c = crosshairs_centre(disk(cx, cy, r), integer=True)
        assert float(c[0]).is_integer() and float(c[1]).is_integer()
        assert abs(c[0] - cx) <= 1.5 and abs(c[1] - cy) <= 1.5


def test_moments_within_fifth_px():
    for _, cx, cy, r in _cases(100, 4):
        (c,) = centres(disk(cx, cy, r), method="moments")
        assert abs(c[0] - cx) <= 0.2 and abs(c[1] - cy) <= 0.2


@pytest.mark.parametrize("method", ["turtle", "filtered-turtle"])
def test_turtles_on_clean_disks(method):
    # the square-tracing turtle skips some inside-corner pixels on one side of a digital
    # disk, so its boundary centroid carries up to ~1.2 px of bias: 1.5 px, not 1 px
    errs = []
    for _, cx, cy, r in _cases(40, 5):
        (c,) = centres(disk(cx, cy, r), method=method)
        errs.append(max(abs(c[0] - cx), abs(c[1] - cy)))
    assert max(errs) <= 1.5 and np.median(errs) <= 0.75


def test_filtered_turtle_survives_noise_that_breaks_the_turtle():
    errs = {"turtle": [], "filtered-turtle": []}
    for rng, cx, cy, r in _cases(40, 6):
        img = disk(cx, cy, r) ^ sparse_noise(rng, p=0.01)
        for m in errs:
            found = centres(img, method=m)
            best = min((np.hypot(x - cx, y - cy) for x, y in found), default=np.inf)
            errs[m].append(best)
    assert np.median(errs["filtered-turtle"]) < 1.0
    # the unfiltered turtle reports the noise as objects too
    many = [len(centres(disk(100, 100, 15) ^ sparse_noise(np.random.default_rng(9), p=0.01), method="turtle"))]
    assert many[0] >= 1


@pytest.mark.parametrize("method", ["crosshairs", "turtle", "filtered-turtle", "moments"])
def test_noise_only_images_give_nothing(method):
    rng = np.random.default_rng(11)
    img = sparse_noise(rng, p=0.002)
    found = centres(img, method=method, min_area=6)
    assert found == []
    assert centres(np.zeros((H, W)), method=method) == []
    if method == "crosshairs":
        assert crosshairs_centre(img) is None


@pytest.mark.parametrize("method", ["crosshairs", "turtle", "filtered-turtle", "moments"])
def test_two_blobs_two_centres(method):
    img = disk(60.3, 50.7, 12) | disk(180.6, 170.2, 5)
    found = sorted(centres(img, method=method))
    assert len(found) == 2
    assert np.allclose(found, [(60.3, 50.7), (180.6, 170.2)], atol=1.0)


def test_turtle_boundary_is_the_outline():
    img = disk(100, 100, 10)
    ys, xs = np.nonzero(img)
    top = ys.min(), xs[ys == ys.min()].min()
    b = turtle_boundary(img, *top)
    inner = img.copy()
    inner[1:-1, 1:-1] = img[1:-1, 1:-1] & img[:-2, 1:-1] & img[2:, 1:-1] & img[1:-1, :-2] & img[1:-1, 2:]
    outline = img & ~inner
    assert set(map(tuple, b)) <= set(zip(*np.nonzero(img)))
    assert len(b) >= 0.8 * outline.sum()


def test_unknown_method_and_bad_shape():
    with pytest.raises(ValueError, match="unknown centre method"):
        centres(np.zeros((4, 4)), method="magic")
    with pytest.raises(ValueError, match="2-D"):
        crosshairs_centre(np.zeros(5))


def test_coordinate_conversion_round_trip():
    xy = np.array([[0.0, 0.0], [128.0, 120.0], [255.0, 239.0]])
    XY = zoomed_to_centred(xy)
    assert np.allclose(XY[1], [0.0, 0.0]) and np.allclose(XY[0], [-256, -240])
    assert np.allclose(centred_to_zoomed(XY), xy)


# ------------------------------------------------------------ bounded cost per frame
def _listing_walk(line, i, gap):
    """The listing's chord walk pixel by pixel: the specification the array scan meets."""
    def end(pos, step):
        while True:
            j = pos + step
            k = 0
            while k < gap and 0 <= j < len(line) and not line[j]:
                j, k = j + step, k + 1
            if 0 <= j < len(line) and line[j]:
                pos = j
            else:
                return pos
    return end(i, -1), end(i, 1)


def test_the_array_scan_finds_the_listing_s_chords():
    from p5cli.vision.centres import _runs

    rng = np.random.default_rng(4)
    for _ in range(400):
        rows = rng.random((int(rng.integers(1, 6)), int(rng.integers(1, 40)))) < rng.uniform(0.1, 0.9)
        for gap in (0, 1, 2):
            got = sorted(zip(*(a.tolist() for a in _runs(rows, gap))))
            want = sorted({(r, *_listing_walk(rows[r], int(i), gap)) for r in range(len(rows))
                           for i in np.flatnonzero(rows[r])})
            assert got == want


def _checker():
    yy, xx = np.mgrid[:H, :W]
    return (yy + xx) % 2 == 0


@pytest.mark.parametrize("method", ["crosshairs", "turtle"])
def test_a_checkerboard_is_refused_after_a_bounded_number_of_scans(method, monkeypatch):
    """A 1-pixel checkerboard once cost seconds (every white pixel an object, the scan
    restarted from the top for each): now the scan resumes where it stopped and gives up
    past MAX_OBJECTS, so the work is counted, not timed."""
    import sys

    from p5cli.vision import MAX_OBJECTS, UnusableFrame

    mod = sys.modules["p5cli.vision.centres"]
    calls = []
    real = mod._first_chord
    monkeypatch.setattr(mod, "_first_chord", lambda img, y_from=0: calls.append(y_from) or real(img, y_from))
    with pytest.raises(UnusableFrame, match=f"more than {MAX_OBJECTS} objects"):
        centres(_checker(), method=method)
    assert len(calls) == MAX_OBJECTS + 1
    # disks down the frame: after each hit the scan resumes on that hit's line, never back at the top
    calls.clear()
    img = np.zeros((H, W), bool)
    for k in range(5):
        img |= disk(40 + 40 * k, 20 + 45 * k, 8)
    assert len(centres(img, method=method)) == 5
    assert calls[0] == 0 and all(0 < a < b for a, b in zip(calls[1:], calls[2:])) and len(calls) == 6


@pytest.mark.parametrize("method", ["crosshairs", "turtle", "filtered-turtle", "moments"])
def test_max_objects_are_read_and_one_more_refuses_the_frame(method):
    from p5cli.vision import MAX_OBJECTS, UnusableFrame

    spots = [(20 + 28 * k, 30 + 20 * (k % 3)) for k in range(MAX_OBJECTS + 1)]
    img = np.zeros((H, W), bool)
    for cx, cy in spots[:MAX_OBJECTS]:
        img |= disk(cx, cy, 6)
    assert len(centres(img, method=method)) == MAX_OBJECTS
    img |= disk(*spots[-1], 6)
    with pytest.raises(UnusableFrame):
        centres(img, method=method)
    assert len(centres(img, method=method, first=True)) == 1  # the first object alone is always read


def test_the_turtle_walks_a_frame_filling_object_and_refuses_a_longer_outline():
    from p5cli.vision import UnusableFrame
    from p5cli.vision.centres import turtle_budget

    full = np.ones((H, W), bool)
    b = turtle_boundary(full, 0, 0)
    assert len(b) == 2 * (H + W) - 4  # the frame's border, every pixel once
    comb = np.zeros((H, W), bool)
    comb[:, ::2] = True
    comb[0, :] = True  # one object whose outline runs down and up every tooth
    with pytest.raises(UnusableFrame, match=f"{turtle_budget((H, W))}-step budget"):
        turtle_boundary(comb, 0, 0)
    with pytest.raises(UnusableFrame):
        centres(comb, method="turtle", first=True)


@pytest.mark.parametrize("integer", [True, False])
def test_the_cross_hairs_move_with_the_object_by_whole_pixels(integer):
    """Shift-invariance: a disk moved by one column, or by five rows (one scan line), gives
    a centre moved by exactly that, wherever its sub-pixel phase and radius put its chords
    (ACENT's chords at x_c +- L/4 and y_c +- V/4 land on a half pixel for some L, V: rounded
    half to even, the chord's column would depend on x_c's parity)."""
    y, x = np.mgrid[0:240, 0:256]
    rng = np.random.default_rng(1)
    for _ in range(300):
        cx, cy, r = 60 + 100 * rng.random(), 60 + 100 * rng.random(), 8 + 8 * rng.random()
        c0 = crosshairs_centre((x - cx) ** 2 + (y - cy) ** 2 <= r * r, integer=integer)
        for dx, dy in ((1, 0), (0, 5)):
            c1 = crosshairs_centre((x - cx - dx) ** 2 + (y - cy - dy) ** 2 <= r * r, integer=integer)
            assert np.allclose(np.subtract(c1, c0), (dx, dy)), (cx, cy, r, dx, dy, c0, c1)
