"""The plant's chosen parameters, loaded from ``plant.toml``.

Two plants ship inside the package, by name (``--plant NAME``): ``documented``
(``p5cli/data/plant.toml``, = the checkout's ``experiments/plant.toml``: every number the
thesis leaves open, with its reason and admissible range) and ``identified`` (the default:
``plant-identified.toml``, the same file with its open parameters fitted by ``p5
identify`` to the thesis's training rows; the plant the committed reference ran on).
``--plant FILE`` passes another with the same sections and keys.  This module only reads
them.  Each section is a typed, frozen value (``p5cli.plant.sections``): ``spec.camera.fps``;
asking for a section the file does not have is an error that names the file and the section.
"""

from __future__ import annotations

import copy
import functools
import json
import math
from pathlib import Path
from typing import Any

from ..config import DATA, SpecError, check_range, read_toml, settings_path
from . import sections
from .limits import limit_problem

#: The documented plant file, package data (a wheel carries it): the reference every plant
#: file is checked against (its sections, keys and [ranges]).
DOCUMENTED_PLANT_TOML = DATA / "plant.toml"
#: The identified plant (``p5 identify --write-plant``), package data too.
IDENTIFIED_PLANT_TOML = DATA / "plant-identified.toml"
#: The plants ``--plant NAME`` names; a FILE of one of these names is passed as ``./NAME``.
PLANTS = {"identified": IDENTIFIED_PLANT_TOML, "documented": DOCUMENTED_PLANT_TOML}
#: The plant every command and ``load_spec()`` use unless told otherwise.
DEFAULT_PLANT = "identified"

_REQUIRED_SECTIONS = (
    "physics", "geometry", "arm", "controller", "disturbance", "mount", "camera",
    "laser", "object", "table", "targets", "play",
)


class PlantSpec:
    """All plant parameters (see ``plant.toml`` for each value's reason).

    Immutable by use (every change makes a copy) and hashable by value, so a trial's task
    can carry it and two tasks with the same plant compare equal."""

    def __init__(self, data: dict[str, Any], source: str = "<dict>"):
        missing = [s for s in _REQUIRED_SECTIONS if s not in data]
        if missing:
            raise SpecError(f"{source}: missing section(s) {', '.join('[' + m + ']' for m in missing)}")
        self._data = data
        self.source = source
        self._sections = {name: sections.build(name, data[name]) for name in sections.SECTIONS if name in data}

    def _key(self) -> str:
        return json.dumps(self._data, sort_keys=True)

    def __eq__(self, other) -> bool:
        return isinstance(other, PlantSpec) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        return f"PlantSpec({self.source!r})"

    def digest(self) -> str:
        """16 hex digits that name this plant's values (faults aside): equal plants, equal digests."""
        import hashlib

        data = {k: v for k, v in self._data.items() if k != "faults"}
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()[:16]

    def __getattr__(self, key: str):
        """The typed section ``key`` (``p5cli.plant.sections``), e.g. ``spec.camera``."""
        if key.startswith("_"):
            raise AttributeError(key)
        try:
            return self._sections[key]
        except KeyError:
            raise SpecError(f"{self.source}: no section [{key}]") from None

    def fault_rates(self) -> dict[str, float]:
        """The injected faults' probabilities (``p5cli.faults``; {} when none)."""
        return dict(self._data.get("faults") or {})

    def with_faults(self, faults: dict[str, float]) -> "PlantSpec":
        """A copy whose plants inject ``faults`` (kind -> probability; {} for none)."""
        data = self.as_dict()
        data.pop("faults", None)
        if faults:
            data["faults"] = dict(faults)
        return PlantSpec(data, self.source)

    def settings_for(self, name: str) -> dict[str, Any]:
        """The experiment settings this plant file fixes for settings file ``name``
        (``[settings.NAME]``: the program's unknowns identified with the plant, e.g. the
        listing's change threshold; {} when it fixes none)."""
        return dict((self._data.get("settings") or {}).get(name) or {})

    def as_dict(self) -> dict[str, Any]:
        """A deep copy of the raw values, for manifests."""
        return copy.deepcopy(self._data)

    as_plain = as_dict

    def streaming(self) -> "PlantSpec":
        """The plant as a streaming (visual-servo) program sets the CAMAC up by command (p. 60:
        the maximum velocity and the move's law are settable): ``[controller]``'s
        ``servo_v_max_rad_s`` and ``servo_ramp_rad`` with the continuous hold, a proportional
        position law for targets streamed every frame.  The thesis's look-then-move
        programs run the plant as it is (the ratio law, no slow-down zone)."""
        c = self.controller
        return self.with_overrides({"controller": {"v_max_rad_s": c.servo_v_max_rad_s, "ramp_rad": c.servo_ramp_rad,
                                                   "hold": "continuous"}})

    def with_overrides(self, overrides: dict[str, dict[str, Any]]) -> "PlantSpec":
        """A copy with some keys replaced, e.g. ``{"camera": {"impulse_prob": 0}}``."""
        data = self.as_dict()
        for section, values in overrides.items():
            if section not in data:
                raise SpecError(f"{self.source}: no section [{section}] to override")
            for key, value in values.items():
                if key not in data[section]:
                    raise SpecError(f"{self.source}: [{section}] has no key {key!r} to override")
                _check_value(value, data[section][key], f"override [{section}] {key}")
                data[section][key] = value
        check_plant(data, reference_plant().get("ranges", {}), f"override of {self.source}")
        return PlantSpec(data, self.source + " (overridden)")


