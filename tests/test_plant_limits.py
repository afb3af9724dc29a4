"""Every plant number has a physical limit, and a value outside it is refused in one line,
before any trial, for a plant file and an override alike (zero, negative, huge and NaN
tried on every numeric key)."""

from __future__ import annotations

import math
import re

import pytest
from click.testing import CliRunner

from p5cli.cli import cli
from p5cli.plant import Plant, Static
from p5cli.plant.limits import LIMITS
from p5cli.plant.spec import DOCUMENTED_PLANT_TOML, SpecError, load_spec, reference_plant


def _numeric_keys() -> list[str]:
    out = []
    for sec, keys in reference_plant().items():
        if sec == "ranges" or not isinstance(keys, dict):
            continue
        for key, v in keys.items():
            flat = v if isinstance(v, list) else [v]
            flat = [x for item in flat for x in (item if isinstance(item, list) else [item])]
            if flat and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in flat):
                out.append(f"{sec}.{key}")
    return out


NUMERIC = _numeric_keys()


def test_every_numeric_plant_key_has_a_limit_and_every_limit_a_key():
    assert set(NUMERIC) == set(LIMITS)


def test_both_packaged_plants_lie_inside_their_limits():
    for name in ("documented", "identified"):
        load_spec(name)  # raises if a value is outside


def _filled(value, like):
    """``like`` (a number or nested lists) with every number replaced by ``value``."""
    if isinstance(like, list):
        return [_filled(value, x) for x in like]
    return int(value) if isinstance(like, int) and math.isfinite(value) and value == int(value) else value


@pytest.mark.parametrize("bad", [0.0, -1.0, 1e12, math.nan], ids=["zero", "negative", "huge", "nan"])
@pytest.mark.parametrize("name", NUMERIC)
def test_a_value_outside_its_limit_is_refused_in_one_line(name, bad):
    sec, key = name.split(".")
    spec = load_spec("documented")
    value = _filled(bad, reference_plant()[sec][key])
    inside = LIMITS[name].allows(bad) and math.isfinite(bad)
    try:
        spec.with_overrides({sec: {key: value}})
    except SpecError as exc:
        msg = str(exc)
        assert "\n" not in msg and key in msg, msg
        if not inside:  # refused for the right reason: the limit, or the kind (NaN is not a finite number)
            assert "is not" in msg or "finite" in msg or "must" in msg, msg
        return
    assert inside, f"{name} = {bad!r} accepted though outside {LIMITS[name].describe()}"


#: Values at their limits (and inside any admissible range [ranges] gives) that are not the
#: documented ones: the plant builds and snaps with each (a limit is not tighter than what
#: the simulation handles).
EDGES = [("play", "backlash_rad", [0.0] * 5), ("disturbance", "tach_bias_std_rad_s", 0.0),
         ("camera", "impulse_prob", 0.0), ("camera", "threshold_grey", 0),
         ("camera", "threshold_grey", 254), ("arm", "joint_damping_Nms", [0.0] * 5),
         ("mount", "drop_cm", 0.0),
         ("physics", "gravity_m_s2", 0.0), ("camera", "readout_frames", 0), ("camera", "light_diffuse", 0.0)]


@pytest.mark.parametrize("sec,key,value", EDGES, ids=[f"{s}.{k}={v}" for s, k, v in EDGES])
def test_a_value_at_the_edge_of_its_limit_runs(sec, key, value):
    spec = load_spec("documented").with_overrides({sec: {key: value}})
    with Plant(spec=spec, seed=0) as plant:
        plant.place_object(Static(92.0, 3.0))
        plant.step(0.05)
        frame = plant.snap()
    assert frame.grey.shape == (240, 256)


@pytest.mark.parametrize("line,value", [("fps", "0"), ("fps", "-30.0"), ("fps", "nan"), ("threshold_grey", "999"),
                                         ("link_mass_kg", "[40.0, -25.0, 15.0, 4.0, 2.0]"),
                                         ("radius_cm", "-1.25"), ("fps", "31.0")])
def test_a_bad_plant_file_stops_the_command_before_it_writes(tmp_path, line, value):
    text = DOCUMENTED_PLANT_TOML.read_text()
    bad, n = re.subn(rf"(?m)^{line} = [^#\n]+", f"{line} = {value} ", text, count=1)
    assert n == 1
    plant = tmp_path / "bad.toml"
    plant.write_text(bad)
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["calibrate", "--plant", str(plant), "--out", str(out)])
    assert res.exit_code in (1, 2), res.output
    lines = [s for s in res.output.splitlines() if s.strip()]
    assert len(lines) == 1 and "Traceback" not in res.output and line in lines[0], res.output
    assert not out.exists()
