"""Lasso (polygon) selection with antialiased edges.

Fill rule: **even-odd** — where a self-intersecting lasso crosses itself, the
regions it encloses an odd number of times are selected.  Coverage at the edge is
the fraction of 16 sub-pixel samples inside the polygon, placed as 16 rooks (one
per sixteenth of the pixel in x and in y), so edges of every direction get 1/16
steps of coverage.
"""
from __future__ import annotations

import numpy as np

from ..errors import PosecoreError
from ..limits import Limits
from ..spec import points

SAMPLES = 16
#: 16 rooks: sample i at x = (i + 0.5) / 16, y = ((5 i) mod 16 + 0.5) / 16
ROOKS = np.column_stack([(np.arange(SAMPLES) + 0.5) / SAMPLES,
                         ((np.arange(SAMPLES) * 5) % SAMPLES + 0.5) / SAMPLES])


def rasterize_polygon(poly: np.ndarray, height: int, width: int,
                      box: tuple[int, int, int, int] | None = None) -> np.ndarray:
    """Soft coverage (H, W) float32 of an even-odd polygon in pixel coordinates.

    With ``box = (x0, y0, x1, y1)`` only that window of the (H, W) canvas is rasterised
    (an array of ``(y1 - y0, x1 - x0)``, the same values as that window of the whole): the
    cost is the window's, whatever the canvas.

    Every pixel's 16 samples are tested by scanlines: the samples with the same
    sub-row offset lie on one horizontal line, each polygon edge toggles the
    inside state of the samples right of where it crosses that line, and a running
    parity along the line gives inside/outside.  The cost is the number of
    (edge, scanline) crossings plus the pixels, never edges x samples.
    """
    poly = np.asarray(poly, np.float64)
    if box is not None:  # the window is a canvas of its own, the polygon moved onto it
        x0, y0, x1, y1 = box
        return rasterize_polygon(poly - np.array([x0, y0], np.float64) if len(poly) else poly,
                                 max(y1 - y0, 0), max(x1 - x0, 0))
    cov = np.zeros((height, width), np.float32)
    if len(poly) < 3 or height <= 0 or width <= 0:
        return cov
    a, b = poly, np.roll(poly, -1, axis=0)
    keep = a[:, 1] != b[:, 1]  # horizontal edges cross no scanline
    a, b = a[keep], b[keep]
    # scanline j (0 <= j < 16 H) is at y = (j + 0.5) / 16; it holds sample i = 13 m mod 16,
    # m = j mod 16, of row j // 16 (the rooks' y offset (5 i mod 16 + 0.5) / 16)
    ylo, yhi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    first = np.clip(np.ceil(ylo * SAMPLES - 0.5), 0, SAMPLES * height).astype(np.int64)
    last = np.clip(np.ceil(yhi * SAMPLES - 0.5), 0, SAMPLES * height).astype(np.int64)  # exclusive
    x_offset = ROOKS[(np.arange(SAMPLES) * 13) % SAMPLES, 0]
    rows = max(1, (1 << 22) // (SAMPLES * (width + 1)))
    for r0 in range(0, height, rows):
        r1 = min(height, r0 + rows)
        j0, j1 = r0 * SAMPLES, r1 * SAMPLES
        hit = np.nonzero((first < j1) & (last > j0))[0]
        toggles = np.zeros((j1 - j0) * (width + 1), np.uint8)  # parity only: wraps harmlessly
        for chunk in np.array_split(hit, max(1, int(np.sum(np.minimum(last[hit], j1)
                                                           - np.maximum(first[hit], j0))) // (1 << 20) + 1)):
            lo, hi = np.maximum(first[chunk], j0), np.minimum(last[chunk], j1)
            counts = hi - lo
            edge = np.repeat(chunk, counts)
            j = np.repeat(lo - np.cumsum(counts) + counts, counts) + np.arange(int(counts.sum()))
            y = (j + 0.5) / SAMPLES
            ax, ay, bx, by = a[edge, 0], a[edge, 1], b[edge, 0], b[edge, 1]
            x = ax + (y - ay) * (bx - ax) / (by - ay)
            col = np.clip(np.ceil(x - x_offset[j % SAMPLES]), 0, width).astype(np.int64)
            np.bitwise_xor.at(toggles, (j - j0) * (width + 1) + col, 1) if counts.sum() < 4096 else \
                np.bitwise_xor(toggles, (np.bincount((j - j0) * (width + 1) + col,
                                                     minlength=toggles.size) & 1).astype(np.uint8), out=toggles)
        inside = np.bitwise_xor.accumulate(toggles.reshape(j1 - j0, width + 1), axis=1)[:, :width]
        cov[r0:r1] = inside.reshape(r1 - r0, SAMPLES, width).sum(axis=1, dtype=np.uint8) * np.float32(1 / SAMPLES)
    return cov


class PolygonSource:
    """``{"op": ..., "polygon": [[x, y], ...]}``: a lasso, at least 3 points."""

    name = "polygon"

    def parse(self, raw, where, base_dir):
        cap = Limits.from_env().max_lasso_points
        if isinstance(raw, list) and len(raw) > cap:
            raise PosecoreError(f"{where}: {len(raw)} lasso points, over the cap of {cap} "
                                f"(set POSECORE_MAX_LASSO_POINTS to raise it)")
        pts = points(raw, where)
        if len(pts) < 3:
            raise PosecoreError(f"{where}: a lasso needs at least 3 points, got {len(pts)}")
        return pts

    def coverage(self, params, layer, where):
        h, w = layer.shape[:2]
        return rasterize_polygon(np.asarray(params, np.float64), h, w)

    def bounds(self, params, layer, where):
        """The polygon's pixel box on the canvas: nothing outside it is selected."""
        h, w = layer.shape[:2]
        return polygon_box(np.asarray(params, np.float64), w, h)

    def coverage_in(self, params, layer, box, where):
        h, w = layer.shape[:2]
        return rasterize_polygon(np.asarray(params, np.float64), h, w, box)


def polygon_box(poly: np.ndarray, width: int, height: int) -> tuple[int, int, int, int]:
    """``(x0, y0, x1, y1)``: the pixels a polygon can cover, clipped to the canvas."""
    lo, hi = np.floor(poly.min(axis=0)), np.ceil(poly.max(axis=0))
    x0, y0 = int(min(max(lo[0], 0), width)), int(min(max(lo[1], 0), height))
    return x0, y0, int(min(max(hi[0], x0), width)), int(min(max(hi[1], y0), height))
