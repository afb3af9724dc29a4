"""The names that cross modules: each text form read back to the same value, and a bad
one refused with what is allowed."""

import pytest

from p5cli.names import Address, Statistic, Table42Row


@pytest.mark.parametrize("text, row", [
    ("linear y T=5", Table42Row("linear", "y", 5.0)),
    ("linear x T=3", Table42Row("linear", "x", 3.0)),
    ("circular T=9", Table42Row("circular", None, 9.0)),
    ("circular T=2.5", Table42Row("circular", None, 2.5)),
])
def test_a_table_42_row_reads_back_from_its_text(text, row):
    assert Table42Row.parse(text) == row and str(row) == text
    assert Table42Row.of(row.trial_motion, row.horizon_s) == row


def test_a_table_42_row_knows_its_moving_axes():
    assert Table42Row.parse("linear y T=5").moving_axes == ("y",)
    assert Table42Row.parse("linear y T=5").role("x") == "inactive"
    assert Table42Row.parse("circular T=5").role("x") == "active"
    assert Table42Row.kind("linear-x") == "linear" and Table42Row.kind("circular") == "circular"


@pytest.mark.parametrize("text", ["linear T=5", "circular x T=5", "linear z T=5", "linear y T=", "average",
                                  "linear y T=5 "])
def test_a_malformed_row_is_refused_with_an_example(text):
    with pytest.raises(ValueError, match="e.g. 'linear y T=5'"):
        Table42Row.parse(text)
    assert Table42Row.maybe(text) is None


def test_a_row_is_checked_when_made():
    with pytest.raises(ValueError, match="x or y"):
        Table42Row("linear", None, 5.0)
    with pytest.raises(ValueError, match="T > 0"):
        Table42Row("circular", None, 0.0)


def test_a_statistic_reads_back_and_names_its_row_and_axis():
    text = "intercept-linear | linear y T=5 | mean_err_x"
    st = Statistic.parse(text)
    assert st == Statistic("intercept-linear", "linear y T=5", "mean_err_x") and str(st) == text
    assert st.table42 == Table42Row("linear", "y", 5.0) and st.axis == "x"
    assert str(st.with_quantity("std_x")) == "intercept-linear | linear y T=5 | std_x"
    other = Statistic.parse("static-imaging | average | std_y")
    assert other.table42 is None and other.axis == "y"
    assert Statistic.parse("timing | 1000 runs | robot_move_time").axis is None
    for bad in ("intercept-linear | linear y T=5", "a | | c", "a|b|c|d"):
        with pytest.raises(ValueError, match="experiment \\| row \\| quantity"):
            Statistic.parse(bad)


@pytest.mark.parametrize("text, address, span", [
    ("plant.camera.px_per_cm_full", Address("plant", "camera", "px_per_cm_full"), (0, 4)),
    ("plant.arm.play_deg[2]", Address("plant", "arm", "play_deg", 2, 3), (2, 3)),
    ("plant.arm.play_deg[0:3]", Address("plant", "arm", "play_deg", 0, 3), (0, 3)),
    ("settings.intercept.change_px", Address("settings", "intercept", "change_px"), (0, 4)),
])
def test_a_parameter_address_reads_back(text, address, span):
    assert Address.parse(text) == address and str(address) == text
    assert address.span(4) == span


@pytest.mark.parametrize("text", ["camera.fps", "plant.camera", "settings.intercept", "plant.arm.play_deg[x]"])
def test_a_malformed_address_is_refused(text):
    with pytest.raises(ValueError, match="plant.SECTION.KEY"):
        Address.parse(text)
