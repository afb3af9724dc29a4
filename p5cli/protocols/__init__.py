"""The experiments, one module (or folder) each, and their registry.

Each module defines one ``p5cli.experiment.Experiment`` (two for Table 4.2's linear and
circular blocks, two for the grasp and its speed sweep); ``EXPERIMENTS`` lists them in the
order ``p5 reproduce`` runs them (every experiment after the ones whose results it reads;
``reproduced(also)`` those a reproduction runs).  The CLI's commands, the quick
counts and REPORT.md's sections come from this registry alone.
"""

from __future__ import annotations

from . import compare_estimators, grasp, intercept, kalman, laser_depth, look_noise, repeatability, servo
from . import shape_bias, static_imaging, timing

EXPERIMENTS = {e.name: e for e in (
    static_imaging.EXPERIMENT, repeatability.EXPERIMENT, intercept.LINEAR, intercept.CIRCULAR, timing.EXPERIMENT,
    kalman.EXPERIMENT, look_noise.EXPERIMENT, compare_estimators.EXPERIMENT, shape_bias.EXPERIMENT, laser_depth.EXPERIMENT,
    servo.EXPERIMENT, grasp.EXPERIMENT, grasp.SWEEP)}


def of_table(table: str) -> tuple:
    """The experiments that reproduce the thesis's ``table`` ("4.1", "4.2", "repeatability",
    "timing", ...), in the registry's order: how a presentation names what it shows by the
    thesis's own tables rather than by experiment names."""
    return tuple(e for e in EXPERIMENTS.values() if e.table == table)


def reproduced(also=()) -> tuple:
    """The experiments ``p5 reproduce`` runs, in the registry's order: each one it runs by
    default and the optional ones (``reproduced = False``) named in ``also``."""
    return tuple(e for e in EXPERIMENTS.values() if e.reproduced or e.name in also)


def optional() -> tuple:
    """The experiments a plain ``p5 reproduce`` leaves out (``--with-NAME`` adds each)."""
    return tuple(e for e in EXPERIMENTS.values() if not e.reproduced)


def get(name: str):
    """The experiment called ``name`` (KeyError naming the known ones)."""
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise KeyError(f"no experiment {name!r}; known: {', '.join(EXPERIMENTS)}") from None
