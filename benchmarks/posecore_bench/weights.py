"""Weights: our solve against the paper's per-vertex grid solve, every other registered
weight solver (``harmonic-grid``: the same grid, factorised once for all vertices) and libigl.

Beside each timing, the accuracy of each solver: ``max |dw|`` (and the mean) of its weights
against a fine reference at the pixel centres inside the cage.  The reference is an
independent linear-FEM solve (its own cotangent Laplacian and SuperLU) on a mesh ~16 times
finer than the default solver's; meshes are sampled barycentrically, grid solvers at their
own pixel centres.
"""
from __future__ import annotations

import math

import numpy as np

from .common import as_cage, blob_cage, interleaved, record

#: triangles of the fine reference mesh (the default solver uses ~6k)
REFERENCE_TRIANGLES = 100_000


def paper_grid_solver(cage: np.ndarray, rtol: float = 1e-6, columns: int | None = None):
    """The paper's method: 5-point Laplacian on the pixel grid, one CG solve per cage vertex.

    Unknowns are the pixel centres inside the cage; their outside 4-neighbours carry
    the boundary value of their nearest point on the cage (the paper's Dirichlet ring).

    Returns a callable running setup + ``columns`` of the K per-vertex solves (all when
    None), the number of unknowns, and ``last``: after a run, ``last["values"]`` (n, columns)
    at the pixel centres ``last["points"]``.  scipy's CG (compiled sparse mat-vec, vectorised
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
        last.update(values=out, points=pts[unknown])
        return out

    last: dict = {}
    pts, inside, _, _ = grid_system(cage)
    return run, int(inside.sum()), last


def textbook_harmonic(P: np.ndarray, T: np.ndarray, boundary: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Harmonic extension of ``g`` (given on the ``boundary`` vertices): the textbook cotangent
    Laplacian, assembled with scipy.sparse, and one SuperLU solve (independent of posecore's)."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu
    rows, cols, vals = [], [], []
    for c0, c1, c2 in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):  # the angle at c0 faces edge c1-c2
        u, v = P[T[:, c1]] - P[T[:, c0]], P[T[:, c2]] - P[T[:, c0]]
        cot = (u * v).sum(1) / np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        rows += [T[:, c1], T[:, c2]]
        cols += [T[:, c2], T[:, c1]]
        vals += [0.5 * cot, 0.5 * cot]
    n = len(P)
    W = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    L = (sp.diags(np.asarray(W.sum(axis=1)).ravel()) - W).tocsr()
    inner = ~np.asarray(boundary, bool)
    values = np.zeros((n, g.shape[1]))
    values[~inner] = g
    values[inner] = splu(L[inner][:, inner].tocsc()).solve(-(L[inner][:, ~inner] @ g))
    return values


def reference_weights(cage: np.ndarray, triangles: int = REFERENCE_TRIANGLES):
    """Fine linear-FEM harmonic coordinates, solved independently of the registered solvers.

    Returns ``(points, triangles, values)``: a quality mesh (Triangle, 30 degrees) of about
    ``triangles`` triangles, and the weights at its vertices.
    """
    import triangle as tr

    from posecore.geometry import polygon_area
    from posecore.solvers.boundary import boundary_values
    k = len(cage)
    seg = np.column_stack([np.arange(k), (np.arange(k) + 1) % k])
    origin = np.floor(cage.min(axis=0))
    area = abs(polygon_area(cage)) / triangles
    mesh = tr.triangulate({"vertices": cage - origin, "segments": seg}, f"pq30Da{area:.8f}Q")
    P, T = mesh["vertices"] + origin, mesh["triangles"]
    boundary = mesh["vertex_markers"].ravel() == 1
    return P, T, textbook_harmonic(P, T, boundary, boundary_values(P[boundary], cage))


def pixel_box(cage: np.ndarray) -> tuple[int, int, int, int]:
    x0, y0 = np.floor(cage.min(axis=0)).astype(int) - 1
    x1, y1 = np.ceil(cage.max(axis=0)).astype(int) + 2
    return int(x0), int(y0), int(x1), int(y1)


def at_pixel_centres(points, triangles, values, box, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Weights interpolated barycentrically at the pixel centres of every ``stride``-th row."""
    from posecore.warpers.raster import rasterize
    x0, y0, x1, y1 = box
    order = np.arange(len(triangles))
    got, hit = [], []
    for y in range(y0, y1, stride):
        v, h = rasterize(points, triangles, order, values, (x0, y, x1, y + 1))
        got.append(v[0])
        hit.append(h[0])
    return np.array(got), np.array(hit)


