"""Weights: the harmonic solve against the paper's per-vertex grid solve and libigl."""
from __future__ import annotations

import math

import numpy as np

from .common import as_cage, blob_cage, interleaved, record


def paper_grid_solver(cage: np.ndarray, rtol: float = 1e-6, columns: int | None = None):
    """The paper's method: 5-point Laplacian on the pixel grid, one CG solve per cage vertex.

    Unknowns are the pixel centres inside the cage; their outside 4-neighbours carry
    the boundary value of their nearest point on the cage (the paper's Dirichlet ring).

    Returns a callable running setup + ``columns`` of the K per-vertex solves (all when
    None) and the number of unknowns.  scipy's CG (compiled sparse mat-vec, vectorised
    vector updates) to ``rtol`` relative residual, started from zero.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import cg

    from posecore.geometry import points_in_polygon
    from posecore.solvers.boundary import boundary_values

    def grid_system(cage):
        """Pixel centres of the cage's box, those inside, and their outside 4-neighbours."""
        x0, y0 = np.floor(cage.min(axis=0)) - 1
        x1, y1 = np.ceil(cage.max(axis=0)) + 2
        gx, gy = np.meshgrid(np.arange(x0, x1) + 0.5, np.arange(y0, y1) + 0.5)
        h, w = gx.shape
        pts = np.column_stack([gx.ravel(), gy.ravel()])
        inside = points_in_polygon(pts, cage).reshape(h, w)
        ring = np.zeros_like(inside)
        ring[1:] |= inside[:-1]
        ring[:-1] |= inside[1:]
        ring[:, 1:] |= inside[:, :-1]
        ring[:, :-1] |= inside[:, 1:]
        ring &= ~inside
        return pts, inside, ring, (h, w)

    def run():
        pts, inside, ring, (h, w) = grid_system(cage)
        unknown = np.flatnonzero(inside.ravel())
        uidx = -np.ones(h * w, np.int64)
        uidx[unknown] = np.arange(len(unknown))
        ring_flat = np.flatnonzero(ring.ravel())
        known = -np.ones(h * w, np.int64)
        known[ring_flat] = np.arange(len(ring_flat))
        g_ring = boundary_values(pts[ring_flat], cage)
        r, c = np.divmod(unknown, w)
        rows, cols = [np.arange(len(unknown))], [np.arange(len(unknown))]
        vals = [np.full(len(unknown), 4.0)]
        brow, bcol = [], []
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            nb = (r + dr) * w + (c + dc)
            isu = uidx[nb] >= 0
            rows.append(np.flatnonzero(isu))
            cols.append(uidx[nb[isu]])
            vals.append(np.full(int(isu.sum()), -1.0))
            brow.append(np.flatnonzero(~isu))
            bcol.append(known[nb[~isu]])
        n = len(unknown)
        A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
        brow, bcol = np.concatenate(brow), np.concatenate(bcol)
        B = sp.csr_matrix((np.ones(len(brow)), (brow, bcol)), shape=(n, len(ring_flat)))
        k = len(cage) if columns is None else min(columns, len(cage))
        out = np.empty((n, k))
        for j in range(k):  # one solve per cage vertex, as the paper does
            b = B @ g_ring[:, j]
            out[:, j], info = cg(A, b, rtol=rtol, atol=0.0, maxiter=20 * int(math.sqrt(n)) + 1000)
        return out

    pts, inside, _, _ = grid_system(cage)
    return run, int(inside.sum())


def bench_weights(quick: bool) -> list[dict]:
    from posecore.solvers.harmonic import HarmonicSolver
    boxes = (256,) if quick else (256, 512, 1024)
    sizes = (10,) if quick else (10, 20, 40)
    runs = 3 if quick else 5
    out = []
    solver = HarmonicSolver()
    for box in boxes:
        for k in sizes:
            C = blob_cage(k, box)
            cage = as_cage(C)
            cols = None if box <= 512 else 4
            grid_run, unknowns = paper_grid_solver(C, columns=cols)
            ours = lambda: solver.solve(cage)  # noqa: E731
            w = ours()
            grid_runs = 1 if (quick or box >= 512) else 3
            t_ours, t_grid = interleaved(ours, grid_run, runs, grid_runs)
            solved = k if cols is None else min(cols, k)
            note = ""
            if solved < k:  # the K per-vertex solves are alike: scale the measured ones
                # setup is counted once; it is cheap next to the CG solves
                t_grid = t_grid * k / solved
                note = f"extrapolated: {solved} of {k} per-vertex CG solves timed, scaled by {k}/{solved}"
            target = "ratio >= 300" if (box, k) == (512, 20) else ""
            met = (t_grid / t_ours >= 300) if target else None
            out.append(record(f"weights-{box}-{k}", "paper-grid", t_ours, t_grid, target, met,
                              mesh_vertices=len(w.points), grid_unknowns=unknowns, cg_rtol=1e-6,
                              baseline_runs=grid_runs, extrapolated=solved < k, note=note))
    return out


#: mesh sizes (vertices) of the libigl comparison: the default-sized part and two larger ones
IGL_MESH_VERTICES = (3300, 13000, 51000)


def bench_weights_igl(quick: bool) -> list[dict]:
    """posecore's solve step (:func:`posecore.solvers.harmonic.solve_harmonic`) versus a
    direct ``igl.harmonic`` call on the very same mesh and boundary values, at about 3k, 13k
    and 51k mesh vertices (the target: ours <= 1.2x libigl's time)."""
    from posecore.geometry import polygon_area
    from posecore.solvers.boundary import boundary_values
    from posecore.solvers.harmonic import solve_harmonic, triangulate
    import igl
    sizes = IGL_MESH_VERTICES[:1] if quick else IGL_MESH_VERTICES
    out = []
    C = blob_cage(20, 512)
    area = abs(polygon_area(C))
    for vertices in sizes:
        P, T, B = triangulate(C, area / (1.23 * vertices))
        bv = boundary_values(P[B], C)
        b = np.flatnonzero(B).astype(np.int64)
        F = np.ascontiguousarray(T, np.int64)
        ours_solve = lambda: solve_harmonic(P, T, B, bv)  # noqa: E731
        igl_solve = lambda: igl.harmonic(P, F, b, bv, 1)  # noqa: E731
        igl_solve()
        runs = (5 if quick else 9) if vertices < 20000 else 3
        t_o, t_i = interleaved(ours_solve, igl_solve, runs)
        diff = float(np.abs(ours_solve() - igl_solve()).max())
        ratio = t_i / t_o
        out.append(record(f"weights-mesh-{len(P)}", "libigl", t_o, t_i,
                          "ratio >= 1/1.2; max|diff| <= 1e-8", bool(ratio >= 1 / 1.2 and diff <= 1e-8),
                          max_abs_diff=diff, mesh_vertices=len(P), mesh_triangles=len(T),
                          note="solve step: posecore's wrapper of igl.harmonic vs igl.harmonic called directly"))
    return out


#: (section name, function(quick) -> records), run in this order by `posecore bench`
SECTIONS = (("weights", bench_weights), ("weights-igl", bench_weights_igl))
