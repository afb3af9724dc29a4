"""Image processing of the thesis's ch. II and V: centres of objects in binary frames."""

from .centres import (
    MAX_OBJECTS, METHODS, Blob, UnusableFrame, average_filter, centred_to_zoomed, centres, crosshairs_centre, find_blob,
    turtle_boundary, zoomed_to_centred,
)

__all__ = ["MAX_OBJECTS", "METHODS", "Blob", "UnusableFrame", "average_filter", "centres", "crosshairs_centre", "find_blob",
           "turtle_boundary", "zoomed_to_centred", "centred_to_zoomed"]
