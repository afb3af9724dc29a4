"""Typed settings: every experiment's settings are one frozen dataclass, read from its TOML.

The defaults ship inside the package (``p5cli/data/experiments/NAME.toml``; the
checkout's ``experiments/`` holds the same files); ``--settings FILE`` passes another.
A file must give every key the dataclass has no default for, no unknown key, and values
of the declared kinds, each inside its admissible range where the file's ``[ranges]``
table gives one; the dataclass's ``__post_init__`` checks what depends on several
keys, so a setting changed later (``dataclasses.replace``, the CLI's flags, a sweep cell)
is checked by the same code.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from pathlib import Path
from typing import Any

from .config import SpecError, check_range, read_toml, settings_path, shown_path  # noqa: F401 (re-exported)


class SettingsError(SpecError):
    """Settings that are not allowed; ``option`` names the CLI flag that set them, if any."""

    def __init__(self, message: str, option: str | None = None):
        super().__init__(message)
        self.option = option


def load_settings(cls, name: str, path: str | Path | None = None, fixed: dict[str, Any] | None = None):
    """``cls`` from experiment ``name``'s default TOML, or from ``path``; ``fixed``: keys a
    plant file sets (its ``[settings.NAME]``), over the default file's (an explicit
    ``path`` is the user's choice and wins)."""
    source = str(path) if path is not None else str(settings_path(name))
    data = read_toml(Path(source), "settings")
    if path is None and fixed:
        data = {**data, **fixed}
        source += " (with the plant file's [settings." + name + "])"
    return from_mapping(cls, data, source)


def from_mapping(cls, data: dict[str, Any], source: str):
    """``cls(**data)`` with every value checked against the field's declared type."""
    if not isinstance(data, dict):
        raise SettingsError(f"{source}: expected a table of keys, not {data!r}")
    data = dict(data)
    ranges = data.pop("ranges", {})
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise SettingsError(f"{source}: unknown key(s) {', '.join(unknown)}; allowed: {', '.join(fields)}")
    kw = {}
    for name, f in fields.items():
        if name in data:
            kw[name] = coerce(hints[name], data[name], f"{source}: {name}")
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise SettingsError(f"{source}: missing key {name!r}")
    check_ranges(ranges, kw, source)
    try:
        return cls(**kw)
    except SettingsError as exc:
        raise SettingsError(f"{source}: {exc}") from None


def check_ranges(ranges: Any, values: dict[str, Any], source: str) -> None:
    """A settings file's ``[ranges]`` table: KEY = [lower, upper], the admissible values of
    an open number (from physics or the period's hardware, chosen before any table was
    looked at); SettingsError when a value lies outside its range or a range is malformed."""
    if not isinstance(ranges, dict):
        raise SettingsError(f"{source}: [ranges] must be a table of KEY = [lower, upper]")
    for key, rng in ranges.items():
        if key not in values:
            raise SettingsError(f"{source}: [ranges] names {key!r}, which is not a setting")
        check_range(f"{source}: {key}", values[key], rng, f"{source}: [ranges] {key}", SettingsError)


def _kind(tp) -> str:
    return getattr(tp, "__name__", str(tp))


