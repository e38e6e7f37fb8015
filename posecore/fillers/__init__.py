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
``illustration``
    Region by region: ink lines and colour edges continued across the hole,
    each region filled from itself, harmonic or by patches (:mod:`.illustration`,
    :mod:`.regions`, :mod:`.strokes`).
``auto``
    The default: today exactly ``illustration`` (:mod:`.auto`).

Rules every built-in filler obeys: only hole pixels change (bit-identical
elsewhere); no pixel of ``avoid`` is read; where the part stuck out over empty
background the hole becomes transparent again, where it lay over the body it
becomes opaque (``diffusion`` and ``exemplar`` by the silhouette rule of
:mod:`.coverage`, ``illustration`` by its clear and opaque regions); colour
is filled in straight space.
"""
from .auto import AutoFiller, choose
from .diffusion import DiffusionFiller
from .exemplar import ExemplarFiller
from .illustration import IllustrationFiller
from .none import NoneFiller

__all__ = ["AutoFiller", "DiffusionFiller", "ExemplarFiller", "IllustrationFiller", "NoneFiller",
           "choose"]
