"""``harmonic``: harmonic coordinates by linear finite elements (the default solver).

The cage interior is meshed with a quality conforming Delaunay triangulation
(Shewchuk's Triangle: minimum angle 30 degrees; maximum triangle area scaled to
the cage's area, so a part gets ~``TARGET_TRIANGLES`` triangles whatever its pixel
size).  The interior block of the cotangent Laplacian is assembled directly
(compiled, no sparse-matrix round trips), ordered by nested dissection of the
mesh, factorised once by a compiled sparse Cholesky, and all cage vertices are
solved together as the columns of one right-hand side (``posecore bench``:
faster than libigl's ``igl.harmonic`` on the same mesh, equal to ~1e-14).  Boundary values are the piecewise-linear hat functions of
:mod:`.boundary`.

Because linear functions are discretely harmonic under the cotangent Laplacian,
the result has exact linear precision (``sum_i g_i C_i = p`` at every mesh vertex,
up to round-off) and partition of unity; on a Delaunay mesh the Laplacian is an
M-matrix, so ``g_i >= 0``.
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import triangle as tr
from numba import njit
from scipy.sparse.linalg import splu

from ..data import Cage, Weights
from ..errors import PosecoreError
from ..geometry import polygon_area
from .boundary import boundary_values

TARGET_TRIANGLES = 4000
MIN_AREA = 1.0
#: pieces of at most this many vertices are not dissected further
ND_LEAF = 8


def triangulate(polygon: np.ndarray, max_area: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quality mesh of a simple polygon: vertices, triangles and a boundary flag per vertex."""
    polygon = np.asarray(polygon, np.float64)
    k = len(polygon)
    # Mesh in coordinates relative to the cage's own corner, rounded far below a pixel: the
    # same cage placed at another whole-pixel offset (a window of the canvas, as the adapters
    # and the windowed pipeline use) then gets exactly the same mesh, shifted.
    origin = np.floor(polygon.min(axis=0))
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


def cotangent_laplacian(points: np.ndarray, triangles: np.ndarray) -> sp.csr_matrix:
    """The (positive semi-definite) cotangent Laplacian ``L = D - W``."""
    n = len(points)
    i, j, k = triangles[:, 0], triangles[:, 1], triangles[:, 2]
    rows, cols, vals = [], [], []
    for a, b, c in ((i, j, k), (j, k, i), (k, i, j)):
        # angle at c, opposite the edge a-b
        u = points[a] - points[c]
        v = points[b] - points[c]
        cross = np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        cot = (u * v).sum(axis=1) / np.maximum(cross, 1e-300)
        w = 0.5 * cot
        rows += [a, b]
        cols += [b, a]
        vals += [w, w]
    rows = np.concatenate(rows)
    cols = np.concatenate(cols)
    vals = np.concatenate(vals)
    W = sp.coo_matrix((vals, (rows, cols)), shape=(n, n)).tocsr()
    d = np.asarray(W.sum(axis=1)).ravel()
    return (sp.diags(d) - W).tocsr()


