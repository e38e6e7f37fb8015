"""What a strategy of each hook family looks like (for plugin authors and type checkers).

Every strategy has a ``name`` (unique in its family).  Pixels are float32
(H, W, 4) premultiplied RGBA in [0, 1]; coordinates are image pixels, y down.
posecore checks each strategy against its family's Protocol when it registers
(a missing method is an error naming the plugin) and checks what its methods
return (:mod:`posecore.contract`).  The guide: ``docs/plugins.md``.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Protocol, TypeVar, Union

import numpy as np

from .data import Cage, Patch, Selection, Weights
from .document import Document
from .limits import Limits


class SelectionSource(Protocol):
    """A selection source: the key of a selection entry, ``{"op": "add", "<name>": params}``."""

    name: str

    def parse(self, raw: Any, where: str, base_dir: Path) -> Any:
        """Validate the entry's value (raise PosecoreError naming ``where``); return params."""

    def coverage(self, params: Any, layer: np.ndarray, where: str) -> np.ndarray:
        """(H, W) float32 coverage in [0, 1] on the layer's canvas."""


class CageGenerator(Protocol):
    """A cage generator (spec key ``cage_generator``): bones + selection -> a cage
    (:meth:`build`), posed bones -> posed cage (:meth:`deform`); see ``posecore.CageBase``."""

    name: str

    def build(self, bones: np.ndarray, selection: Selection) -> Cage:
        """A simple cage polygon containing the selection, hung off the (n, 2) rest bones."""

    def deform(self, cage: Cage, bones: np.ndarray, pose: np.ndarray, mode: str,
               joint_rule: str) -> np.ndarray:
        """(K, 2) posed cage vertices for mode ``natural`` or ``translate``; ``joint_rule``
        (``moved`` or ``neighbours``) comes from the spec.  :class:`posecore.cages.CageBase`
        provides it from the cage's owners / frames / local coordinates."""


class WeightSolver(Protocol):
    """A weight solver (spec key ``solver``): cage -> mesh with per-vertex cage coordinates."""

    name: str

    def solve(self, cage: Cage) -> Weights:
        """Cage coordinates on a mesh covering the cage interior."""


class Warper(Protocol):
    """A warper (spec key ``warper``): part pixels + rest / posed mesh -> posed pixels."""

    name: str

    def warp(self, part: Patch, rest: np.ndarray, posed: np.ndarray, triangles: np.ndarray,
             order: np.ndarray, canvas: tuple[int, int]) -> Patch:
        """The part's pixels with mesh vertices moved from ``rest`` to ``posed`` (M, 2);
        triangles drawn in ``order`` (later on top); the result clipped to ``canvas`` (H, W)."""


class HoleFiller(Protocol):
    """A hole-filler (spec key ``fill``): fills the area a part moved away from; see
    ``posecore.FillerBase``."""

    name: str

    def fill(self, layer: np.ndarray, hole: np.ndarray, avoid: np.ndarray) -> np.ndarray:
        """``layer`` with the ``hole`` (bool) filled; never sample ``avoid`` (bool).
        Only the hole's pixels of the result are used.  :class:`posecore.FillerBase` provides
        it around a ``fill_hole`` of the filler's own."""


class ImageFormat(Protocol):
    """An image format: reads and writes files by their extension; see ``posecore.FormatBase``."""

    name: str
    extensions: tuple[str, ...]
    can_read: bool = True     # (attributes with a value here are optional)
    can_write: bool = True
    layered: bool = False     # True: write() gets the whole layer stack; else the flat composite

    def read(self, path: Path, limits: Limits) -> Document: ...

    def write(self, path: Path, document: Document) -> None:
        """Write exactly to ``path`` (posecore handles the temp file and rename)."""


S = TypeVar("S", contravariant=True)
#: what a hook receives: call it with each strategy of the family (``register(MyFiller())``)
Register = Callable[[S], None]
Strategy = Union[SelectionSource, CageGenerator, WeightSolver, Warper, HoleFiller, ImageFormat]

#: each family's Protocol, in the pipeline's order (the names of posecore.plugins.FAMILIES)
PROTOCOLS: dict[str, type] = {
    "selection_sources": SelectionSource,
    "cage_generators": CageGenerator,
    "weight_solvers": WeightSolver,
    "warpers": Warper,
    "hole_fillers": HoleFiller,
    "image_formats": ImageFormat,
}
