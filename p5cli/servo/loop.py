"""The closed loop of eye-in-hand servoing, frame by frame (the second source's Fig. 2):
snap, look, command, stream, record, until the strategy ends it or the time is up.

The strategy is the law and everything it knows: what a frame gives it (``look``: None
for a frame without the object, after which its ``status`` may end the loop), the
command it computes (``command``: None ends the loop, leaving ``status`` as it is), how
the command reaches the drive (``stream``: False ends the loop) and what is kept of the
frame (``record``).  ``p5cli.protocols.servo`` (one law on the centroid, the planned dip)
and ``p5cli.protocols.grasp.attempt`` (the grasp's phases, each its own law) run on it.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

__all__ = ["LoopStrategy", "run_loop"]


class LoopStrategy(Protocol):
    status: str | None  # set by the strategy to end the loop with that status

    def look(self, frame) -> Any | None: ...

    def command(self, seen) -> Any | None: ...

    def stream(self, seen, command) -> bool: ...

    def record(self, seen, command) -> None: ...


def run_loop(plant, strategy: LoopStrategy, until_s: float = math.inf) -> str | None:
    """Frames on ``plant`` through ``strategy`` while its status is None and the plant's
    clock is before ``until_s`` (sim s); the status it ended with (None: it handed over,
    or the time ran out)."""
    while strategy.status is None and plant.now < until_s:
        seen = strategy.look(plant.snap())
        if seen is None:
            continue
        command = strategy.command(seen)
        if command is None or not strategy.stream(seen, command):
            break
        strategy.record(seen, command)
    return strategy.status
