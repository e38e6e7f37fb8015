"""Lasso (polygon) selection with antialiased edges.

Fill rule: **even-odd** — where a self-intersecting lasso crosses itself, the
regions it encloses an odd number of times are selected.  Coverage at the edge is
the fraction of 16 sub-pixel samples inside the polygon, placed as 16 rooks (one
per sixteenth of the pixel in x and in y), so edges of every direction get 1/16
steps of coverage.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage
from skimage.draw import line, polygon as draw_polygon

from ..errors import PosecoreError
from ..geometry import points_in_polygon
from ..spec import points

SAMPLES = 16
#: 16 rooks: sample i at x = (i + 0.5) / 16, y = ((5 i) mod 16 + 0.5) / 16
ROOKS = np.column_stack([(np.arange(SAMPLES) + 0.5) / SAMPLES,
                         ((np.arange(SAMPLES) * 5) % SAMPLES + 0.5) / SAMPLES])


def rasterize_polygon(poly: np.ndarray, height: int, width: int) -> np.ndarray:
    """Soft coverage (H, W) float32 of an even-odd polygon in pixel coordinates."""
    poly = np.asarray(poly, np.float64)
    cov = np.zeros((height, width), np.float32)
    # Pixel centres are at +0.5: sample row r at y = r + 0.5.
    rr, cc = draw_polygon(poly[:, 1] - 0.5, poly[:, 0] - 0.5, shape=(height, width))
    cov[rr, cc] = 1.0
    band = np.zeros((height, width), bool)
    closed = np.vstack([poly, poly[:1]])
    for (x0, y0), (x1, y1) in zip(closed[:-1], closed[1:]):
        # clip the edge's samples to a generous box before drawing
        r, c = line(int(np.floor(y0)), int(np.floor(x0)), int(np.floor(y1)), int(np.floor(x1)))
        ok = (r >= 0) & (r < height) & (c >= 0) & (c < width)
        band[r[ok], c[ok]] = True
    band = ndimage.binary_dilation(band, iterations=1)
    ys, xs = np.nonzero(band)
    if ys.size:
        sub = np.column_stack([(xs[:, None] + ROOKS[None, :, 0]).ravel(),
                               (ys[:, None] + ROOKS[None, :, 1]).ravel()])
        inside = points_in_polygon(sub, poly).reshape(len(xs), SAMPLES)
        cov[ys, xs] = inside.mean(axis=1)
    return cov


class PolygonSource:
    """``{"op": ..., "polygon": [[x, y], ...]}``: a lasso, at least 3 points."""

    name = "polygon"

    def parse(self, raw, where, base_dir):
        pts = points(raw, where)
        if len(pts) < 3:
            raise PosecoreError(f"{where}: a lasso needs at least 3 points, got {len(pts)}")
        return pts

    def coverage(self, params, layer, where):
        h, w = layer.shape[:2]
        return rasterize_polygon(np.asarray(params, np.float64), h, w)
