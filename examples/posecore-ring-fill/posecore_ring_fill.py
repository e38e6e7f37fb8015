"""A posecore hole-filler: paint the vacated area with the mean colour of the ring around it."""
import numpy as np
import posecore
from scipy import ndimage

RING = 3  # px of the hole's surroundings that are averaged


class RingFill(posecore.FillerBase):
    """Fills the hole with one colour: the mean of the opaque pixels just around it.

    posecore.FillerBase does the common work: an empty hole returns the layer, ``avoid``
    includes the hole, and only the hole's pixels of what ``fill_hole`` returns are used.
    """

    name = "ring"

    def fill_hole(self, layer, hole, avoid):
        ring = ndimage.binary_dilation(hole, iterations=RING) & ~avoid & (layer[..., 3] > 0.99)
        if not ring.any():
            raise posecore.PosecoreError("ring fill: nothing opaque around the vacated area to sample")
        out = layer.copy()
        out[hole] = layer[ring].mean(axis=0)
        return out


@posecore.hookimpl
def posecore_register_hole_fillers(register):
    register(RingFill())
