"""Hole-fillers: fill the area a moved part vacated on its layer.

Each filler is a strategy of the ``hole_fillers`` family, chosen by the spec's
top-level ``"fill"`` (default ``auto``)::

    filler.fill(layer, hole, avoid) -> (H, W, 4) float32

``layer`` is the premultiplied float32 RGBA layer with the moved parts taken
off, ``hole`` the vacated area, ``avoid`` the parts' rest footprints (incl. the
hole) whose pixels are never read.

Built-ins:

``none``
    The hole stays transparent (:mod:`.none`).
``diffusion``
    Weighted harmonic fill, one sparse solve per quantity (:mod:`.diffusion`).
``exemplar``
    PatchMatch synthesis, coarse to fine with voting (:mod:`.exemplar`).
``auto``
    ``exemplar`` when the opaque ring around the hole is textured, else
    ``diffusion`` (:mod:`.auto`).

Rules every built-in filler obeys: only hole pixels change (bit-identical
elsewhere); no pixel of ``avoid`` is read; alpha is filled as well as colour
by the silhouette rule of :mod:`.coverage` (where the part stuck out over
empty background the hole becomes transparent again, where it lay over the
body it becomes opaque; colour comes only from opaque neighbours, in straight
space).
"""
from .auto import AutoFiller, choose
from .diffusion import DiffusionFiller
from .exemplar import ExemplarFiller
from .none import NoneFiller

__all__ = ["AutoFiller", "DiffusionFiller", "ExemplarFiller", "NoneFiller", "choose"]
