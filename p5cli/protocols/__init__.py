"""One module per experiment: a trial as a pure function of its task (plant parameters,
seed, settings) -> record(s); the experiment's settings live in ``experiments/NAME.toml``."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..plant.spec import read_toml

EXPERIMENTS_DIR = Path(__file__).resolve().parents[2] / "experiments"


def load_protocol(name: str, path: str | Path | None = None) -> dict[str, Any]:
    """Settings of experiment ``name`` (``experiments/NAME.toml`` unless ``path``)."""
    path = Path(path) if path is not None else EXPERIMENTS_DIR / f"{name}.toml"
    return read_toml(path, "experiment")
