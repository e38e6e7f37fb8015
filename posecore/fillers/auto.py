"""``auto``: the default hole-filler, the one made for illustration.

``auto`` is the name a spec gets without a ``"fill"``; today it fills exactly as
:class:`~posecore.fillers.illustration.IllustrationFiller` (``illustration``): region
by region, continuing the ink lines across the hole, flat and shaded regions by a
harmonic fill of their own pixels and textured ones by patches of their own (see
:mod:`posecore.fillers.illustration`).  :func:`choose` names the filler used, so
that a later, smarter ``auto`` can pick among several without changing its callers.
"""
from __future__ import annotations

import numpy as np

from .illustration import IllustrationFiller


def choose(layer, hole, avoid):
    """The name of the filler ``auto`` uses for this hole (``"illustration"``)."""
    return "illustration"


class AutoFiller:
    """The default: fill as :func:`choose` picks (the ``illustration`` filler)."""

    name = "auto"

    def __init__(self):
        self._fillers = {"illustration": IllustrationFiller()}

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
