"""The ``p5`` command line: parse, call, print.  The work lives in the modules it calls.

The package: ``group`` (the group, its errors and the shared options), ``plant_commands``
(snapshot, calibrate), ``experiments`` (the generated experiment commands and ``p5 run``),
``studies`` (sweep, sensitivity, identify, reproduce, record); this module makes ``p5 run
NAME`` reach every command and holds the entry point."""

from __future__ import annotations

from . import plant_commands, studies  # noqa: F401 (their commands join the group as they load)
from .experiments import make_command, run_command, run_group
from .group import P5Group, cli, has_display
from .studies import step_label

__all__ = ["cli", "main", "make_command", "run_command", "run_group", "P5Group", "has_display", "step_label"]


def _alias_every_command() -> None:
    """`p5 run NAME` for every command, not only the experiments."""
    for name, cmd in cli.commands.items():
        if name != "run" and name not in run_group.commands:
            run_group.add_command(cmd)


_alias_every_command()


def main(argv=None) -> None:
    """Console-script entry point."""
    cli.main(args=argv, prog_name="p5")