def same_plant(a: dict[str, Any] | None, b: dict[str, Any] | None) -> bool:
    """Whether two manifests' plant dicts are one plant, injected faults aside (a run under
    faults ran on the same plant)."""
    if a is None or b is None:
        return False
    return {k: v for k, v in a.items() if k != "faults"} == {k: v for k, v in b.items() if k != "faults"}


def plant_name(plant: dict[str, Any] | None) -> str | None:
    """Which packaged plant (a name of ``PLANTS``) a manifest's plant dict is, faults aside;
    None for any other plant."""
    for name in PLANTS:
        if PLANTS[name].exists() and same_plant(plant, load_spec(name).as_dict()):
            return name
    return None


#: How a held joint is corrected (plant.toml [controller] hold; see p5cli.plant.arm).
HOLD_MODES = ("tolerance", "deadband", "continuous")
#: How the gears sit between motors and links (plant.toml [play] model; see p5cli.plant.arm).
PLAY_MODELS = ("gear", "rigid")

#: Sections a plant file may leave out (read only by the experiments that need them).
OPTIONAL_SECTIONS = ("gripper", "ranges")
#: The optional section of experiment settings a plant file fixes: ``[settings.NAME]`` holds
#: keys of experiments/NAME.toml (an identified plant carries the program's unknowns it was
#: identified with); checked against that file's keys and admissible ranges when applied.
SETTINGS_SECTION = "settings"


def _kind(v: Any) -> str:
    if isinstance(v, bool):
        return "true/false"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "a list"
    if isinstance(v, dict):
        return "a table"
    return type(v).__name__