def coerce(tp, v: Any, where: str) -> Any:
    """``v`` as type ``tp`` (float, int, bool, str, tuples, unions, dataclasses, None),
    or SettingsError naming ``where``."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        errors = []
        for arm in typing.get_args(tp):
            try:
                return coerce(arm, v, where)
            except SettingsError as exc:
                errors.append(str(exc))
        kinds = " or ".join(_kind(a) for a in typing.get_args(tp))
        raise SettingsError(f"{where} must be {kinds}, not {v!r}")
    if tp is type(None):
        if v is not None:
            raise SettingsError(f"{where} must be empty, not {v!r}")
        return None
    if tp is float:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SettingsError(f"{where} must be a finite number, not {v!r}")
        return float(v)
    if tp is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise SettingsError(f"{where} must be a whole number, not {v!r}")
        return v
    if tp is bool:
        if not isinstance(v, bool):
            raise SettingsError(f"{where} must be true or false, not {v!r}")
        return v
    if tp is str:
        if not isinstance(v, str):
            raise SettingsError(f"{where} must be a string, not {v!r}")
        return v
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(v, (list, tuple)):
            raise SettingsError(f"{where} must be a list, not {v!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(coerce(args[0], x, f"{where}[{i}]") for i, x in enumerate(v))
        if len(v) != len(args):
            raise SettingsError(f"{where} must be a list of {len(args)}, not {len(v)}")
        return tuple(coerce(a, x, f"{where}[{i}]") for i, (a, x) in enumerate(zip(args, v)))
    if dataclasses.is_dataclass(tp):
        try:
            return from_mapping(tp, v, where)
        except ValueError as exc:
            raise SettingsError(str(exc)) from None
    raise TypeError(f"{where}: no reader for the type {tp!r}")


def plain(obj: Any) -> Any:
    """Settings and tasks as JSON-ready data (manifests, the journal's key): dataclasses
    as dicts, tuples as lists, a plant or a calibration as its own plain form."""
    if hasattr(obj, "as_plain"):
        return obj.as_plain()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [plain(x) for x in obj]
    if isinstance(obj, dict):
        return {k: plain(v) for k, v in obj.items()}
    if isinstance(obj, float) and math.isnan(obj):
        return None
    return obj


# --------------------------------------------------------------- command-line flags
@dataclasses.dataclass(frozen=True)
class Flag:
    """The command-line option that sets a settings field (the field's ``flag`` metadata):
    its name, help and units, and how its text becomes the field's value.  The settings'
    own checks judge the value, once, whoever set it (the option only parses), and their
    error names this option.

    ``choices``: the allowed words (``values`` maps a word to the field's value when they
    differ, e.g. ``--axis both`` to two motions); ``multiple``: repeatable and
    comma-separated, into a tuple (of distinct values when ``unique``); ``parse``: the text to the value (ValueError with the
    message to show; None: leave the settings file's value), instead of the field's type;
    ``shown_range``: the admissible range, for the help (the check's own constants)."""

    name: str
    help: str
    units: str = ""
    choices: tuple[str, ...] = ()
    values: dict | None = None
    multiple: bool = False
    unique: bool = True         # a multiple flag's repeated values count once
    parse: Any = None
    metavar: str | None = None
    shown_range: tuple | None = None
    shown_default: str | None = None  # the word shown as the default when it is not the settings value

    def help_text(self) -> str:
        """The help, then the admissible range with its units and the default word."""
        unit = f" {self.units}" if self.units else ""
        extras = [f"{self.shown_range[0]:g} to {self.shown_range[1]:g}{unit}"] if self.shown_range else []
        extras += [f"default: {self.shown_default}"] if self.shown_default else []
        return self.help + (f" [{'; '.join(extras)}]" if extras else "") + "."


def flag(default: Any = dataclasses.MISSING, **kw) -> Any:
    """A settings field set by a command-line option (``Flag(**kw)``)."""
    return dataclasses.field(default=default, metadata={"flag": Flag(**kw)})


def flags(cls, leave_out=()) -> list[tuple[str, Flag, Any]]:
    """(field name, its Flag, its type) of each field of settings class ``cls`` that a
    command-line option sets, in the class's order; ``leave_out``: field names not offered."""
    hints = typing.get_type_hints(cls)
    return [(f.name, f.metadata["flag"], hints[f.name]) for f in dataclasses.fields(cls)
            if "flag" in f.metadata and f.name not in leave_out]


def flag_changes(cls, opts: dict, leave_out=()) -> dict[str, tuple[Any, str]]:
    """{field: (value, option name)} of the flags ``opts`` (click's keyword values, by field
    name) give; a flag not given (None or empty) changes nothing."""
    out = {}
    for name, fl, _ in flags(cls, leave_out):
        v = opts.get(name)
        if v is None or v == ():
            continue
        if fl.values is not None:
            v = fl.values[v] if not fl.multiple else tuple(x for w in v for x in fl.values[w])
        out[name] = (v, fl.name)
    return out
