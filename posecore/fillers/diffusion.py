"""``diffusion``: fill the vacated area smoothly from the pixels around it.

Every quantity is interpolated by a *weighted harmonic* fill: on the fill
domain ``D`` (the connected components of ``avoid`` that contain hole pixels,
4-connected) the unknown field ``x`` minimises

.. math::

    \\sum_{i \\sim j,\\ i, j \\in D} (x_i - x_j)^2
    + \\sum_{i \\in D,\\ k \\notin \\mathrm{avoid},\\ i \\sim k} w_k (x_i - v_k)^2

where ``i ~ k`` are 4-neighbours, ``v_k`` is the value at the known pixel ``k``
and ``w_k >= 0`` its weight.  ``w_k = 1`` everywhere is the ordinary harmonic
(Laplace) fill with Dirichlet data on the known ring, which reproduces constant
and linear fields exactly; ``w_k = 0`` turns a neighbour into a reflecting
(Neumann) wall.  A component of ``D`` that receives no weight at all takes a
given default value.  The normal equations are one sparse symmetric positive
definite system per weight map, factorised once (SuperLU) and solved for all
channels together; nothing loops over pixels in Python.  Where only a rough
field is needed (``coarse=True``, e.g. region indicators whose argmax is
taken), a domain of more than :data:`COARSE_ABOVE` pixels is solved on a 2x
coarser grid and read back bilinearly, about 5x faster.

How alpha and colour are filled (shared with ``exemplar``) is documented in
:mod:`posecore.fillers.coverage`.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy import ndimage
from scipy.sparse.linalg import splu

from .base import FillerBase

from .coverage import bbox, fill_domain, fill_rgba

_OFFSETS = ((0, 1), (1, 0))  # each undirected 4-neighbour edge once
#: ``coarse=True`` solves domains larger than this many pixels on a 2x coarser grid
COARSE_ABOVE = 10000


def _blocks(a, op):
    """2x2 blocks of ``a`` (H, W, ...) reduced by ``op`` (``np.any``, ``np.sum``), odd edges padded."""
    h, w = a.shape[:2]
    pad = [(0, h % 2), (0, w % 2)] + [(0, 0)] * (a.ndim - 2)
    a = np.pad(a, pad)
    return op(a.reshape(a.shape[0] // 2, 2, a.shape[1] // 2, 2, *a.shape[2:]), axis=(1, 3))


def _coarse(domain, known, wk, values, default):
    """The fill on a 2x coarser grid (block sums of the weights and weighted values), read
    back bilinearly at every fine domain pixel (coarse pixels outside the coarse domain
    take their known block value, or the nearest solved one).  Blocks that hold a wall
    pixel are walls, so a 1 px wall does not leak."""
    src = known & (wk > 0)
    # a block holding a wall (neither domain nor source: Neumann) is a wall too, so thin walls
    # (drawn curves) stay closed on the coarse grid
    dom_c = _blocks(domain, np.any) & ~_blocks(~domain & ~src, np.any)
    wsum = _blocks(np.where(src, wk, 0.0), np.sum)
    cnt = _blocks(src.astype(np.float64), np.sum)
    vals_c = _blocks(np.where(src[..., None], wk[..., None] * values, 0.0), np.sum) \
        / np.maximum(wsum, 1e-12)[..., None]
    known_c = (cnt > 0) & ~dom_c
    # a coarse domain still larger than COARSE_ABOVE is coarsened again (a pyramid)
    sol = weighted_harmonic(dom_c, known_c, wsum / np.maximum(cnt, 1.0), vals_c, default, coarse=True)
    grid = vals_c.copy()
    grid[dom_c] = sol
    have = dom_c | (known_c & (wsum > 0))
    idx = ndimage.distance_transform_edt(~have, return_distances=False, return_indices=True)
    grid = grid[idx[0], idx[1]]
    ys, xs = np.nonzero(domain)
    coords = [(ys + 0.5) / 2.0 - 0.5, (xs + 0.5) / 2.0 - 0.5]
    return np.stack([ndimage.map_coordinates(grid[..., c], coords, order=1, mode="nearest")
                     for c in range(grid.shape[-1])], -1)


def weighted_harmonic(domain, known, weights, values, default=0.0, coarse=False):
    """Weighted harmonic interpolation of ``values`` into ``domain``.

    Parameters
    ----------
    domain : (H, W) bool ndarray
        Unknown pixels to solve for.
    known : (H, W) bool ndarray
        Pixels whose values may be used (must not overlap ``domain``).  Pixels
        that are neither known nor in the domain are ignored (Neumann).
    weights : (H, W) float ndarray
        Confidence ``w_k >= 0`` of each known pixel; ignored elsewhere.
    values : (H, W) or (H, W, C) float ndarray
        Values ``v_k`` at the known pixels; ignored elsewhere (never read).
    default : float or sequence of float
        Value of a domain component that touches no known pixel of positive
        weight.
    coarse : bool
        A rough field is enough: a domain larger than :data:`COARSE_ABOVE` pixels
        is solved on a 2x coarser grid (see the module docstring).

    Returns
    -------
    (N, C) float64 ndarray
        The solution at ``np.flatnonzero(domain)`` (row-major order).
    """
    values = np.asarray(values, dtype=np.float64)
    if values.ndim == 2:
        values = values[..., None]
    h, w = domain.shape
    nch = values.shape[2]
    flat = np.flatnonzero(domain)
    n = flat.size
    if n == 0:
        return np.zeros((0, nch))
    if coarse and n > COARSE_ABOVE:
        wk = np.where(known, np.asarray(weights, dtype=np.float64), 0.0)
        return _coarse(domain, known, wk, np.asarray(values, np.float64).reshape(h, w, -1), default)
    index = np.full(h * w, -1, dtype=np.int64)
    index[flat] = np.arange(n)
    index = index.reshape(h, w)
    ys, xs = np.divmod(flat, w)

    ext_w = np.zeros(n)
    rhs = np.zeros((n, nch))
    rows, cols, seen = [], [], []
    wk = np.where(known, np.asarray(weights, dtype=np.float64), 0.0)
    for dy, dx in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        ny, nx = ys + dy, xs + dx
        inside = (ny >= 0) & (ny < h) & (nx >= 0) & (nx < w)
        sel = np.flatnonzero(inside)
        ny, nx = ny[sel], nx[sel]
        j = index[ny, nx]
        inner = j >= 0
        if (dy, dx) in _OFFSETS:
            rows.append(sel[inner])
            cols.append(j[inner])
        ext = ~inner & known[ny, nx]
        e = sel[ext]
        we = wk[ny[ext], nx[ext]]
        # within one direction every domain pixel occurs once: no duplicates
        v = values[ny[ext], nx[ext]]
        ext_w[e] += we
        rhs[e] += we[:, None] * v
        seen.append(v[we > 0])
    default = np.broadcast_to(np.asarray(default, dtype=np.float64), (nch,))
    seen = np.concatenate(seen)
    if np.all(seen == default):
        # every source equals the default: the solution is that constant exactly
        return np.tile(default, (n, 1))
    rows = np.concatenate(rows)
    cols = np.concatenate(cols)
    # graph Laplacian of the inner edges plus the known neighbours' weights
    diag = ext_w + np.bincount(np.concatenate([rows, cols]), minlength=n)

    # components without any source take the default value (L @ const == 0,
    # so (L + I) x = default has x == default there exactly)
    labels, count = ndimage.label(domain)
    comp = labels.ravel()[flat] - 1
    source = np.bincount(comp, weights=ext_w, minlength=count)
    dead = source[comp] <= 0.0
    if dead.any():
        diag[dead] += 1.0
        rhs[dead] = default

    off = -np.ones(rows.size)
    a = sp.coo_matrix((np.concatenate([diag, off, off]),
                       (np.concatenate([np.arange(n), rows, cols]),
                        np.concatenate([np.arange(n), cols, rows]))), shape=(n, n)).tocsc()
    # symmetric positive definite: no pivoting, symmetric ordering (about 15 % faster)
    return splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                options={"SymmetricMode": True}).solve(rhs)


class DiffusionFiller(FillerBase):
    """Smooth fill from the surrounding pixels (weighted harmonic, sparse direct solve).

    Good for flat colour and smooth gradients; blurs texture and line work.
    Alpha follows the silhouette rule of :mod:`posecore.fillers.coverage`.
    """

    name = "diffusion"

    def fill_hole(self, layer, hole, avoid):
        """(:class:`~posecore.fillers.base.FillerBase` normalises the inputs and keeps only the hole.)"""
        domain = fill_domain(hole, avoid)
        box = bbox(domain, 2)
        out = layer.copy()
        out[box] = fill_rgba(layer[box], domain[box], ~avoid[box], weighted_harmonic)
        return out
