"""The typed plant sections and the documented plant.toml describe one schema."""

import dataclasses
import typing

import pytest

from p5cli.config import SpecError
from p5cli.plant import sections
from p5cli.plant.spec import OPTIONAL_SECTIONS, load_spec, reference_plant


def _fits(value, hint) -> bool:
    """Whether a built value has its field's declared type (tuples element by element)."""
    origin = typing.get_origin(hint)
    if origin is tuple:
        inner = typing.get_args(hint)[0]
        return isinstance(value, tuple) and all(_fits(v, inner) for v in value)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    return isinstance(value, hint)


def test_every_documented_section_has_a_class_with_its_keys():
    documented = {name: keys for name, keys in reference_plant().items() if name != "ranges"}
    assert set(documented) == set(sections.SECTIONS)
    for name, keys in documented.items():
        fields = [f.name for f in dataclasses.fields(sections.SECTIONS[name])]
        assert fields == list(keys), name


@pytest.mark.parametrize("plant", ["documented", "identified"])
def test_each_packaged_plant_builds_values_of_the_declared_types(plant):
    spec = load_spec(plant)
    for name, cls in sections.SECTIONS.items():
        section = getattr(spec, name)
        assert isinstance(section, cls)
        hints = typing.get_type_hints(cls)
        for field in dataclasses.fields(cls):
            value = getattr(section, field.name)
            assert _fits(value, hints[field.name]), (name, field.name, value)


def test_sections_are_frozen_and_unknown_ones_name_the_file():
    spec = load_spec("documented")
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.camera.fps = 60.0
    assert isinstance(spec.geometry.home_xyz_cm, tuple)
    with pytest.raises(SpecError, match=r"no section \[lens\]"):
        spec.lens
    # an optional section a plant leaves out is an error when asked for
    data = spec.as_dict()
    for name in OPTIONAL_SECTIONS:
        data.pop(name, None)
    bare = type(spec)(data, "bare.toml")
    with pytest.raises(SpecError, match=r"bare.toml: no section \[gripper\]"):
        bare.gripper
