"""``forward``: the paper's forward mapping, kept as the reference whose holes tests count.

Each source pixel of the part is moved to its posed position (rounded to the
nearest pixel) and written there; where the part is stretched or turned some
output pixels receive no source pixel and stay empty (colour drop-outs).
"""
from __future__ import annotations

import numpy as np

from ..data import Patch
from .mesh import posed_box
from .raster import rasterize


class ForwardWarper:
    name = "forward"

    def warp(self, part: Patch, rest: np.ndarray, posed: np.ndarray, triangles: np.ndarray,
             order: np.ndarray, canvas: tuple[int, int]) -> Patch:
        height, width = canvas
        h, w = part.pixels.shape[:2]
        dest, hit = rasterize(rest, triangles, order, posed, (part.x, part.y, part.x + w, part.y + h))
        box = posed_box(posed, width, height)
        out = np.zeros((box[3] - box[1], box[2] - box[0], 4), np.float32)
        take = hit & (part.pixels[..., 3] > 0)
        rr, cc = np.nonzero(take)
        dx = np.floor(dest[rr, cc, 0]).astype(np.int64) - box[0]
        dy = np.floor(dest[rr, cc, 1]).astype(np.int64) - box[1]
        ok = (dx >= 0) & (dx < out.shape[1]) & (dy >= 0) & (dy < out.shape[0])
        out[dy[ok], dx[ok]] = part.pixels[rr[ok], cc[ok]]
        return Patch(out, box[0], box[1])