def solve_harmonic(points: np.ndarray, triangles: np.ndarray, boundary: np.ndarray,
                   boundary_data: np.ndarray) -> np.ndarray:
    """Harmonic extension of ``boundary_data`` (nB, K) given on the ``boundary`` vertices.

    The interior block ``L_ii`` of the cotangent Laplacian is symmetric positive
    definite (Dirichlet conditions on a connected mesh), so it is factorised once by
    a compiled sparse Cholesky in a nested-dissection order and all K columns of the
    right-hand side ``-L_ib g_b`` are solved together.  Should a pivot vanish (a
    degenerate triangle) the solve falls back to SuperLU.
    """
    points = np.ascontiguousarray(points, np.float64)
    triangles = np.ascontiguousarray(triangles, np.int64)
    boundary = np.asarray(boundary, bool)
    boundary_data = np.ascontiguousarray(boundary_data, np.float64)
    values = np.zeros((len(points), boundary_data.shape[1]))
    values[boundary] = boundary_data
    interior = ~boundary
    n = int(interior.sum())
    if n == 0:
        return values
    unknown = np.full(len(points), -1, np.int64)
    unknown[interior] = np.arange(n)
    bslot = np.full(len(points), -1, np.int64)
    bslot[boundary] = np.arange(int(boundary.sum()))
    indptr, indices, data, rhs = _assemble(points, triangles, unknown, bslot, boundary_data)
    perm = _nested_dissection(points[interior], indptr, indices, ND_LEAF)
    pinv = np.empty_like(perm)
    pinv[perm] = np.arange(n)
    parent, counts = _etree_counts(indptr, indices, perm, pinv)
    Lp, Li, Lx, ok = _cholesky(indptr, indices, data, perm, pinv, parent, counts)
    if ok:
        values[interior] = _cholesky_solve(Lp, Li, Lx, perm, rhs)
    else:  # pragma: no cover - needs a degenerate mesh
        A = sp.csc_matrix((data, indices, indptr), shape=(n, n))
        lu = splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        values[interior] = lu.solve(rhs)
    return values


class HarmonicSolver:
    """Harmonic coordinates by FEM on a quality triangulation of the cage interior."""

    name = "harmonic"

    def solve(self, cage: Cage, max_area: float | None = None) -> Weights:
        points, triangles, boundary = triangulate(cage.vertices, max_area)
        bvals = boundary_values(points[boundary], cage.vertices)
        values = solve_harmonic(points, triangles, boundary, bvals)
        return Weights(points=points, triangles=triangles, values=values, solver=self.name)



@njit(cache=True, nogil=True)
def _assemble(points, tris, unknown, bslot, bdata):
    """Interior block of the cotangent Laplacian (CSR, full symmetric pattern) and the RHS.

    ``unknown[v]`` is the row of vertex ``v`` among the unknowns (-1 on the boundary),
    ``bslot[v]`` its row in ``bdata`` (-1 inside).  Returns ``indptr, indices, data, rhs``
    with ``rhs = -L_ib @ bdata``.
    """
    nv = points.shape[0]
    n = 0
    for v in range(nv):
        if unknown[v] >= 0:
            n += 1
    k = bdata.shape[1]
    cap = np.zeros(n + 1, np.int64)
    for t in range(tris.shape[0]):
        for e in range(3):
            u = unknown[tris[t, e]]
            if u >= 0:
                cap[u + 1] += 3          # itself + two neighbours (upper bound)
    for i in range(n):
        cap[i + 1] += cap[i]
    cols = np.empty(cap[n], np.int64)
    vals = np.empty(cap[n], np.float64)
    fill = np.zeros(n, np.int64)
    for i in range(n):                  # the diagonal first in every row
        cols[cap[i]] = i
        vals[cap[i]] = 0.0
        fill[i] = 1
    rhs = np.zeros((n, k), np.float64)
    for t in range(tris.shape[0]):
        for e in range(3):
            a = tris[t, e]
            b = tris[t, (e + 1) % 3]
            c = tris[t, (e + 2) % 3]
            ux = points[a, 0] - points[c, 0]
            uy = points[a, 1] - points[c, 1]
            vx = points[b, 0] - points[c, 0]
            vy = points[b, 1] - points[c, 1]
            cross = abs(ux * vy - uy * vx)
            w = 0.5 * (ux * vx + uy * vy) / max(cross, 1e-300)
            for s in range(2):
                p = a if s == 0 else b
                q = b if s == 0 else a
                i = unknown[p]
                if i < 0:
                    continue
                vals[cap[i]] += w
                j = unknown[q]
                if j >= 0:
                    found = False
                    for r in range(cap[i] + 1, cap[i] + fill[i]):
                        if cols[r] == j:
                            vals[r] -= w
                            found = True
                            break
                    if not found:
                        r = cap[i] + fill[i]
                        cols[r] = j
                        vals[r] = -w
                        fill[i] += 1
                else:
                    bj = bslot[q]
                    for m in range(k):
                        rhs[i, m] += w * bdata[bj, m]
    indptr = np.zeros(n + 1, np.int64)
    for i in range(n):
        indptr[i + 1] = indptr[i] + fill[i]
    indices = np.empty(indptr[n], np.int64)
    data = np.empty(indptr[n], np.float64)
    for i in range(n):
        for r in range(fill[i]):
            indices[indptr[i] + r] = cols[cap[i] + r]
            data[indptr[i] + r] = vals[cap[i] + r]
    return indptr, indices, data, rhs


