"""One module per experiment: a trial as a pure function of its task (plant parameters,
seed, settings) -> record(s); the experiment's settings live in ``experiments/NAME.toml``."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from ..plant.spec import SpecError

EXPERIMENTS_DIR = Path(__file__).resolve().parents[2] / "experiments"


def load_protocol(name: str, path: str | Path | None = None) -> dict[str, Any]:
    """Settings of experiment ``name`` (``experiments/NAME.toml`` unless ``path``)."""
    path = Path(path) if path is not None else EXPERIMENTS_DIR / f"{name}.toml"
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise SpecError(f"experiment file {path} not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise SpecError(f"experiment file {path} is not valid TOML: {exc}") from None


def setting(protocol: dict[str, Any], key: str, name: str):
    """``protocol[key]``, or a SpecError naming the experiment and the key."""
    try:
        return protocol[key]
    except KeyError:
        raise SpecError(f"experiments/{name}.toml has no key {key!r}") from None
