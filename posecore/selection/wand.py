"""Magic wand: ``{"op": ..., "wand": {"seed": [x, y], "tolerance": 0.1}}``.

Selects the 4-connected region around the seed pixel whose straight RGBA colour
differs from the seed's by at most ``tolerance`` in every channel (0..1 scale;
default 0.1).
"""
from __future__ import annotations

import numpy as np
from skimage.segmentation import flood

from ..errors import PosecoreError
from ..pixels import window_of
from ..spec import number, point

KEYS = {"seed", "tolerance"}


class WandSource:
    name = "wand"

    def parse(self, raw, where, base_dir):
        if not isinstance(raw, dict):
            raise PosecoreError(f"{where}: expected an object with 'seed' and 'tolerance'")
        unknown = sorted(set(raw) - KEYS)
        if unknown:
            raise PosecoreError(f"{where}: unknown key {unknown[0]!r} (allowed: seed, tolerance)")
        if "seed" not in raw:
            raise PosecoreError(f"{where}: missing key 'seed'")
        seed = point(raw["seed"], f"{where}.seed")
        tol = number(raw.get("tolerance", 0.1), f"{where}.tolerance")
        if not 0.0 <= tol <= 1.0:
            raise PosecoreError(f"{where}.tolerance: must be in [0, 1], got {tol:g}")
        return {"seed": list(seed), "tolerance": tol}

    def coverage(self, params, layer, where):
        h, w = layer.shape[:2]
        return self.coverage_in(params, layer, (0, 0, w, h), where)

    def coverage_in(self, params, layer, box, where):
        """The region's coverage of the window ``box``.  The flood runs on a window around the
        seed that grows until the region stays inside it (or the window is the canvas): the
        same region as a flood of the whole canvas, at the cost of the region's surroundings."""
        h, w = layer.shape[:2]
        x, y = params["seed"]
        col, row = int(np.floor(x)), int(np.floor(y))
        if not (0 <= col < w and 0 <= row < h):
            raise PosecoreError(f"{where}.seed: ({x:g}, {y:g}) is outside the {w}x{h} image")
        reach = FIRST_REACH
        while True:
            wx0, wy0 = max(col - reach, 0), max(row - reach, 0)
            wx1, wy1 = min(col + reach + 1, w), min(row + reach + 1, h)
            region = flood_region(window_of(layer, wy0, wy1, wx0, wx1), (row - wy0, col - wx0),
                                  params["tolerance"])
            open_sides = ((wy0 > 0 and region[0].any()) or (wy1 < h and region[-1].any())
                          or (wx0 > 0 and region[:, 0].any()) or (wx1 < w and region[:, -1].any()))
            if not open_sides:
                break
            reach *= 4
        x0, y0, x1, y1 = box
        out = np.zeros((y1 - y0, x1 - x0), np.float32)
        a0, b0, a1, b1 = max(y0, wy0), max(x0, wx0), min(y1, wy1), min(x1, wx1)
        if a1 > a0 and b1 > b0:
            out[a0 - y0:a1 - y0, b0 - x0:b1 - x0] = region[a0 - wy0:a1 - wy0, b0 - wx0:b1 - wx0]
        return out


#: the wand's first window reaches this far (px) around the seed
FIRST_REACH = 256


def flood_region(layer: np.ndarray, seed: tuple[int, int], tolerance: float) -> np.ndarray:
    """(h, w) bool: the 4-connected region around ``seed`` (row, column) whose straight RGBA
    differs from the seed's by at most ``tolerance`` in every channel."""
    alpha = layer[..., 3:4]
    straight = np.where(alpha > 0, layer[..., :3] / np.maximum(alpha, 1e-12), 0.0)
    rgba = np.concatenate([straight, alpha], axis=2)
    diff = np.abs(rgba - rgba[seed]).max(axis=2)
    return flood(diff, seed, tolerance=tolerance + 1e-6, connectivity=1)