@njit(cache=True, nogil=True)
def _nested_dissection(xy, indptr, indices, leaf):
    """Fill-reducing order of a planar mesh graph: recursive coordinate bisection.

    Each piece is split at the median of its longer extent; the vertices of the
    first half that touch the second half form the separator, numbered after both
    halves.  Returns ``perm`` (new -> old).
    """
    n = xy.shape[0]
    order = np.arange(n)
    stamp = -np.ones(n, np.int64)
    side = np.zeros(n, np.int8)
    stack = np.empty(2 * n + 2, np.int64)
    tmp = np.empty(n, np.int64)
    sp = 0
    stack[0] = 0
    stack[1] = n
    sp = 2
    task = 0
    while sp > 0:
        sp -= 2
        lo = stack[sp]
        hi = stack[sp + 1]
        m = hi - lo
        if m <= leaf:
            continue
        x0 = np.inf; x1 = -np.inf; y0 = np.inf; y1 = -np.inf
        for t in range(lo, hi):
            v = order[t]
            x0 = min(x0, xy[v, 0]); x1 = max(x1, xy[v, 0])
            y0 = min(y0, xy[v, 1]); y1 = max(y1, xy[v, 1])
        axis = 0 if (x1 - x0) >= (y1 - y0) else 1
        keys = np.empty(m, np.float64)
        for t in range(m):
            keys[t] = xy[order[lo + t], axis]
        o = np.argsort(keys)
        half = m // 2
        for t in range(m):
            v = order[lo + o[t]]
            tmp[t] = v
            side[v] = 0 if t < half else 1
            stamp[v] = task
        # the smaller of the two one-sided separators (vertices touching the other half)
        n0 = 0
        n1 = 0
        for t in range(m):
            v = tmp[t]
            for p in range(indptr[v], indptr[v + 1]):
                u = indices[p]
                if stamp[u] == task and side[u] != side[v]:
                    if side[v] == 0:
                        n0 += 1
                    else:
                        n1 += 1
                    break
        cut = 0 if n0 <= n1 else 1
        ns = 0
        for t in range(m):
            v = tmp[t]
            if side[v] != cut:
                continue
            for p in range(indptr[v], indptr[v + 1]):
                u = indices[p]
                if stamp[u] == task and side[u] == 1 - cut:
                    side[v] = 2
                    ns += 1
                    break
        na = 0
        for t in range(m):
            if side[tmp[t]] == 0:
                na += 1
        nb = m - na - ns
        ia = lo
        ib = lo + na
        isp = lo + na + nb
        for t in range(m):
            v = tmp[t]
            if side[v] == 0:
                order[ia] = v; ia += 1
            elif side[v] == 1:
                order[ib] = v; ib += 1
            else:
                order[isp] = v; isp += 1
        task += 1
        if na > 0:
            stack[sp] = lo; stack[sp + 1] = lo + na; sp += 2
        if nb > 0:
            stack[sp] = lo + na; stack[sp + 1] = lo + na + nb; sp += 2
    return order


