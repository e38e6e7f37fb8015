"""Magic wand: ``{"op": ..., "wand": {"seed": [x, y], "tolerance": 0.1}}``.

Selects the 4-connected region around the seed pixel whose straight RGBA colour
differs from the seed's by at most ``tolerance`` in every channel (0..1 scale;
default 0.1).
"""
from __future__ import annotations

import numpy as np
from skimage.segmentation import flood

from ..errors import PosecoreError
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
        x, y = params["seed"]
        col, row = int(np.floor(x)), int(np.floor(y))
        if not (0 <= col < w and 0 <= row < h):
            raise PosecoreError(f"{where}.seed: ({x:g}, {y:g}) is outside the {w}x{h} image")
        alpha = layer[..., 3:4]
        straight = np.where(alpha > 0, layer[..., :3] / np.maximum(alpha, 1e-12), 0.0)
        rgba = np.concatenate([straight, alpha], axis=2)
        diff = np.abs(rgba - rgba[row, col]).max(axis=2)
        region = flood(diff, (row, col), tolerance=params["tolerance"] + 1e-6, connectivity=1)
        return region.astype(np.float32)
