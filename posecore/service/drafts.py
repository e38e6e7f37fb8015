"""Drafts: preview frames at 1/k of the layer's resolution while the user drags.

An application showing the layer zoomed out (say at 35 %) draws a full-resolution frame at a
third of its pixels.  A preview request's ``step`` k asks for the frame at 1/k instead: the part
is warped at 1/k (:func:`reduce`, a k x k box filter of premultiplied pixels, on a grid aligned
to multiples of k in layer coordinates) and composed over what the parts left of the layer at
1/k too, so the warp, the composition, the shared memory and the application's drawing all
move k² times fewer pixels.  The frame after the drag is full resolution again.
"""
from __future__ import annotations

import numpy as np

from ..data import Patch


def reduce(pixels: np.ndarray, origin, k: int):
    """``pixels`` (placed at layer ``origin``) at 1/k: ``(reduced, (x, y))`` where reduced pixel
    (i, j) covers layer pixels ``[k (x + j), k (x + j + 1))`` x ``[k (y + i), ...)``; pixels
    outside ``pixels`` count as transparent."""
    if k == 1:
        return np.ascontiguousarray(pixels, np.float32), (int(origin[0]), int(origin[1]))
    x, y = int(origin[0]), int(origin[1])
    ex, ey = x % k, y % k  # start on multiples of k so that every draft lines up with the layer
    h, w = pixels.shape[0] + ey, pixels.shape[1] + ex
    H, W = -(-h // k) * k, -(-w // k) * k
    if (ex, ey, H, W) == (0, 0) + pixels.shape[:2]:
        padded = np.asarray(pixels, np.float32)
    else:
        padded = np.zeros((H, W) + pixels.shape[2:], np.float32)
        padded[ey:ey + pixels.shape[0], ex:ex + pixels.shape[1]] = pixels
    out = np.zeros((H // k, W // k) + pixels.shape[2:], np.float32)
    for dy in range(k):  # k² strided sums of the reduced size (a reshaped mean is ~20x slower)
        for dx in range(k):
            out += padded[dy::k, dx::k]
    out *= np.float32(1.0 / (k * k))
    return out, ((x - ex) // k, (y - ey) // k)


def align(rect, k: int):
    """``rect`` (x, y, w, h) grown to multiples of k: ``(layer rect, reduced rect)``."""
    x0, y0 = rect[0] // k * k, rect[1] // k * k
    x1, y1 = -(-(rect[0] + rect[2]) // k) * k, -(-(rect[1] + rect[3]) // k) * k
    return (x0, y0, x1 - x0, y1 - y0), (x0 // k, y0 // k, (x1 - x0) // k, (y1 - y0) // k)


class Reductions:
    """The rigs' parts at 1/k, cached while the same rig is dragged."""

    def __init__(self, keep: int = 16):
        self._cache: dict = {}
        self._keep = keep

    def part(self, rig, k: int) -> Patch:
        key = (id(rig), k)
        cached = self._cache.get(key)
        if cached is None or cached[0] is not rig:
            px, origin = reduce(rig.part.pixels, (rig.part.x, rig.part.y), k)
            cached = self._cache[key] = (rig, Patch(px, origin[0], origin[1]))
            if len(self._cache) > self._keep:
                self._cache.pop(next(iter(self._cache)))
        return cached[1]
