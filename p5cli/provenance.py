"""Where a result came from, and whether the code of today would make it again.

Every manifest carries ``provenance()``: the package version, the git commit (None outside
a checkout), the UTC time it was written and ``code_digest()``, a digest of the source
every number depends on: the modules of the layers below presentation
(``p5cli.layers.LAYERS``: foundation, science, infrastructure, experiments, studies; but
``p5cli.plots``, the figures' style) and the experiments' settings files.  The REPORT's words, the films, the orchestration and the CLI
are left out (changing them changes no number), and so are the plant files: a manifest
holds its whole plant, compared by value (``p5cli.plant.spec.same_plant``).

``study_state`` says whether a finished study's folder (sensitivity, identification, the
grasp speed sweep, the speed curve) is what this code would make on this plant: then
``p5 reproduce`` reuses it rather than spending its hour again, and REPORT.md says which
commit made it and when; otherwise it is stale, and is rerun or named stale.
"""

from __future__ import annotations

import datetime
import functools
import hashlib
import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

from . import __version__
from .layers import LAYERS, layer_of

__all__ = ["git_commit", "code_digest", "provenance", "StudyState", "study_state"]

_PACKAGE = Path(__file__).resolve().parent
#: The layers whose code the numbers depend on: every layer below presentation.
_NUMBER_LAYERS = tuple(name for name, _ in LAYERS).index("presentation")
#: Modules below presentation that only draw (a figure's style changes no number).
_DRAWING = ("p5cli.plots", "p5cli.protocols.static_plots")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(_PACKAGE.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _digested_files() -> list[Path]:
    """The package's modules below presentation and the experiments' settings files, sorted."""
    modules = [p for p in _PACKAGE.rglob("*.py")
               if layer_of(_module_name(p)) < _NUMBER_LAYERS and _module_name(p) not in _DRAWING]
    settings = list((_PACKAGE / "data" / "experiments").glob("*.toml"))
    return sorted(modules + settings)


def git_commit() -> str | None:
    """The project's git commit, or None outside a checkout."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """16 hex digits naming the source the numbers depend on (see the module's docstring):
    the same files with the same bytes give the same digest on any machine."""
    h = hashlib.sha256()
    for path in _digested_files():
        h.update(path.relative_to(_PACKAGE).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def wall_seconds(manifest: dict) -> float | None:
    """A manifest's wall seconds (``wall_seconds``; ``wall_s`` in a study made before the
    names agreed), None when it has none."""
    return manifest.get("wall_seconds", manifest.get("wall_s"))


def provenance() -> dict:
    """What a manifest records of the code that made it: version, git commit, code digest
    and the UTC time (to the second)."""
    return {"version": __version__, "git_commit": git_commit(), "code_digest": code_digest(),
            "made_utc": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")}


@dataclass(frozen=True)
class StudyState:
    """A study folder against the code and plant of now: ``current`` when its manifest was
    written by code of this digest on this plant; ``why`` says what differs otherwise."""

    current: bool
    why: str
    git_commit: str | None = None
    made_utc: str | None = None
    wall_s: float | None = None


def study_state(folder: str | Path, plant: dict | None, plant_key: str = "spec", seed: int | None = None) -> StudyState:
    """Whether the finished study in ``folder`` is what this code makes on ``plant`` (a
    plant dict, faults aside; ``plant_key``: the manifest's key holding the plant it ran on)
    from ``seed`` (None: any seed)."""
    from .plant.spec import same_plant

    path = Path(folder) / "manifest.json"
    if not path.exists():
        return StudyState(False, "not run")
    m = json.loads(path.read_text())
    seen = dict(git_commit=m.get("git_commit"), made_utc=m.get("made_utc"),
                wall_s=wall_seconds(m))
    if (Path(folder) / "trials.partial.jsonl").exists():
        return StudyState(False, "unfinished (a journal is left)", **seen)
    if m.get("code_digest") is None:
        return StudyState(False, "made before manifests named their code", **seen)
    if m["code_digest"] != code_digest():
        return StudyState(False, f"made by other code (digest {m['code_digest']}, now {code_digest()})", **seen)
    if plant is not None and not same_plant(m.get(plant_key), plant):
        return StudyState(False, "made on another plant", **seen)
    if seed is not None and m.get("seed") != seed:
        return StudyState(False, f"made from seed {m.get('seed')}, not {seed}", **seen)
    return StudyState(True, "current", **seen)
