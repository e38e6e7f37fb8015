"""``harmonic``: harmonic coordinates by linear finite elements (the default solver).

The cage interior is meshed with a quality conforming Delaunay triangulation
(Shewchuk's Triangle: minimum angle 30 degrees; maximum triangle area scaled to
the cage's area, so a part gets ~``TARGET_TRIANGLES`` triangles whatever its pixel
size), in the cage's own floor-origin frame so a window of the canvas gets the same
mesh.  The cotangent-Laplace problem is solved by libigl (``igl.harmonic``: one
sparse Cholesky factorisation, all cage vertices as the columns of one right-hand
side).  Boundary values are the piecewise-linear hat functions of :mod:`.boundary`.

Because linear functions are discretely harmonic under the cotangent Laplacian,
the result has exact linear precision (``sum_i g_i C_i = p`` at every mesh vertex,
up to round-off) and partition of unity; on a Delaunay mesh the Laplacian is an
M-matrix, so ``g_i >= 0``.
"""
from __future__ import annotations

import numpy as np
import igl
import triangle as tr

from ..data import Cage, Weights
from ..errors import PosecoreError
from ..geometry import polygon_area
from .boundary import boundary_values

TARGET_TRIANGLES = 4000
MIN_AREA = 1.0


def triangulate(polygon: np.ndarray, max_area: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quality mesh of a simple polygon: vertices, triangles and a boundary flag per vertex."""
    polygon = np.asarray(polygon, np.float64)
    k = len(polygon)
    # Mesh in coordinates relative to the cage's own corner, rounded far below a pixel: the
    # same cage placed at another whole-pixel offset (a window of the canvas, as the adapters
    # and the windowed pipeline use) then gets exactly the same mesh, shifted.
    # column by column: numpy 2.4's min along axis 0 of an (N, 2) array is 10-100x slower
    origin = np.floor(np.array([polygon[:, 0].min(), polygon[:, 1].min()]))
    local = np.round(polygon - origin, 9)
    if max_area is None:
        max_area = max(abs(polygon_area(local)) / TARGET_TRIANGLES, MIN_AREA)
    segments = np.column_stack([np.arange(k), (np.arange(k) + 1) % k])
    mesh = tr.triangulate({"vertices": local, "segments": segments}, f"pq30Da{max_area:.6f}Q")
    if "triangles" not in mesh or len(mesh["triangles"]) == 0:
        raise PosecoreError("cannot mesh the cage interior (degenerate cage)")
    points = mesh["vertices"] + origin
    boundary = mesh["vertex_markers"].ravel() == 1
    return points, mesh["triangles"].astype(np.int32), boundary


def solve_harmonic(points: np.ndarray, triangles: np.ndarray, boundary: np.ndarray,
                   boundary_data: np.ndarray) -> np.ndarray:
    """Harmonic extension of ``boundary_data`` (nB, K) given on the ``boundary`` vertices.

    libigl's ``igl.harmonic`` (cotangent Laplacian, Dirichlet conditions, one sparse
    Cholesky factorisation of the interior block, all K columns solved together).
    A maintained solver replaced posecore's own compiled nested-dissection Cholesky,
    which was no faster (``posecore bench --only weights-igl`` keeps the comparison).
    """
    points = np.ascontiguousarray(points, np.float64)
    boundary = np.asarray(boundary, bool)
    boundary_data = np.ascontiguousarray(boundary_data, np.float64)
    if boundary.all():
        return boundary_data.copy()
    fixed = np.flatnonzero(boundary).astype(np.int64)
    values = igl.harmonic(points, np.ascontiguousarray(triangles, np.int64), fixed, boundary_data, 1)
    values = np.asarray(values, np.float64).reshape(len(points), boundary_data.shape[1])
    if not np.isfinite(values).all():  # pragma: no cover - needs a degenerate mesh
        raise PosecoreError("cannot solve the harmonic coordinates (degenerate cage mesh)")
    values[boundary] = boundary_data
    return values


class HarmonicSolver:
    """Harmonic coordinates by FEM on a quality triangulation of the cage interior."""

    name = "harmonic"

    def solve(self, cage: Cage, max_area: float | None = None) -> Weights:
        points, triangles, boundary = triangulate(cage.vertices, max_area)
        bvals = boundary_values(points[boundary], cage.vertices)
        values = solve_harmonic(points, triangles, boundary, bvals)
        return Weights(points=points, triangles=triangles, values=values, solver=self.name)
