"""``auto``: the default hole-filler, the one made for illustration.

``auto`` is the name a spec gets without a ``"fill"``; today it fills exactly as
:class:`~posecore.fillers.illustration.IllustrationFiller` (``illustration``): region
by region, continuing the ink lines across the hole, flat and shaded regions by a
harmonic fill of their own pixels and textured ones by patches of their own (see
:mod:`posecore.fillers.illustration`).  :func:`choose` names the filler used, so
that a later, smarter ``auto`` can pick among several without changing its callers.
"""
from __future__ import annotations

from .base import FillerBase
from .illustration import IllustrationFiller


def choose(layer, hole, avoid):
    """The name of the filler ``auto`` uses for this hole (``"illustration"``)."""
    return "illustration"


class AutoFiller(FillerBase):
    """The default: fill as :func:`choose` picks (the ``illustration`` filler)."""

    name = "auto"

    def __init__(self):
        self._fillers = {"illustration": IllustrationFiller()}

    def fill_hole(self, layer, hole, avoid):
        """Fill as the filler :func:`choose` picks (after :class:`~posecore.fillers.base.FillerBase`'s checks)."""
        return self._fillers[choose(layer, hole, avoid)].fill(layer, hole, avoid)
