"""Select by the layer's own opacity: ``{"op": ..., "alpha": threshold}``.

Pixels whose alpha is at least ``threshold`` (0 < threshold <= 1) are selected,
and so is their antialiased fringe: pixels with some alpha that touch a selected
pixel.  Usually combined with a lasso by ``intersect``.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..errors import PosecoreError
from ..pixels import window_of
from ..spec import number


class AlphaSource:
    name = "alpha"

    def parse(self, raw, where, base_dir):
        t = number(raw, where)
        if not 0.0 < t <= 1.0:
            raise PosecoreError(f"{where}: alpha threshold must be in (0, 1], got {t:g}")
        return t

    def coverage(self, params, layer, where):
        h, w = layer.shape[:2]
        return self.coverage_in(params, layer, (0, 0, w, h), where)

    def coverage_in(self, params, layer, box, where):
        """The coverage of the window ``box`` alone (its layer pixels and a 1 px ring for the fringe)."""
        h, w = layer.shape[:2]
        x0, y0, x1, y1 = box
        px0, py0, px1, py1 = max(x0 - 1, 0), max(y0 - 1, 0), min(x1 + 1, w), min(y1 + 1, h)
        alpha = window_of(layer, py0, py1, px0, px1)[..., 3]
        core = alpha >= params
        fringe = ndimage.binary_dilation(core, iterations=1) & (alpha > 0)
        return (core | fringe)[y0 - py0:y1 - py0, x0 - px0:x1 - px0].astype(np.float32)
