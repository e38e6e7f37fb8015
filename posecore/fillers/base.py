"""The base class of hole-fillers: the contract every filler keeps, in one place.

A filler that subclasses :class:`FillerBase` writes :meth:`~FillerBase.fill_hole` (and,
to work on less than the whole layer, :meth:`~FillerBase.box`); the base class

* takes the inputs as float32 / bool arrays and adds the hole to ``avoid``,
* returns a copy of the layer at once when the hole is empty,
* hands :meth:`fill_hole` the crop :meth:`box` chooses (default: the whole layer),
* writes back only the hole's pixels, so the result is bit-identical outside the hole
  whatever ``fill_hole`` returns there.
"""
from __future__ import annotations

import numpy as np


class FillerBase:
    """What every hole-filler shares (see the module docstring); subclasses set ``name``."""

    name: str = ""

    def fill(self, layer, hole, avoid) -> np.ndarray:
        """``layer`` with ``hole`` filled, no pixel of ``avoid`` read.

        Parameters
        ----------
        layer : (H, W, 4) float32 ndarray
            Premultiplied RGBA in [0, 1], the parts already taken off.
        hole : (H, W) bool ndarray
            The vacated area to fill.
        avoid : (H, W) bool ndarray
            Pixels never to sample (the parts' rest footprints).

        Returns
        -------
        (H, W, 4) float32 ndarray
            ``layer`` with the hole filled; bit-identical outside the hole.
        """
        layer = np.asarray(layer, dtype=np.float32)
        hole = np.asarray(hole, dtype=bool)
        avoid = np.asarray(avoid, dtype=bool) | hole
        out = layer.copy()
        if not hole.any():
            return out
        box = self.box(hole, avoid)
        filled = np.asarray(self.fill_hole(layer[box], hole[box], avoid[box]), dtype=np.float32)
        sub = out[box]
        sub[hole[box]] = filled[hole[box]]
        return out

    def box(self, hole: np.ndarray, avoid: np.ndarray) -> tuple[slice, slice]:
        """The crop of the layer :meth:`fill_hole` works on (default: all of it)."""
        return (slice(None), slice(None))

    def fill_hole(self, layer: np.ndarray, hole: np.ndarray, avoid: np.ndarray) -> np.ndarray:
        """The crop with its hole filled (only the hole's pixels are used); ``avoid`` holds the hole."""
        raise NotImplementedError(f"hole filler {self.name!r} does not implement fill_hole()")
