"""Triangle rasterisation and bilinear sampling kernels (compiled with numba).

A pixel is inside a triangle when its centre is, with a tiny tolerance so that
pixels on a shared edge are covered by both triangles (no cracks).  Triangles are
drawn in the given order; where they overlap (a fold) the later one wins.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

EPS = 1e-9


@njit(cache=True, nogil=True, inline="always")
def triangle_at(screen, tris, t):
    """Triangle ``t``'s vertex indices and their screen positions: a, b, c, ax, ay, bx, by, cx, cy."""
    a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
    return a, b, c, screen[a, 0], screen[a, 1], screen[b, 0], screen[b, 1], screen[c, 0], screen[c, 1]


@njit(cache=True, nogil=True, boundscheck=False)
def extent(points):
    """``(xmin, ymin, xmax, ymax)`` of (N, 2) ``points`` in one pass (inf, -inf when empty; nan
    when a coordinate is nan)."""
    x0 = y0 = math.inf
    x1 = y1 = -math.inf
    total = 0.0
    for i in range(points.shape[0]):
        x, y = points[i, 0], points[i, 1]
        x0 = min(x0, x); x1 = max(x1, x)
        y0 = min(y0, y); y1 = max(y1, y)
        total += x + y
    if total != total:
        return math.nan, math.nan, math.nan, math.nan
    return x0, y0, x1, y1


@njit(cache=True, nogil=True)
def _rasterize(screen, tris, order, attr, x0, y0, h, w, out, hit):
    na = attr.shape[1]
    for oi in range(order.shape[0]):
        a, b, c, ax, ay, bx, by, cx, cy = triangle_at(screen, tris, order[oi])
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if abs(area) < 1e-12:
            continue
        inv = 1.0 / area
        xmin = max(int(math.floor(min(ax, min(bx, cx)) - 0.5)), x0)
        xmax = min(int(math.ceil(max(ax, max(bx, cx)) - 0.5)), x0 + w - 1)
        ymin = max(int(math.floor(min(ay, min(by, cy)) - 0.5)), y0)
        ymax = min(int(math.ceil(max(ay, max(by, cy)) - 0.5)), y0 + h - 1)
        for py in range(ymin, ymax + 1):
            yc = py + 0.5
            for px in range(xmin, xmax + 1):
                xc = px + 0.5
                w0 = ((bx - xc) * (cy - yc) - (by - yc) * (cx - xc)) * inv
                w1 = ((cx - xc) * (ay - yc) - (cy - yc) * (ax - xc)) * inv
                w2 = 1.0 - w0 - w1
                if w0 >= -EPS and w1 >= -EPS and w2 >= -EPS:
                    for k in range(na):
                        out[py - y0, px - x0, k] = w0 * attr[a, k] + w1 * attr[b, k] + w2 * attr[c, k]
                    hit[py - y0, px - x0] = True


def rasterize(screen: np.ndarray, triangles: np.ndarray, order: np.ndarray, attr: np.ndarray,
              box: tuple[int, int, int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Interpolate per-vertex ``attr`` over the triangles placed at ``screen``.

    Parameters
    ----------
    screen : (V, 2) vertex positions in pixels.
    triangles : (T, 3) vertex indices.
    order : (T,) drawing order (later wins on overlap).
    attr : (V, A) attributes to interpolate barycentrically.
    box : ``(x0, y0, x1, y1)`` pixel box to cover (end exclusive).

    Returns
    -------
    values : (h, w, A) float64, interpolated attributes (0 where nothing covers).
    hit : (h, w) bool, covered pixels.
    """
    x0, y0, x1, y1 = box
    h, w = max(y1 - y0, 0), max(x1 - x0, 0)
    out = np.zeros((h, w, attr.shape[1]), np.float64)
    hit = np.zeros((h, w), np.bool_)
    if h and w:
        _rasterize(np.ascontiguousarray(screen, np.float64), np.ascontiguousarray(triangles, np.int64),
                   np.ascontiguousarray(order, np.int64), np.ascontiguousarray(attr, np.float64),
                   x0, y0, h, w, out, hit)
    return out, hit


@njit(cache=True, nogil=True)
def _sample(src, sx0, sy0, coords, hit, out):
    sh = src.shape[0]
    sw = src.shape[1]
    nc = src.shape[2]
    for r in range(coords.shape[0]):
        for c in range(coords.shape[1]):
            if not hit[r, c]:
                continue
            # pixel centres sit at +0.5: continuous (x, y) -> array index (x - 0.5, y - 0.5)
            fx = coords[r, c, 0] - 0.5 - sx0
            fy = coords[r, c, 1] - 0.5 - sy0
            ix = int(math.floor(fx))
            iy = int(math.floor(fy))
            tx = fx - ix
            ty = fy - iy
            for k in range(nc):
                acc = 0.0
                for dy in range(2):
                    yy = iy + dy
                    if yy < 0 or yy >= sh:
                        continue
                    wy = ty if dy == 1 else 1.0 - ty
                    for dx in range(2):
                        xx = ix + dx
                        if xx < 0 or xx >= sw:
                            continue
                        wx = tx if dx == 1 else 1.0 - tx
                        acc += wx * wy * src[yy, xx, k]
                out[r, c, k] = acc


def sample_bilinear(src: np.ndarray, origin: tuple[int, int], coords: np.ndarray,
                    hit: np.ndarray) -> np.ndarray:
    """Bilinear samples of premultiplied ``src`` (placed at ``origin``) at continuous ``coords``.

    Outside ``src`` counts as transparent.  Returns float32 (h, w, C); 0 where not ``hit``.
    """
    out = np.zeros(coords.shape[:2] + (src.shape[2],), np.float32)
    _sample(np.ascontiguousarray(src, np.float32), int(origin[0]), int(origin[1]),
            coords, hit, out)
    return out
