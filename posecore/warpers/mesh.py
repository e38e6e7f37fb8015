"""``mesh``: the backward-mapping warper (default).

The posed mesh is rasterised; for every output pixel inside it, the rest
position is interpolated barycentrically from the triangle's rest vertices and
the part is sampled there bilinearly, in premultiplied alpha.  Every output
pixel inside the posed part therefore gets a colour: no holes.  The silhouette
is the part's own (antialiased) alpha carried through the bilinear sample.

Where the posed part folds over itself, the triangle drawn last wins; the
pipeline draws triangles in order of their rest position along the bone chain,
so nearer the chain's tip lies on top (a folded hand covers its forearm).
"""
from __future__ import annotations

import math

import numpy as np

from ..data import Patch
from .raster import rasterize, sample_bilinear


def posed_box(points: np.ndarray, width: int, height: int) -> tuple[int, int, int, int]:
    x0 = max(int(math.floor(points[:, 0].min())) - 1, 0)
    y0 = max(int(math.floor(points[:, 1].min())) - 1, 0)
    x1 = min(int(math.ceil(points[:, 0].max())) + 1, width)
    y1 = min(int(math.ceil(points[:, 1].max())) + 1, height)
    return x0, y0, max(x1, x0), max(y1, y0)


class MeshWarper:
    name = "mesh"

    def warp(self, part: Patch, rest: np.ndarray, posed: np.ndarray, triangles: np.ndarray,
             order: np.ndarray, canvas: tuple[int, int]) -> Patch:
        """Posed pixels of ``part`` for mesh vertices moved from ``rest`` to ``posed``."""
        height, width = canvas
        box = posed_box(posed, width, height)
        coords, hit = rasterize(posed, triangles, order, rest, box)
        pixels = sample_bilinear(part.pixels, (part.x, part.y), coords, hit)
        return Patch(pixels, box[0], box[1])
