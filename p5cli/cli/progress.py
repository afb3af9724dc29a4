"""Progress on stderr: click's bar on a terminal; in a pipe or a file, plain lines that
move (``label: k/n done (p%), t s, ETA e s``) at every tenth of the run and at least every
``every_s`` seconds, so a log shows a long step advancing."""

from __future__ import annotations

import sys
import time

import click


def resumed_line(label: str, k: int, n: int) -> str:
    """What a resumed run says first, bar or lines alike."""
    return f"{label}: resumed {k} of {n} trials from the journal"


class LineProgress:
    """click.progressbar's interface (a context manager with ``update(n)``) as plain lines."""

    def __init__(self, total: int, label: str, file=None, every_s: float = 30.0, clock=time.monotonic):
        self.total, self.label, self.file, self.every_s, self.clock = int(total), label, file, every_s, clock
        self.done = self._base = 0
        self._t0 = self._last_t = clock()
        self._last_tenth, self._shown = -1, -1

    def __enter__(self) -> "LineProgress":
        self._line()
        return self

    def __exit__(self, *exc) -> None:
        if self.done != self._shown:
            self._line()

    def resumed(self, k: int, n: int) -> None:
        """``k`` of the ``n`` trials came from the journal: said once; the rate and ETA
        count only the trials run now."""
        click.echo(resumed_line(self.label, k, n), file=self.file or sys.stderr)
        self.done = self._base = int(k)
        self._last_tenth = (10 * self.done) // max(self.total, 1)

    def update(self, n: int) -> None:
        self.done += int(n)
        tenth = (10 * self.done) // max(self.total, 1)
        if tenth > self._last_tenth or self.clock() - self._last_t >= self.every_s:
            self._line()

    def _line(self) -> None:
        now = self.clock()
        elapsed = now - self._t0
        pct = 100.0 * self.done / self.total if self.total else 100.0
        ran = self.done - self._base
        eta = (f", ETA {elapsed * (self.total - self.done) / ran:.0f} s"
               if ran > 0 and self.done < self.total else "")
        click.echo(f"{self.label}: {self.done}/{self.total} done ({pct:.0f}%), {elapsed:.0f} s{eta}",
                   file=self.file or sys.stderr)
        self._last_t, self._shown = now, self.done
        self._last_tenth = (10 * self.done) // max(self.total, 1)


class _Bar:
    """click's bar on a terminal, saying first how many trials a resumed run found done."""

    def __init__(self, total: int, label: str):
        self.label = label
        self.bar = click.progressbar(length=total, label=label, file=sys.stderr, show_pos=True)

    def __enter__(self) -> "_Bar":
        self.bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.bar.__exit__(*exc)

    def resumed(self, k: int, n: int) -> None:
        click.echo("\n" + resumed_line(self.label, k, n), file=sys.stderr)
        self.bar.update(k)

    def update(self, n: int) -> None:
        self.bar.update(n)


def progress_factory(label: str):
    """``factory(total)``: click's bar when stderr is a terminal, else ``LineProgress``;
    either has ``update(n)`` and ``resumed(k, n)``."""
    if sys.stderr.isatty():
        return lambda total: _Bar(total, label)
    return lambda total: LineProgress(total, label)
