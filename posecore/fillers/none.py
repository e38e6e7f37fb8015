"""``none``: leave the vacated area transparent."""
from __future__ import annotations

import numpy as np


class NoneFiller:
    """Leave the hole empty: every hole pixel becomes (0, 0, 0, 0)."""

    name = "none"

    def fill(self, layer, hole, avoid):
        """Clear ``hole`` of ``layer`` (``avoid`` is not needed).

        Parameters
        ----------
        layer : (H, W, 4) float32 ndarray
            Premultiplied RGBA, the parts already taken off.
        hole : (H, W) bool ndarray
            The vacated area.
        avoid : (H, W) bool ndarray
            Unused.

        Returns
        -------
        (H, W, 4) float32 ndarray
            ``layer`` with the hole transparent; bit-identical elsewhere.
        """
        out = np.array(layer, dtype=np.float32, copy=True)
        out[np.asarray(hole, dtype=bool)] = 0.0
        return out
