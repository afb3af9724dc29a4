"""The closed-loop eye-in-hand control library (the second source): the point interaction
matrix, on-line depth estimation, the control law, the SSD feature tracker.  The
experiments that use it (the servo loop, the grasp) are under ``p5cli/protocols``."""

from .control import ControlLaw, stability_measure
from .depth import InverseDepthEstimator, OutlineDepth
from .interaction import (P5_COLUMNS, SingularityError, check_configuration, interaction_matrix,
                          point_interaction, reduced)

__all__ = ["ControlLaw", "stability_measure", "InverseDepthEstimator", "OutlineDepth", "P5_COLUMNS",
           "SingularityError", "check_configuration", "interaction_matrix", "point_interaction", "reduced"]
