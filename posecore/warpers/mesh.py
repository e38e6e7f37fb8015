"""``mesh``: the backward-mapping warper (default).

The posed mesh is rasterised once per frame into a per-pixel source map: for every output
pixel inside it, the rest position, interpolated barycentrically from the triangle's rest
vertices (:func:`~posecore.warpers.maps.source_map`).  The part is then sampled there
bilinearly, in premultiplied alpha (:func:`~posecore.warpers.maps.sample_map`): by the C
sampler of ``posecore.warpers._mapfill`` (AVX2, one thread), whose samples are bitwise those
of OpenCV's ``remap``, or by ``remap`` itself where the extension does not run.  Every output
pixel inside the posed part therefore gets a colour: no holes.  The silhouette is the part's own (antialiased) alpha
carried through the bilinear sample.

Where the posed part folds over itself, the triangle drawn last wins; the pipeline draws
triangles in order of their rest position along the bone chain, so nearer the chain's tip
lies on top (a folded hand covers its forearm).

:func:`warp_reference` is the first implementation (per-pixel barycentrics and a numba
bilinear sampler), kept as the reference the tests hold the fast path to.
"""
from __future__ import annotations

import math

import numpy as np

from ..data import Patch
from .maps import fill_source_map, sample_map, scratch_map
from .raster import extent, rasterize, sample_bilinear


def posed_box(points: np.ndarray, width: int, height: int) -> tuple[int, int, int, int]:
    """The canvas pixels ``(x0, y0, x1, y1)`` (end exclusive) the posed ``points`` can reach."""
    points = np.asarray(points)
    fast = points.dtype == np.float64 and points.ndim == 2 and points.shape[1:] == (2,)
    lo_x, lo_y, hi_x, hi_y = extent(points) if fast else (math.nan,) * 4  # one compiled pass
    if not math.isfinite(lo_x + lo_y + hi_x + hi_y):  # empty, not finite or not float64
        lo_x, lo_y = points[:, 0].min(), points[:, 1].min()
        hi_x, hi_y = points[:, 0].max(), points[:, 1].max()
    x0 = max(int(math.floor(lo_x)) - 1, 0)
    y0 = max(int(math.floor(lo_y)) - 1, 0)
    x1 = min(int(math.ceil(hi_x)) + 1, width)
    y1 = min(int(math.ceil(hi_y)) + 1, height)
    return x0, y0, max(x1, x0), max(y1, y0)


class MeshWarper:
    name = "mesh"

    def warp(self, part: Patch, rest: np.ndarray, posed: np.ndarray, triangles: np.ndarray,
             order: np.ndarray, canvas: tuple[int, int]) -> Patch:
        """Posed pixels of ``part`` for mesh vertices moved from ``rest`` to ``posed``."""
        height, width = canvas
        box = posed_box(posed, width, height)
        buf = scratch_map(box[3] - box[1], box[2] - box[0])
        where = fill_source_map(posed, triangles, order, rest, box, (part.x, part.y), buf)
        return Patch(sample_map(part.pixels, where), box[0], box[1])


def warp_reference(part: Patch, rest: np.ndarray, posed: np.ndarray, triangles: np.ndarray,
                   order: np.ndarray, canvas: tuple[int, int]) -> Patch:
    """:meth:`MeshWarper.warp` the first way: per-pixel barycentrics, numba bilinear sampler."""
    height, width = canvas
    box = posed_box(posed, width, height)
    coords, hit = rasterize(posed, triangles, order, rest, box)
    return Patch(sample_bilinear(part.pixels, (part.x, part.y), coords, hit), box[0], box[1])
