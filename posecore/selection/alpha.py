"""Select by the layer's own opacity: ``{"op": ..., "alpha": threshold}``.

Pixels whose alpha is at least ``threshold`` (0 < threshold <= 1) are selected,
and so is their antialiased fringe: pixels with some alpha that touch a selected
pixel.  Usually combined with a lasso by ``intersect``.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..errors import PosecoreError
from ..spec import number


class AlphaSource:
    name = "alpha"

    def parse(self, raw, where, base_dir):
        t = number(raw, where)
        if not 0.0 < t <= 1.0:
            raise PosecoreError(f"{where}: alpha threshold must be in (0, 1], got {t:g}")
        return t

    def coverage(self, params, layer, where):
        alpha = layer[..., 3]
        core = alpha >= params
        fringe = ndimage.binary_dilation(core, iterations=1) & (alpha > 0)
        return (core | fringe).astype(np.float32)