@njit(cache=True, nogil=True)
def _etree_counts(indptr, indices, perm, pinv):
    """Elimination tree and column counts of L for P A P^T (A symmetric, full pattern)."""
    n = perm.shape[0]
    parent = -np.ones(n, np.int64)
    ancestor = -np.ones(n, np.int64)
    for k in range(n):
        old = perm[k]
        for p in range(indptr[old], indptr[old + 1]):
            i = pinv[indices[p]]
            while i != -1 and i < k:
                inext = ancestor[i]
                ancestor[i] = k
                if inext == -1:
                    parent[i] = k
                i = inext
    counts = np.ones(n, np.int64)
    mark = -np.ones(n, np.int64)
    for k in range(n):
        mark[k] = k
        old = perm[k]
        for p in range(indptr[old], indptr[old + 1]):
            i = pinv[indices[p]]
            if i > k:
                continue
            while mark[i] != k:
                mark[i] = k
                counts[i] += 1          # L(k, i) is nonzero
                i = parent[i]
    return parent, counts


@njit(cache=True, nogil=True)
def _cholesky(indptr, indices, data, perm, pinv, parent, counts):
    """Up-looking sparse Cholesky ``P A P^T = L L^T`` (CSparse's cs_chol).

    L is stored by columns, diagonal first.  Returns ``Lp, Li, Lx, ok``.
    """
    n = perm.shape[0]
    Lp = np.zeros(n + 1, np.int64)
    for i in range(n):
        Lp[i + 1] = Lp[i] + counts[i]
    Li = np.empty(Lp[n], np.int64)
    Lx = np.empty(Lp[n], np.float64)
    nxt = Lp[:n].copy()
    x = np.zeros(n, np.float64)
    s = np.empty(n, np.int64)
    mark = -np.ones(n, np.int64)
    for k in range(n):
        # pattern of row k of L (reach in the elimination tree), topological order
        top = n
        mark[k] = k
        old = perm[k]
        for p in range(indptr[old], indptr[old + 1]):
            i = pinv[indices[p]]
            if i > k:
                continue
            x[i] += data[p]
            ln = 0
            while mark[i] != k:
                s[ln] = i
                ln += 1
                mark[i] = k
                i = parent[i]
            while ln > 0:
                top -= 1
                ln -= 1
                s[top] = s[ln]
        d = x[k]
        x[k] = 0.0
        for t in range(top, n):
            i = s[t]
            lki = x[i] / Lx[Lp[i]]
            x[i] = 0.0
            for p in range(Lp[i] + 1, nxt[i]):
                x[Li[p]] -= Lx[p] * lki
            d -= lki * lki
            p = nxt[i]
            nxt[i] += 1
            Li[p] = k
            Lx[p] = lki
        if not d > 0.0:
            return Lp, Li, Lx, False
        p = nxt[k]
        nxt[k] += 1
        Li[p] = k
        Lx[p] = math.sqrt(d)
    return Lp, Li, Lx, True


@njit(cache=True, nogil=True)
def _cholesky_solve(Lp, Li, Lx, perm, b):
    """``x = A^{-1} b`` for all columns of ``b`` from ``P A P^T = L L^T``."""
    n = perm.shape[0]
    k = b.shape[1]
    y = np.empty((n, k), np.float64)
    for i in range(n):
        for m in range(k):
            y[i, m] = b[perm[i], m]
    for j in range(n):
        dj = 1.0 / Lx[Lp[j]]
        for m in range(k):
            y[j, m] *= dj
        for p in range(Lp[j] + 1, Lp[j + 1]):
            r = Li[p]
            l = Lx[p]
            for m in range(k):
                y[r, m] -= l * y[j, m]
    for j in range(n - 1, -1, -1):
        for p in range(Lp[j] + 1, Lp[j + 1]):
            r = Li[p]
            l = Lx[p]
            for m in range(k):
                y[j, m] -= l * y[r, m]
        dj = 1.0 / Lx[Lp[j]]
        for m in range(k):
            y[j, m] *= dj
    out = np.empty((n, k), np.float64)
    for i in range(n):
        for m in range(k):
            out[perm[i], m] = y[i, m]
    return out
