"""The ``p5`` group: its error handling (one line, the exit codes), ``--debug`` and
``--gui``, and the options' parsers and help texts the commands share."""

from __future__ import annotations

import math

import click
import numpy as np
import os
import sys

from .. import __version__
from ..calibration import CalibrationError
from ..distributed import SchedulerError
from ..kinematics import check_joint_limits, UnreachableError
from ..plant.spec import SpecError
from ..plant.world import GuiError
from ..record import RecordError
from ..runner import JournalError, UsageError


#: Errors a user can cause; shown as one line, exit code 1, no traceback (unless --debug).
_USER_ERRORS = (UnreachableError, SpecError, CalibrationError, FileNotFoundError, PermissionError,
                IsADirectoryError, SchedulerError, JournalError, RecordError, GuiError)


class P5Group(click.Group):
    """A click group that turns the project's known errors into one-line messages."""

    def invoke(self, ctx):
        try:
            return super().invoke(ctx)
        except UsageError as exc:
            raise click.BadParameter(str(exc), param_hint=exc.option) from None
        except _USER_ERRORS as exc:
            if ctx.obj and ctx.obj.get("debug"):
                raise
            raise click.ClickException(str(exc)) from None


def _floats(text: str, n: int, what: str) -> list[float]:
    parts = [p.strip() for p in text.split(",")]
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        raise click.BadParameter(f"{what} must be {n} comma-separated numbers, got {text!r}") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise click.BadParameter(f"{what} must be {n} comma-separated finite numbers, got {text!r}")
    return vals


def _xy_option(ctx, param, value):
    return None if value is None else tuple(_floats(value, 2, "X,Y (cm)"))


def _joints_option(ctx, param, value):
    if value is None:
        return None
    q = np.radians(_floats(value, 5, "TH1,...,TH5 (degrees)"))
    try:
        check_joint_limits(q)
    except UnreachableError as exc:
        raise click.BadParameter(str(exc)) from None
    return q


def _check_on_table(spec, xy, hint: str = "--object") -> None:
    """A usage error unless the disk at ``xy`` (base cm) lies wholly on the table."""
    if xy is None:
        return
    from ..plant.spec import on_table, table_extent_cm

    g = spec.geometry
    ext = table_extent_cm(g.table_centre_xy_cm, g.table_size_cm, margin=spec.object.radius_cm)
    if not on_table(xy[0], xy[1], ext):
        raise click.BadParameter(f"the disk at ({xy[0]:g}, {xy[1]:g}) cm would be off the table: "
                                 f"x {ext[0]:g}..{ext[1]:g}, y {ext[2]:g}..{ext[3]:g} cm", param_hint=hint)


def _faults_option(ctx, param, value):
    from ..faults import FaultSpecError, parse_faults

    try:
        return parse_faults(value)
    except FaultSpecError as exc:
        raise click.BadParameter(str(exc)) from None


_FAULTS_HELP = ("Inject faults, KIND=PROBABILITY,...: drop, burst, hide (per frame), stall (per drive tick), "
                "kill (per trial), e.g. drop=0.05,burst=0.01,stall=0.002. Touched trials get status fault:KIND "
                "and are left out of the statistics.")


_PLANT_HELP = ("The plant: identified (the default: the plant p5 identify fitted, which the committed results ran "
               "on; = experiments/plant-identified.toml), documented (plant.toml's documented values) or a plant "
               "FILE shaped like experiments/plant.toml.")


@click.group(cls=P5Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="p5")
@click.option("--debug", is_flag=True, help="Show full tracebacks for errors.")
@click.option("--gui", is_flag=True,
              help="Run the command with PyBullet's window showing the arm and the target (every trial in this "
                   "process; the camera renders as without it, so the numbers are the same). Needs a display.")
@click.pass_context
def cli(ctx, debug, gui):
    """p5: the 1985 vision-guided GE P-5 robot, rebuilt in PyBullet, and its experiments."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug
    if gui:
        if not has_display():
            raise click.ClickException("--gui needs a display (DISPLAY and WAYLAND_DISPLAY are not set): run the "
                                       "command without --gui, or under a desktop or xvfb-run")
        from ..plant import world

        ctx.with_resource(world.gui_window())  # the window lives as long as the command


def has_display() -> bool:
    """Whether a window can be opened: always on Windows and macOS, else with DISPLAY or WAYLAND_DISPLAY."""
    return sys.platform in ("win32", "darwin") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


# ------------------------------------------------------------- experiments
def _scheduler_option(ctx, param, value):
    if value is None:
        return None
    if not value.startswith(("tcp://", "tls://", "inproc://")) or ":" not in value.split("://", 1)[1]:
        raise click.BadParameter(f"{value!r} is not a Dask scheduler address; use tcp://HOST:PORT")
    return value


#: Every command's default worker count: the machine's processors (the numbers never depend on it).
DEFAULT_WORKERS = os.cpu_count() or 1


def _many_runs_options(what: str, kept: str):
    """--workers, --scheduler, --force and --resume of a command that runs many experiments
    (``what``: what a worker count is per; ``kept``: what --resume keeps)."""
    opts = [
        click.option("--workers", default=DEFAULT_WORKERS, show_default="this machine's CPU count",
                     type=click.IntRange(1, 256), help=f"Processes per {what} (the numbers do not depend on it)."),
        click.option("--scheduler", callback=_scheduler_option, metavar="tcp://HOST:PORT",
                     help="Run the trials on this Dask cluster instead."),
        click.option("--force", is_flag=True, help="Replace the results already in --out."),
        click.option("--resume", is_flag=True, help=f"Keep {kept} in --out and continue the interrupted one."),
    ]

    def apply(f):
        for opt in reversed(opts):
            f = opt(f)
        return f
    return apply
