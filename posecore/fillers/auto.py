"""``auto``: pick ``diffusion`` or ``exemplar`` by how textured the hole's surroundings are.

The rule (:func:`choose`):

1. The *ring* is the known pixels (outside ``avoid``) within ``RING`` = 6 px
   of the hole whose whole 3x3 neighbourhood is known and opaque
   (alpha >= 0.5).  Silhouette edges are therefore not counted as texture:
   only what lies inside the body is measured.
2. If the ring has fewer than ``MIN_RING`` = 32 pixels, there is no body to
   continue: ``diffusion``.
3. The colour gradient of a ring pixel is the largest, over R, G, B and A,
   Sobel gradient magnitude divided by 8 (a linear ramp of slope ``s`` per
   pixel measures ``s``; a hard step between 0 and 1 measures 0.5).  A pixel
   is an *edge* pixel when it measures above ``EDGE`` = 0.05.
4. If more than ``DENSITY`` = 10 % of the ring are edge pixels (line work,
   hatching, texture) the filler is ``exemplar``; otherwise (flat colour, soft
   shading) ``diffusion``.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from .diffusion import DiffusionFiller
from .exemplar import ExemplarFiller

RING = 6
MIN_RING = 32
EDGE = 0.05
DENSITY = 0.10


def texture_density(layer, hole, avoid):
    """Fraction of edge pixels in the opaque known ring around the hole.

    Parameters
    ----------
    layer : (H, W, 4) float ndarray
        Premultiplied RGBA; only pixels outside ``avoid`` are read.
    hole, avoid : (H, W) bool ndarray

    Returns
    -------
    density : float
        In [0, 1], or NaN when the ring has fewer than ``MIN_RING`` pixels.
    """
    avoid = np.asarray(avoid, bool) | np.asarray(hole, bool)
    square = np.ones((3, 3), bool)
    solid = ~avoid & (np.asarray(layer)[..., 3] >= 0.5)
    solid = ndimage.binary_erosion(solid, square, border_value=0)
    near = ndimage.binary_dilation(hole, iterations=RING)
    ring = near & solid
    if ring.sum() < MIN_RING:
        return float("nan")
    img = np.where((~avoid)[..., None], np.asarray(layer, np.float64), 0.0)
    g = np.zeros(hole.shape)
    for ch in range(4):
        gx = ndimage.sobel(img[..., ch], axis=1)
        gy = ndimage.sobel(img[..., ch], axis=0)
        g = np.maximum(g, np.hypot(gx, gy) / 8.0)
    return float((g[ring] > EDGE).mean())


def choose(layer, hole, avoid):
    """The name of the filler ``auto`` uses for this hole (see the module docstring).

    Returns
    -------
    str
        ``"diffusion"`` or ``"exemplar"``.
    """
    d = texture_density(layer, hole, avoid)
    return "exemplar" if d == d and d > DENSITY else "diffusion"


class AutoFiller:
    """Choose ``diffusion`` for flat surroundings and ``exemplar`` for textured ones."""

    name = "auto"

    def __init__(self):
        self._fillers = {"diffusion": DiffusionFiller(), "exemplar": ExemplarFiller()}

    def fill(self, layer, hole, avoid):
        """Fill ``hole`` with the filler :func:`choose` picks.

        Parameters
        ----------
        layer : (H, W, 4) float32 ndarray
            Premultiplied RGBA in [0, 1], the parts already taken off.
        hole : (H, W) bool ndarray
            The vacated area to fill.
        avoid : (H, W) bool ndarray
            Pixels never to sample (the parts' rest footprints, incl. the hole).

        Returns
        -------
        (H, W, 4) float32 ndarray
            ``layer`` with the hole filled; bit-identical outside the hole.
        """
        hole = np.asarray(hole, dtype=bool)
        if not hole.any():
            return np.array(layer, dtype=np.float32, copy=True)
        return self._fillers[choose(layer, hole, avoid)].fill(layer, hole, avoid)
