"""Reading the project's configuration: the package's data files and TOML, and the one
check of an admissible range.  The lowest layer: plant files (``p5cli.plant.spec``) and
settings files (``p5cli.settings``) both read through it, and it imports nothing of p5.
"""

from __future__ import annotations

import tomllib
from importlib import resources
from pathlib import Path
from typing import Any

#: The package's data folder (the thesis's numbers, the plants, the settings files).
DATA = Path(str(resources.files("p5cli.data")))


class SpecError(ValueError):
    """A plant file that is missing, unreadable or lacks a needed key."""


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


def check_range(what: str, value: Any, rng: Any, where: str, error: type = SpecError) -> None:
    """``error`` unless ``rng`` is [lower, upper] (numbers, lower <= upper; ``where`` names
    it) and ``value`` (``what``; a list: each of its numbers) lies inside it: the one check
    of an admissible range, for plant files and settings files."""
    ok = (isinstance(rng, list) and len(rng) == 2
          and all(isinstance(b, (int, float)) and not isinstance(b, bool) for b in rng) and rng[0] <= rng[1])
    if not ok:
        raise error(f"{where} must be [lower, upper] with lower <= upper, not {rng!r}")
    if isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            check_range(f"{what}[{i}]", v, rng, where, error)
        return
    if not rng[0] <= value <= rng[1]:
        raise error(f"{what} = {value!r} is outside its admissible range [{rng[0]}, {rng[1]}]")


def settings_path(name: str) -> Path:
    """The package's default settings file of experiment ``name``."""
    return DATA / "experiments" / f"{name}.toml"


def shown_path(path: str | Path) -> str:
    """``path`` as a written file names it: a package settings or plant file as its
    ``experiments/NAME.toml`` (the repository's links to them), anything else as given, so
    a result does not carry the absolute path of the checkout that made it."""
    p = Path(path)
    if p.resolve().parent in (DATA.resolve(), (DATA / "experiments").resolve()):
        return f"experiments/{p.name}"
    return str(path)


