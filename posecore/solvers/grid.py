"""``harmonic-grid``: the paper's formulation on the pixel grid (the accuracy reference).

Unknowns are the pixel centres inside the cage; the 5-point Laplacian is zero
at each of them.  Where a stencil arm leaves the cage, it is shortened to end on
the cage (Shortley-Weller), where the piecewise-linear boundary value is known,
so the reference is second-order accurate up to the boundary.  One sparse
direct factorisation solves all cage vertices at once.  The mesh handed to
warpers is the grid itself: two triangles per pixel square whose four centres
are inside the cage.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from ..data import Cage, Weights
from ..geometry import points_in_polygon
from .boundary import boundary_values

DIRECTIONS = ((1, 0), (-1, 0), (0, 1), (0, -1))  # (dx, dy) in grid steps


def arm_hits(points: np.ndarray, direction: tuple[int, int], step: float, cage: np.ndarray) -> np.ndarray:
    """Distance (in steps, in (0, 1]) from each point along ``direction`` to the cage."""
    a = cage
    b = np.roll(cage, -1, axis=0)
    d = np.array(direction, np.float64) * step
    # solve p + s d = a + r (b - a) for s in [0, 1], r in [0, 1]
    e = b - a
    denom = d[0] * e[None, :, 1] - d[1] * e[None, :, 0]
    ap = a[None] - points[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (ap[..., 0] * e[None, :, 1] - ap[..., 1] * e[None, :, 0]) / denom
        r = (ap[..., 0] * d[1] - ap[..., 1] * d[0]) / denom
    ok = (np.abs(denom) > 1e-15) & (s >= -1e-12) & (s <= 1 + 1e-12) & (r >= -1e-12) & (r <= 1 + 1e-12)
    s = np.where(ok, s, np.inf)
    return np.clip(s.min(axis=1), 1e-6, 1.0)


class GridSolver:
    """Harmonic coordinates on the pixel grid (5-point Laplacian, Shortley-Weller at the cage)."""

    name = "harmonic-grid"

    def solve(self, cage: Cage, step: float = 1.0) -> Weights:
        C = np.asarray(cage.vertices, np.float64)
        K = len(C)
        # column by column: numpy 2.4's min/max along axis 0 of an (N, 2) array is 10-100x slower
        x0, y0 = np.floor([C[:, 0].min(), C[:, 1].min()]) - 1
        x1, y1 = np.ceil([C[:, 0].max(), C[:, 1].max()]) + 2
        xs = np.arange(x0, x1, step) + 0.5 * step
        ys = np.arange(y0, y1, step) + 0.5 * step
        gx, gy = np.meshgrid(xs, ys)
        h, w = gx.shape
        pts = np.column_stack([gx.ravel(), gy.ravel()])
        inside = points_in_polygon(pts, C)
        unknown = np.flatnonzero(inside)
        n = len(unknown)
        uidx = -np.ones(h * w, np.int64)
        uidx[unknown] = np.arange(n)
        r, c = np.divmod(unknown, w)
        # arm lengths (in steps) and the neighbour index or boundary value for each direction
        arms, nbr = {}, {}
        for dx, dy in DIRECTIONS:
            rr, cc = r + dy, c + dx
            valid = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
            nb = np.where(valid, rr * w + cc, 0)
            is_in = valid & inside[nb]
            length = np.ones(n)
            out = ~is_in
            if out.any():
                length[out] = arm_hits(pts[unknown[out]], (dx, dy), step, C)
            arms[(dx, dy)] = length
            nbr[(dx, dy)] = (is_in, uidx[nb])
        rows, cols, vals = [], [], []
        diag = np.zeros(n)
        rhs = np.zeros((n, K))
        me = np.arange(n)
        for axis in ((1, 0), (0, 1)):
            plus, minus = axis, (-axis[0], -axis[1])
            hp, hm = arms[plus], arms[minus]
            for d, hd in ((plus, hp), (minus, hm)):
                coef = 2.0 / (hd * (hp + hm))  # Shortley-Weller weight of this arm
                diag += coef
                is_in, j = nbr[d]
                rows.append(me[is_in]); cols.append(j[is_in]); vals.append(-coef[is_in])
                out = ~is_in
                if out.any():
                    end = pts[unknown[out]] + np.array(d, np.float64) * step * hd[out, None]
                    rhs[out] += coef[out, None] * boundary_values(end, C)
        rows.append(me); cols.append(me); vals.append(diag)
        A = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(n, n))
        values = splu(A).solve(rhs)
        # two triangles per grid square whose four corners are all unknowns
        ins = inside.reshape(h, w)
        quad = ins[:-1, :-1] & ins[1:, :-1] & ins[:-1, 1:] & ins[1:, 1:]
        qr, qc = np.nonzero(quad)
        a = uidx[qr * w + qc]
        b = uidx[qr * w + qc + 1]
        c_ = uidx[(qr + 1) * w + qc]
        d_ = uidx[(qr + 1) * w + qc + 1]
        tris = np.concatenate([np.column_stack([a, b, d_]), np.column_stack([a, d_, c_])]).astype(np.int32)
        return Weights(points=pts[unknown], triangles=tris, values=values, solver=self.name)