def check_values(data: dict[str, Any], reference: dict[str, Any], source: str) -> None:
    """SpecError unless ``data`` has the sections and keys of ``reference`` (the project's
    plant.toml; ``OPTIONAL_SECTIONS`` may be absent), no others, and values of the same
    kind: finite numbers where it has numbers, lists of the same length of the same kinds."""
    for sec in data:
        if sec == SETTINGS_SECTION:
            _check_settings_section(data[sec], source)
            continue
        if sec not in reference:
            raise SpecError(f"{source}: unknown section [{sec}]; plant files have "
                            f"{', '.join('[' + k + ']' for k in reference)}")
    for sec, ref_keys in reference.items():
        if sec not in data:
            if sec in OPTIONAL_SECTIONS:
                continue
            raise SpecError(f"{source}: missing section [{sec}]")
        got = data[sec]
        if not isinstance(got, dict):
            raise SpecError(f"{source}: [{sec}] must be a table of keys, not {_kind(got)}")
        for key in got:
            if key not in ref_keys:
                raise SpecError(f"{source}: [{sec}] has an unknown key {key!r}; allowed: {', '.join(ref_keys)}")
        for key, ref in ref_keys.items():
            if key not in got:
                raise SpecError(f"{source}: [{sec}] is missing the key {key!r}")
            _check_value(got[key], ref, f"{source}: [{sec}] {key}")


def _check_settings_section(section: Any, source: str) -> None:
    """SpecError unless ``[settings]`` is a table of tables named after settings files, each
    giving keys that file has."""
    if not isinstance(section, dict) or not all(isinstance(v, dict) for v in section.values()):
        raise SpecError(f"{source}: [settings] must hold tables [settings.NAME] of experiments/NAME.toml keys")
    for name, keys in section.items():
        path = settings_path(name)
        if not path.exists():
            raise SpecError(f"{source}: [settings.{name}]: there is no settings file {name}.toml")
        known = read_toml(path, "settings")
        for key, value in keys.items():
            if key not in known or key == "ranges":
                raise SpecError(f"{source}: [settings.{name}] has an unknown key {key!r}; allowed: "
                                f"{', '.join(k for k in known if k != 'ranges')}")
            _check_value(value, known[key], f"{source}: [settings.{name}] {key}")
            rng = known.get("ranges", {}).get(key)
            if rng is not None:
                check_range(f"{source}: [settings.{name}] {key}", value, rng, f"{name}.toml [ranges] {key}")


def _check_value(v: Any, ref: Any, where: str) -> None:
    if _kind(v) != _kind(ref):
        raise SpecError(f"{where} must be {_kind(ref)}, not {v!r}")
    if _kind(v) == "a number" and not math.isfinite(v):
        raise SpecError(f"{where} must be a finite number, not {v!r}")
    if isinstance(ref, list) and ref:
        # a flat list (a vector) has a fixed length; a list of lists (e.g. dot positions) may vary
        if not any(isinstance(r, list) for r in ref) and len(v) != len(ref):
            raise SpecError(f"{where} must be a list of {len(ref)}, not {len(v)}")
        for i, item in enumerate(v):
            _check_value(item, ref[min(i, len(ref) - 1)], f"{where}[{i}]")


def plant_path(plant: str | Path | None = None) -> Path:
    """The file of ``plant``: a name of ``PLANTS`` (None: ``DEFAULT_PLANT``) or a path."""
    plant = DEFAULT_PLANT if plant is None else plant
    return PLANTS[plant] if isinstance(plant, str) and plant in PLANTS else Path(plant)


def load_spec(path: str | Path | None = None) -> PlantSpec:
    """Read a plant (``plant_path``: a name, default the identified plant, or a file),
    checked against the documented file: the same sections and keys with values of the same
    kinds, inside its [ranges]."""
    path = plant_path(path)
    if path == IDENTIFIED_PLANT_TOML and not path.exists():
        raise SpecError(f"plant file {path} not found: the package lacks its identified plant (`p5 identify "
                        f"--write-plant` writes it); use --plant documented")
    if not path.exists():
        raise SpecError(f"plant file {path} not found: --plant takes {', '.join(PLANTS)} or a plant FILE")
    data = read_toml(path, "plant")
    reference = data if path == DOCUMENTED_PLANT_TOML else reference_plant()
    check_values(data, reference, str(path))
    check_geometry(data, str(path))
    check_plant(data, reference.get("ranges", {}), str(path))
    return PlantSpec(data, str(path))


