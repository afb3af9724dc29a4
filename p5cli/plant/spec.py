"""The plant's chosen parameters, loaded from ``experiments/plant.toml``.

Every number the thesis leaves open lives in that one file with its reason; this module
only reads it.  Sections and keys are reached as attributes (``spec.camera.fps``); a
missing key is an error that names the file and the key.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

#: The project's plant file (an editable install finds it beside the package).
DEFAULT_PLANT_TOML = Path(__file__).resolve().parents[2] / "experiments" / "plant.toml"

_REQUIRED_SECTIONS = (
    "physics", "geometry", "arm", "controller", "disturbance", "mount", "camera",
    "laser", "object", "table", "targets",
)


class SpecError(ValueError):
    """A plant file that is missing, unreadable or lacks a needed key."""


class Section:
    """Read-only attribute view of one TOML table."""

    def __init__(self, name: str, data: dict[str, Any], source: str):
        self._name, self._data, self._source = name, data, source

    def __getattr__(self, key: str) -> Any:
        if key.startswith("_"):
            raise AttributeError(key)
        try:
            value = self._data[key]
        except KeyError:
            raise SpecError(f"{self._source}: [{self._name}] has no key {key!r}") from None
        return Section(f"{self._name}.{key}", value, self._source) if isinstance(value, dict) else value

    def get(self, key: str, default: Any = None) -> Any:
        return self._data.get(key, default)


class PlantSpec:
    """All plant parameters (see ``experiments/plant.toml`` for each value's reason)."""

    def __init__(self, data: dict[str, Any], source: str = "<dict>"):
        missing = [s for s in _REQUIRED_SECTIONS if s not in data]
        if missing:
            raise SpecError(f"{source}: missing section(s) {', '.join('[' + m + ']' for m in missing)}")
        self._data = data
        self.source = source

    def __getattr__(self, key: str) -> Section:
        if key.startswith("_"):
            raise AttributeError(key)
        try:
            return Section(key, self._data[key], self.source)
        except KeyError:
            raise SpecError(f"{self.source}: no section [{key}]") from None

    def as_dict(self) -> dict[str, Any]:
        """A deep copy of the raw values, for manifests."""
        return copy.deepcopy(self._data)

    def with_overrides(self, overrides: dict[str, dict[str, Any]]) -> "PlantSpec":
        """A copy with some keys replaced, e.g. ``{"camera": {"impulse_prob": 0}}``."""
        data = self.as_dict()
        for section, values in overrides.items():
            if section not in data:
                raise SpecError(f"{self.source}: no section [{section}] to override")
            for key, value in values.items():
                if key not in data[section]:
                    raise SpecError(f"{self.source}: [{section}] has no key {key!r} to override")
                data[section][key] = value
        return PlantSpec(data, self.source + " (overridden)")


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """A TOML file as a dict; SpecError "``what`` file PATH not found / is not valid TOML"."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise SpecError(f"{what} file {path} not found") from None
    except IsADirectoryError:
        raise SpecError(f"{what} file {path} is a folder") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"{what} file {path} is not valid TOML: {exc}") from None


def load_spec(path: str | Path | None = None) -> PlantSpec:
    """Read a plant file (default: the project's ``experiments/plant.toml``)."""
    path = Path(path) if path is not None else DEFAULT_PLANT_TOML
    return PlantSpec(read_toml(path, "plant"), str(path))
