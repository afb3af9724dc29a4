"""Closed-loop eye-in-hand visual servoing (the second source, digest/servoing.md):
the point interaction matrix, on-line depth estimation, and the control law."""

from .control import ControlLaw, stability_measure
from .depth import InverseDepthEstimator
from .interaction import (P5_COLUMNS, SingularityError, check_configuration, interaction_matrix,
                          point_interaction, reduced)

__all__ = ["ControlLaw", "stability_measure", "InverseDepthEstimator", "P5_COLUMNS", "SingularityError",
           "check_configuration", "interaction_matrix", "point_interaction", "reduced"]