@functools.lru_cache(maxsize=1)
def reference_plant() -> dict[str, Any]:
    """The documented plant.toml as read once per process (read only: the reference every
    plant file and override is checked against)."""
    return read_toml(DOCUMENTED_PLANT_TOML, "plant")


def check_plant(data: dict[str, Any], ranges: dict[str, Any], source: str) -> None:
    """The checks of a plant's values beyond their kinds, for a plant file and an override
    alike: every number inside its physical limit (``limits.LIMITS``), the hold mode and the gears' model are known ones, and every key ``ranges`` names (the project's
    ``[ranges]``: KEY = [lower, upper], the key of exactly one section; a plant file cannot
    widen them) lies inside its range."""
    problem = limit_problem(data)
    if problem is not None:
        raise SpecError(f"{source}: {problem}")
    hold = data["controller"]["hold"]
    if hold not in HOLD_MODES:
        raise SpecError(f"{source}: [controller] hold must be one of {', '.join(HOLD_MODES)}, not {hold!r}")
    if hold == "continuous" and not data["controller"]["ramp_rad"] > 0:
        raise SpecError(f"{source}: [controller] hold = \"continuous\" acts on every count with the slow-down law, so it "
                        f"needs ramp_rad > 0 (not {data['controller']['ramp_rad']!r}); use hold = \"tolerance\" with the "
                        f"thesis's ratio law (ramp_rad = 0)")
    model = data["play"]["model"]
    if model not in PLAY_MODELS:
        raise SpecError(f"{source}: [play] model must be one of {', '.join(PLAY_MODELS)}, not {model!r}")
    for key, rng in ranges.items():
        homes = [sec for sec, keys in data.items()
                 if sec not in ("ranges", SETTINGS_SECTION) and isinstance(keys, dict) and key in keys]
        if len(homes) != 1:
            raise SpecError(f"{source}: [ranges] {key} must name a key of exactly one section, not {len(homes)}")
        check_range(f"{source}: [{homes[0]}] {key}", data[homes[0]][key], rng, f"{source}: [ranges] {key}")


def table_extent_cm(centre_xy, size_xy, margin: float = 0.0) -> tuple[float, float, float, float]:
    """(x_lo, x_hi, y_lo, y_hi) of the table top, cm, shrunk by ``margin`` on every side."""
    (cx, cy), (sx, sy) = centre_xy, size_xy
    return cx - sx / 2 + margin, cx + sx / 2 - margin, cy - sy / 2 + margin, cy + sy / 2 - margin


def on_table(x: float, y: float, extent) -> bool:
    x_lo, x_hi, y_lo, y_hi = extent
    return x_lo <= x <= x_hi and y_lo <= y <= y_hi


def check_geometry(data: dict[str, Any], source: str) -> None:
    """SpecError unless the home pose is on the table and within the arm's reach, looking
    down from above it (every experiment starts there)."""
    from ..kinematics import UnreachableError, working_joints

    g = data["geometry"]
    x, y, z = g["home_xyz_cm"]
    ext = table_extent_cm(g["table_centre_xy_cm"], g["table_size_cm"])
    if not on_table(x, y, ext):
        raise SpecError(f"{source}: [geometry] home_xyz_cm {g['home_xyz_cm']} is off the table "
                        f"(x {ext[0]:g}..{ext[1]:g}, y {ext[2]:g}..{ext[3]:g} cm)")
    if z <= data["mount"]["drop_cm"]:
        raise SpecError(f"{source}: [geometry] home_xyz_cm puts the camera at or below the table "
                        f"(z {z:g} cm, the camera hangs {data['mount']['drop_cm']:g} cm below link 5)")
    try:
        working_joints(x, y, z)
    except UnreachableError as exc:
        raise SpecError(f"{source}: [geometry] home_xyz_cm {g['home_xyz_cm']} is out of the arm's reach ({exc})") from None
