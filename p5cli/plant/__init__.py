"""The simulated plant: the P-5 arm, its drives, the wrist camera and laser, the scene on the table."""

from .arm import MoveResult
from .scene import GraspScene, Shape, Surface, TableScene
from .spec import PlantSpec, SpecError, load_spec
from .targets import Circular, Linear, Static
from .world import Frame, Plant

__all__ = ["Plant", "Frame", "MoveResult", "PlantSpec", "SpecError", "load_spec", "Static", "Linear", "Circular",
           "TableScene", "GraspScene", "Shape", "Surface"]
