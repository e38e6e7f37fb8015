"""The small frozen records passed between pipeline stages.

Coordinates are image pixels, origin at the top-left corner of the image, y
down; pixel ``(col, row)`` covers ``[col, col+1) x [row, row+1)`` so its centre
is at ``(col + 0.5, row + 0.5)``.  Pixel arrays are ``float32`` ``(H, W, 4)``
RGBA with **premultiplied** alpha in ``[0, 1]`` unless a name says ``straight``.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .errors import PosecoreError

if TYPE_CHECKING:  # the Protocol of :attr:`Rig.generator`
    from .strategies import CageGenerator


@dataclass(frozen=True)
class Cage:
    """A cage polygon and how each vertex hangs off the bone chain.

    Attributes
    ----------
    vertices : (K, 2) float array
        Rest positions of a simple polygon, in order around it.
    owners : (K,) int array
        Index of the joint (joint frame) or bone (bone frame) that owns each vertex.
    frames : (K,) int array
        0 for a joint frame, 1 for a bone frame (see :mod:`posecore.cages.frames`).
    local : (K, 2) float array
        Each vertex in its owner's frame: ``vertex = origin + u * tangent + v * normal``.
    extra : (K,) bool array
        True for vertices added beyond the paper's 3 + 3 + 2(n-2) rule (push-outs).
    generator : str
        Name of the cage generator that built it.
    """

    vertices: np.ndarray
    owners: np.ndarray
    frames: np.ndarray
    local: np.ndarray
    extra: np.ndarray
    generator: str


@dataclass(frozen=True)
class Weights:
    """Generalised barycentric coordinates of the cage, sampled on a mesh.

    ``points = values @ cage.vertices`` holds at every mesh vertex (linear precision).
    Memory is O(mesh vertices x cage vertices), never O(pixels x cage vertices).

    Attributes
    ----------
    points : (M, 2) float array, rest positions of the mesh vertices.
    triangles : (T, 3) int32 array, counter-clockwise or not; warpers must not care.
    values : (M, K) float array, row i holds g_1..g_K at points[i].
    solver : str, name of the weight solver that produced them.
    """

    points: np.ndarray
    triangles: np.ndarray
    values: np.ndarray
    solver: str

    def deform(self, cage_vertices: np.ndarray) -> np.ndarray:
        """Mesh vertex positions for a moved cage: ``p' = sum_i g_i(p) C'_i``."""
        return self.values @ np.asarray(cage_vertices, dtype=np.float64)


@dataclass(frozen=True)
class Selection:
    """A soft selection: coverage in [0, 1] per pixel of the layer.

    ``box`` ``(x0, y0, x1, y1)``, when given, holds every selected pixel: the coverage is zero
    outside it, so the work on a selection (:meth:`bbox`, the pipeline's windows) is the box's,
    not the canvas's.  :meth:`placed` makes one from a window's coverage without writing the
    canvas-sized zeros (they stay untouched memory).
    """

    coverage: np.ndarray  # (H, W) float32
    box: tuple[int, int, int, int] | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return self.coverage.shape

    def bbox(self) -> tuple[int, int, int, int] | None:
        """``(x0, y0, x1, y1)`` of selected pixels (exclusive end), or None when empty."""
        return nonzero_box(self.coverage, self.box)

    @classmethod
    def placed(cls, local: np.ndarray, x0: int, y0: int, shape: tuple[int, int]) -> "Selection":
        """The selection whose coverage is ``local`` at column ``x0``, row ``y0`` of a ``shape``
        canvas and zero elsewhere; its :attr:`box` is the selected pixels' own."""
        local = np.asarray(local, np.float32)
        coverage = np.zeros(shape, np.float32)
        box = nonzero_box(local)
        if box is None:
            return cls(coverage, (0, 0, 0, 0))
        bx0, by0, bx1, by1 = box
        coverage[y0 + by0:y0 + by1, x0 + bx0:x0 + bx1] = local[by0:by1, bx0:bx1]
        return cls(coverage, (x0 + bx0, y0 + by0, x0 + bx1, y0 + by1))


def nonzero_box(values: np.ndarray, within: tuple[int, int, int, int] | None = None
                ) -> tuple[int, int, int, int] | None:
    """``(x0, y0, x1, y1)`` of the nonzero entries of a 2-D array (searched ``within`` that box
    only, when given), or None when there is none."""
    x0, y0, x1, y1 = within if within is not None else (0, 0, values.shape[1], values.shape[0])
    v = values[y0:y1, x0:x1]
    rows = np.flatnonzero(v.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(v.any(axis=0))
    return x0 + int(cols[0]), y0 + int(rows[0]), x0 + int(cols[-1]) + 1, y0 + int(rows[-1]) + 1


@dataclass(frozen=True)
class Patch:
    """Pixels placed on a canvas: ``pixels`` starts at column ``x``, row ``y``."""

    pixels: np.ndarray  # (h, w, 4) float32 premultiplied
    x: int
    y: int


@dataclass(frozen=True)
class Rig:
    """Everything expensive about one part, built once and posed many times.

    Attributes
    ----------
    name : part name.
    bones : (n, 2) rest joints, root first.
    selection : the part's soft selection on its layer.
    part : the part's own pixels (layer x coverage), cropped to the cage's box.
    cage : the rest cage.
    weights : cage coordinates on the cage's mesh.
    generator : the cage generator (to pose the cage).
    joint_rule : which cage vertices a moved joint rebuilds (``"moved"`` or ``"neighbours"``;
        the spec's, :attr:`posecore.Spec.joint_rule`).
    draw_order : order in which warpers draw the mesh's triangles (later on top).
    seam : (H, W) bool, of the pixels the root seam keeps with the body
        (:func:`posecore.selection.leave_root_seam`) those a hole-filler must not read as
        drawn (:func:`posecore.selection.cut_art`, :func:`posecore.compose.compose`); None
        when there are none.
    """

    name: str
    bones: np.ndarray
    selection: Selection
    part: Patch
    cage: Cage
    weights: Weights
    generator: "CageGenerator" = field(repr=False)
    joint_rule: str
    draw_order: np.ndarray | None = field(default=None, repr=False)
    seam: np.ndarray | None = field(default=None, repr=False)

    def pose_cage(self, joints: np.ndarray, mode: str = "natural",
                  cage: np.ndarray | None = None, where: str | None = None) -> np.ndarray:
        """Posed cage vertices for new joint positions (cheap: no solve).

        Mode ``cage`` takes ``cage`` as the posed cage: it must have as many vertices as the
        rig's cage (the one place this is checked; ``where`` names the field in the error).
        """
        if mode == "cage":
            got = 0 if cage is None else len(cage)
            if got != len(self.cage.vertices):
                raise PosecoreError(f"{where or self.name}: mode 'cage' needs {len(self.cage.vertices)} "
                                    f"cage vertices (as many as the generated cage), got {got}")
            return np.asarray(cage, dtype=np.float64)
        return self.generator.deform(self.cage, self.bones, np.asarray(joints, np.float64),
                                     mode, joint_rule=self.joint_rule)


@dataclass(frozen=True)
class PixelFormat:
    """How a file stored its pixels, so the output can store them the same way.

    dtype is one of ``uint8``, ``uint16``, ``half``, ``float``; channels 1-4;
    ``alpha`` says whether the last channel is alpha.
    """

    dtype: str = "uint8"
    channels: int = 4
    alpha: bool = True
