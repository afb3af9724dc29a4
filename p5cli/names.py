"""The names that cross modules, as values: a Table 4.2 row, a compared statistic and a
study's parameter address.

Each has one text form, the one the files use (trials.csv's and comparison.csv's ``row``,
experiments/identify.toml's ``training``, effects.csv's ``statistic``, sensitivity.toml's
factors), written by ``str()`` and read back by ``parse``, which says what was wrong and
what is allowed.  Nothing else builds or splits these strings.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, replace

__all__ = ["Table42Row", "Statistic", "Address", "MOTIONS", "AXES"]

#: Table 4.2's motions, and the axes of a linear one.
MOTIONS = ("linear", "circular")
AXES = ("x", "y")

_ROW = re.compile(r"^(?:linear (?P<axis>[xy])|circular) T=(?P<horizon>\d+(?:\.\d+)?)$")


@dataclass(frozen=True)
class Table42Row:
    """A row of the thesis's Table 4.2 (p. 81): the target's motion, for a linear motion
    the axis it moves along, and the estimation time T (the horizon), s.  Text form
    ``linear y T=5``, ``circular T=9``."""

    motion: str
    axis: str | None
    horizon_s: float

    def __post_init__(self):
        if self.motion not in MOTIONS:
            raise ValueError(f"a Table 4.2 motion is one of {', '.join(MOTIONS)}, not {self.motion!r}")
        if (self.motion == "linear") != (self.axis in AXES):
            raise ValueError(f"a linear row moves along x or y and a circular one along neither, not "
                             f"{self.motion} along {self.axis!r}")
        if not self.horizon_s > 0:
            raise ValueError(f"a Table 4.2 horizon is a time T > 0 s, not {self.horizon_s!r}")
        object.__setattr__(self, "horizon_s", float(self.horizon_s))

    @classmethod
    def of(cls, motion: str, horizon_s: float) -> "Table42Row":
        """The row of a trial's motion (``linear-x``, ``linear-y``, ``circular``) at T."""
        kind, _, axis = motion.partition("-")
        return cls(kind, axis or None, horizon_s)

    @staticmethod
    def kind(motion: str) -> str:
        """The Table 4.2 motion (``linear``, ``circular``) of a trial's (``linear-x``)."""
        return motion.partition("-")[0]

    @classmethod
    def parse(cls, text: str) -> "Table42Row":
        m = _ROW.match(str(text))
        if not m:
            raise ValueError(f"{text!r} is not a Table 4.2 row; e.g. 'linear y T=5' or 'circular T=9'")
        return cls("circular" if m["axis"] is None else "linear", m["axis"], float(m["horizon"]))

    @classmethod
    def maybe(cls, text: str) -> "Table42Row | None":
        """The row ``text`` names, or None when it is no Table 4.2 row (another table's)."""
        try:
            return cls.parse(text)
        except ValueError:
            return None

    @property
    def trial_motion(self) -> str:
        """The trials' name of the motion: ``linear-x``, ``linear-y``, ``circular``."""
        return f"{self.motion}-{self.axis}" if self.axis else self.motion

    @property
    def moving_axes(self) -> tuple[str, ...]:
        """The image axes the object moves along: the linear row's own, both for the circle."""
        return (self.axis,) if self.axis else AXES

    def role(self, axis: str) -> str:
        """``active`` for an axis the object moves along, ``inactive`` for the other of a
        linear row."""
        return "active" if axis in self.moving_axes else "inactive"

    def __str__(self) -> str:
        t = f"T={self.horizon_s:g}"
        return f"linear {self.axis} {t}" if self.axis else f"circular {t}"


@dataclass(frozen=True)
class Statistic:
    """One compared number: the experiment that measures it, its row and quantity as the
    experiment's comparison.csv names them.  Text form ``experiment | row | quantity``
    (``intercept-linear | linear y T=5 | mean_err_x``)."""

    experiment: str
    row: str
    quantity: str

    SEPARATOR = " | "

    @classmethod
    def parse(cls, text: str) -> "Statistic":
        parts = str(text).split(cls.SEPARATOR)
        if len(parts) != 3 or not all(p.strip() for p in parts):
            raise ValueError(f"{text!r} is not a statistic; the form is 'experiment | row | quantity', e.g. "
                             f"'intercept-linear | linear y T=5 | mean_err_x'")
        return cls(*(p.strip() for p in parts))

    @property
    def table42(self) -> Table42Row | None:
        """The Table 4.2 row it belongs to, or None."""
        return Table42Row.maybe(self.row)

    @property
    def axis(self) -> str | None:
        """The image axis of a per-axis quantity (``mean_err_x``, ``std_y``), else None."""
        head, _, axis = self.quantity.rpartition("_")
        return axis if head and axis in AXES else None

    def with_quantity(self, quantity: str) -> "Statistic":
        return replace(self, quantity=quantity)

    def __str__(self) -> str:
        return self.SEPARATOR.join((self.experiment, self.row, self.quantity))


_ADDRESS = re.compile(r"^plant\.(?P<section>\w+)\.(?P<key>\w+)(?:\[(?P<start>\d+)(?::(?P<stop>\d+))?\])?$"
                      r"|^settings\.(?P<file>[\w-]+)\.(?P<setting>\w+)$")


@dataclass(frozen=True)
class Address:
    """Where a study's parameter lives: a plant.toml key (``plant.SECTION.KEY``, or some of
    a vector key's elements, ``[i]`` or ``[i:j]``) or an experiment settings file's key
    (``settings.FILE.KEY``).  ``source`` is ``plant`` or ``settings``; ``section`` the plant
    section or the settings file's name."""

    source: str
    section: str
    key: str
    start: int | None = None
    stop: int | None = None

    @classmethod
    def parse(cls, name: str) -> "Address":
        m = _ADDRESS.match(str(name))
        if not m:
            raise ValueError(f"{name!r} must be plant.SECTION.KEY[, [i] or [i:j]] or settings.FILE.KEY")
        if m["file"] is not None:
            return cls("settings", m["file"], m["setting"])
        start = None if m["start"] is None else int(m["start"])
        stop = None if start is None else (int(m["stop"]) if m["stop"] is not None else start + 1)
        return cls("plant", m["section"], m["key"], start, stop)

    @property
    def in_plant(self) -> bool:
        return self.source == "plant"

    def span(self, length: int) -> tuple[int, int]:
        """The elements [i, j) of a vector key of ``length`` it names (all when unindexed)."""
        return (0, length) if self.start is None else (self.start, self.stop)

    def __str__(self) -> str:
        index = "" if self.start is None else (f"[{self.start}]" if self.stop == self.start + 1
                                                else f"[{self.start}:{self.stop}]")
        return f"{self.source}.{self.section}.{self.key}{index}"