def grid_at_pixel_centres(points, values, box, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """Grid values (given at pixel centres ``points``) on the rows :func:`at_pixel_centres` uses."""
    x0, y0, x1, y1 = box
    rows = np.arange(y0, y1, stride)
    out = np.zeros((len(rows), x1 - x0, values.shape[1]))
    hit = np.zeros((len(rows), x1 - x0), bool)
    px = np.floor(points).astype(int)
    keep = (px[:, 1] - y0) % stride == 0
    r, c = (px[keep, 1] - y0) // stride, px[keep, 0] - x0
    out[r, c] = values[keep]
    hit[r, c] = True
    return out, hit


class Accuracy:
    """``max |dw|`` / mean ``|dw|`` of any weights against the fine reference of one cage."""

    def __init__(self, cage: np.ndarray, quick: bool):
        self.box = pixel_box(cage)
        self.stride = 1 if quick else max(1, (self.box[3] - self.box[1]) // 128)
        P, T, V = reference_weights(cage, REFERENCE_TRIANGLES // (8 if quick else 1))
        self.ref, self.ref_hit = at_pixel_centres(P, T, V, self.box, self.stride)
        self.reference_triangles = len(T)

    def compare(self, got, hit) -> dict:
        both = hit & self.ref_hit
        d = np.abs(got[both] - self.ref[both][:, :got.shape[-1]])
        return {"max_dw": float(d.max()), "mean_dw": float(d.mean())}

    def of_weights(self, w) -> dict:
        return self.compare(*at_pixel_centres(w.points, w.triangles, w.values, self.box, self.stride))

    def of_grid(self, points, values) -> dict:
        return self.compare(*grid_at_pixel_centres(points, values, self.box, self.stride))


def prefixed(prefix: str, acc: dict) -> dict:
    return {f"{prefix}_{k}": v for k, v in acc.items()}


def bench_weights(quick: bool) -> list[dict]:
    """Ours (the default solver) against the paper's per-vertex CG and every other registered
    weight solver, with each one's accuracy against the fine reference."""
    from posecore.plugins import registry
    from posecore.spec import DEFAULTS
    reg = registry()
    ours_name = DEFAULTS["solver"]
    solver = reg.get("weight_solvers", ours_name)
    others = [n for n in reg.names("weight_solvers") if n != ours_name]
    boxes = (256,) if quick else (256, 512, 1024)
    sizes = (10,) if quick else (10, 20, 40)
    runs = 3 if quick else 5
    out = []
    for box in boxes:
        for k in sizes:
            C = blob_cage(k, box)
            cage = as_cage(C)
            acc = Accuracy(C, quick)
            w = solver.solve(cage)
            mine = {"solver": ours_name, **prefixed("ours", acc.of_weights(w)),
                    "mesh_vertices": len(w.points),
                    "mesh_triangles": len(w.triangles), "reference_triangles": acc.reference_triangles}
            ours = lambda: solver.solve(cage)  # noqa: E731
            # the paper's method: one CG solve per cage vertex on the pixel grid
            cols = None if box <= 512 else 4
            grid_run, unknowns, last = paper_grid_solver(C, columns=cols)
            grid_runs = 1 if (quick or box >= 512) else 3
            t_ours, t_grid = interleaved(ours, grid_run, runs, grid_runs)
            solved = k if cols is None else min(cols, k)
            note = ""
            if solved < k:  # the K per-vertex solves are alike: scale the measured ones
                # setup is counted once; it is cheap next to the CG solves
                t_grid = t_grid.scaled(k / solved)
                note = f"extrapolated: {solved} of {k} per-vertex CG solves timed, scaled by {k}/{solved}"
            target = "ratio >= 300" if (box, k) == (512, 20) else ""
            met = (t_grid / t_ours >= 300) if target else None
            out.append(record(f"weights-{box}-{k}", "paper-grid", t_ours, t_grid, target, met,
                              **mine, **prefixed("baseline", acc.of_grid(last["points"], last["values"])),
                              grid_unknowns=unknowns, cg_rtol=1e-6, extrapolated=solved < k, note=note))
            for name in others:  # every other registered solver, e.g. harmonic-grid (factorised once)
                other = reg.get("weight_solvers", name)
                theirs = lambda: other.solve(cage)  # noqa: E731
                w_other = theirs()
                t_o, t_b = interleaved(ours, theirs, runs, 1 if box >= 1024 else min(runs, 3))
                out.append(record(f"weights-{box}-{k}", name, t_o, t_b, "", None, **mine,
                                  **prefixed("baseline", acc.of_weights(w_other)),
                                  baseline_mesh_vertices=len(w_other.points),
                                  note=f"registered solver {name!r}, all cage vertices in one solve"))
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
    acc = Accuracy(C, quick)
    for vertices in sizes:
        P, T, B = triangulate(C, area / (1.23 * vertices))
        bv = boundary_values(P[B], C)
        b = np.flatnonzero(B).astype(np.int64)
        F = np.ascontiguousarray(T, np.int64)
        ours_solve = lambda: solve_harmonic(P, T, B, bv)  # noqa: E731
        igl_solve = lambda: igl.harmonic(P, F, b, bv, 1)  # noqa: E731
        igl_solve()
        # ~1 s of each per size: on a busy 2-core machine a short solve needs many runs for a median
        runs = 5 if quick else {3300: 25, 13000: 11}.get(vertices, 5)
        t_o, t_i = interleaved(ours_solve, igl_solve, runs)
        w_ours, w_igl = ours_solve(), igl_solve()
        diff = float(np.abs(w_ours - w_igl).max())
        ratio = t_i / t_o
        out.append(record(f"weights-mesh-{len(P)}", "libigl", t_o, t_i,
                          "ratio >= 1/1.2; max|diff| <= 1e-8", bool(ratio >= 1 / 1.2 and diff <= 1e-8),
                          max_abs_diff=diff, mesh_vertices=len(P), mesh_triangles=len(T),
                          **prefixed("ours", acc.compare(*at_pixel_centres(P, T, w_ours, acc.box, acc.stride))),
                          **prefixed("baseline", acc.compare(*at_pixel_centres(P, T, w_igl, acc.box, acc.stride))),
                          note="solve step: posecore's wrapper of igl.harmonic vs igl.harmonic called directly"))
    return out


#: (section name, function(quick) -> records), run in this order by `posecore bench`
SECTIONS = (("weights", bench_weights), ("weights-igl", bench_weights_igl))
