"""Plane geometry on polygons and point sets (pure functions on arrays)."""
from __future__ import annotations

import numpy as np
from numba import njit


def polygon_area(poly: np.ndarray) -> float:
    """Signed area (shoelace); positive when the vertices turn counter-clockwise in x-right/y-up."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def points_in_polygon(points: np.ndarray, poly: np.ndarray, chunk: int = 200_000) -> np.ndarray:
    """Even-odd point-in-polygon test for many points (vectorised crossing count)."""
    points = np.asarray(points, np.float64)
    poly = np.asarray(poly, np.float64)
    a = poly
    b = np.roll(poly, -1, axis=0)
    out = np.zeros(len(points), bool)
    step = max(1, chunk // max(len(poly), 1))
    for s in range(0, len(points), step):
        px = points[s:s + step, 0:1]
        py = points[s:s + step, 1:2]
        ay, by = a[None, :, 1], b[None, :, 1]
        ax, bx = a[None, :, 0], b[None, :, 0]
        crosses = (ay > py) != (by > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = ax + (py - ay) * (bx - ax) / (by - ay)
        out[s:s + step] = (np.count_nonzero(crosses & (px < xint), axis=1) % 2) == 1
    return out


def distance_to_segments(points: np.ndarray, a: np.ndarray, b: np.ndarray,
                         chunk: int = 400_000) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Distance from each point to the nearest segment ``a[j]-b[j]``.

    Returns ``(distance, segment index, parameter t in [0, 1] along it)``.
    """
    points = np.asarray(points, np.float64)
    d = b - a
    dd = np.maximum((d * d).sum(axis=1), 1e-300)
    n = len(points)
    dist = np.empty(n)
    idx = np.empty(n, np.int64)
    tpar = np.empty(n)
    step = max(1, chunk // max(len(a), 1))
    for s in range(0, n, step):
        p = points[s:s + step, None, :]
        t = np.clip(((p - a[None]) * d[None]).sum(-1) / dd[None], 0.0, 1.0)
        q = a[None] + t[..., None] * d[None]
        dist2 = ((p - q) ** 2).sum(-1)
        j = np.argmin(dist2, axis=1)
        rows = np.arange(len(j))
        dist[s:s + step] = np.sqrt(dist2[rows, j])
        idx[s:s + step] = j
        tpar[s:s + step] = t[rows, j]
    return dist, idx, tpar


def polygon_edges(poly: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return poly, np.roll(poly, -1, axis=0)


def segments_intersect(p1, p2, q1, q2) -> bool:
    """Proper or touching intersection of two closed segments."""
    def orient(a, b, c):
        return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])

    def on_segment(a, b, c):
        return (min(a[0], b[0]) - 1e-12 <= c[0] <= max(a[0], b[0]) + 1e-12 and
                min(a[1], b[1]) - 1e-12 <= c[1] <= max(a[1], b[1]) + 1e-12)

    d1, d2 = orient(q1, q2, p1), orient(q1, q2, p2)
    d3, d4 = orient(p1, p2, q1), orient(p1, p2, q2)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and d1 != 0 and d2 != 0 and d3 != 0 and d4 != 0:
        return True
    eps = 1e-12
    return ((abs(d1) < eps and on_segment(q1, q2, p1)) or (abs(d2) < eps and on_segment(q1, q2, p2)) or
            (abs(d3) < eps and on_segment(p1, p2, q1)) or (abs(d4) < eps and on_segment(p1, p2, q2)))


def is_simple_polygon(poly: np.ndarray) -> bool:
    """True when no two non-adjacent edges of the closed polygon meet and no edge is degenerate."""
    poly = np.asarray(poly, np.float64)
    k = len(poly)
    if k < 3:
        return False
    a, b = polygon_edges(poly)
    if np.any(np.hypot(*(b - a).T) < 1e-9):
        return False
    lo = np.minimum(a, b)
    hi = np.maximum(a, b)
    for i in range(k):
        for j in range(i + 1, k):
            if j == i + 1 or (i == 0 and j == k - 1):
                continue
            if (lo[i] > hi[j]).any() or (lo[j] > hi[i]).any():
                continue
            if segments_intersect(a[i], b[i], a[j], b[j]):
                return False
    return True


def pixel_centres(x0: int, y0: int, x1: int, y1: int) -> np.ndarray:
    """Centres of the pixels in the box, row-major, as (N, 2) (x, y)."""
    ys, xs = np.mgrid[y0:y1, x0:x1]
    return np.column_stack([xs.ravel() + 0.5, ys.ravel() + 0.5])


def turns_over(rest: np.ndarray, posed: np.ndarray, triangles: np.ndarray) -> bool:
    """True when some triangle of ``triangles`` has opposite orientation in ``posed`` and ``rest``
    (signed area in ``posed`` below -1e-9 times the sign of the rest one): a fold."""
    rest = np.ascontiguousarray(rest, np.float64)
    posed = np.ascontiguousarray(posed, np.float64)
    triangles = np.ascontiguousarray(triangles, np.int64)
    if triangles.size == 0:
        return False
    return bool(_turns_over(rest, posed, triangles))


@njit(cache=True, nogil=True, inline="always")
def _signed_area2(p, i, j, k):  # pragma: no cover - compiled
    return (p[j, 0] - p[i, 0]) * (p[k, 1] - p[i, 1]) - (p[j, 1] - p[i, 1]) * (p[k, 0] - p[i, 0])


# Module-level kernels, not a closure built at import: numba's on-disk cache never matched a
# closure over another compiled function, so every process compiled it again (0.7 s) and added
# an entry to the cache index.
@njit(cache=True, nogil=True)
def _turns_over(rest, posed, triangles):  # pragma: no cover - compiled
    for t in range(triangles.shape[0]):
        i, j, k = triangles[t, 0], triangles[t, 1], triangles[t, 2]
        r = _signed_area2(rest, i, j, k)
        s = 1.0 if r > 0 else (-1.0 if r < 0 else 0.0)
        if s * _signed_area2(posed, i, j, k) < -1e-9:
            return True
    return False
