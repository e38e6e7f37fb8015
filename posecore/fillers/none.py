"""``none``: leave the vacated area transparent."""
from __future__ import annotations

import numpy as np

from .base import FillerBase


class NoneFiller(FillerBase):
    """Leave the hole empty: every hole pixel becomes (0, 0, 0, 0); ``avoid`` is not needed."""

    name = "none"

    def fill_hole(self, layer, hole, avoid):
        return np.zeros_like(layer)
