"""A posecore cage generator in a few lines: the selection's convex hull, pushed out a little."""
import numpy as np
import posecore
from scipy.spatial import ConvexHull

MARGIN = 4.0  # every selected pixel ends up at least this far inside the cage


class HullCage(posecore.CageBase):
    """The convex hull of the selected pixels, each vertex hung off its nearest bone."""

    name = "hull"

    def build(self, bones, selection):
        ys, xs = np.nonzero(selection.coverage > 0)
        corners = np.concatenate([np.column_stack([xs + dx, ys + dy]) for dx in (0, 1) for dy in (0, 1)])
        hull = corners[ConvexHull(corners).vertices].astype(float)
        out = hull - hull.mean(axis=0)
        hull += MARGIN * out / np.linalg.norm(out, axis=1, keepdims=True)
        return self.hang(bones, hull)  # posecore poses it: natural, translate and cage modes


@posecore.hookimpl
def posecore_register_cage_generators(register):
    register(HullCage())
