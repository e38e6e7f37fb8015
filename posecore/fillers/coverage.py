"""The alpha and colour rules every posecore filler shares.

Known pixels are the pixels outside ``avoid``; nothing inside ``avoid`` (the
parts' rest footprints, which hold remnants of the moved part) is ever read.
The fill domain is every connected component of ``avoid`` that contains hole
pixels; only the hole pixels of it are written.

**Coverage (alpha).**  The vacated area is split into "covered" and "empty"
by the known pixels around it, then the split is made crisp:

1. Known pixels are classed *opaque* (alpha >= 0.5) or *clear* (alpha < 0.5).
2. ``p`` = harmonic fill of the opaque indicator (1 / 0) from all known
   neighbours: the 0.5 level set of ``p`` runs roughly midway between the
   opaque and the clear parts of the ring, i.e. every hole pixel goes to the
   class of the nearer side ("nearest known region", but smooth).
3. The silhouette is ``p >= 0.5`` with a 1 px antialiased edge: the coverage
   weight is ``clip(0.5 + (p - 0.5) / |grad p|, 0, 1)``, i.e. the pixel's
   signed distance to the level set, as a box-filtered step.
4. Inside each class alpha is the harmonic fill of that class's own alpha
   values (known antialiased edge pixels, those within 2 px of the other
   class, are left out), so an opaque body stays exactly 1, empty
   background stays exactly 0, and a uniformly translucent layer (all
   clear, say alpha 0.4) is filled with 0.4 rather than dropped.  Faint
   stray alpha in the ring does not haze the fill: a filled clear value below
   1/255 is snapped to 0, a filled opaque value above 254/255 to 1.
   ``alpha = c * alpha_opaque + (1 - c) * alpha_clear`` with ``c`` from 3.

Hence where a part stuck out over empty background, the vacated pixels become
transparent again; where it lay over the body they become opaque.

**Colour.**  Colour is filled in straight (unpremultiplied) space with each
known neighbour weighted by ``min(1, alpha / full)**2``, ``full`` being 0.5
or the largest alpha on the ring if that is smaller: transparent pixels carry
no colour and are walls, faint antialiased fringes count little, opaque
pixels (and the pixels of a uniformly translucent layer) count fully, as
Dirichlet data, so that flat colour and linear ramps are reproduced exactly.
The straight colour is then premultiplied by the alpha above.  ``diffusion``
uses the weighted harmonic fill for it; ``exemplar`` starts from that fill and
re-synthesises the colour from patches, keeping this alpha.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

#: alpha at or above which a known pixel belongs to the body ("opaque" class)
OPAQUE = 0.5

#: filled class alphas this close to 0 (clear) or 1 (opaque) are snapped there
SNAP = 1.0 / 255.0

#: known pixels within this many pixels (chessboard) of the other class are edge pixels
EDGE_BAND = 2

_BAND = np.ones((2 * EDGE_BAND + 1,) * 2, dtype=bool)


def fill_domain(hole, avoid):
    """The pixels solved for: the 4-connected components of ``avoid`` touching ``hole``.

    Parameters
    ----------
    hole, avoid : (H, W) bool ndarray
        ``hole`` must lie inside ``avoid``.

    Returns
    -------
    (H, W) bool ndarray
    """
    labels, _ = ndimage.label(avoid)
    keep = np.unique(labels[hole])
    keep = keep[keep > 0]
    lut = np.zeros(labels.max() + 1, dtype=bool)
    lut[keep] = True
    return lut[labels]


def bbox(mask, pad):
    """The bounding box of ``mask`` grown by ``pad`` pixels, clipped to the image.

    Parameters
    ----------
    mask : (H, W) bool ndarray
        Must have at least one True pixel.
    pad : int
        Margin on every side.

    Returns
    -------
    tuple of slice
        ``(rows, cols)``, usable as ``array[box]``.
    """
    rows = np.flatnonzero(mask.any(axis=1))
    cols = np.flatnonzero(mask.any(axis=0))
    h, w = mask.shape
    return (slice(max(rows[0] - pad, 0), min(rows[-1] + pad + 1, h)),
            slice(max(cols[0] - pad, 0), min(cols[-1] + pad + 1, w)))


def straight(layer):
    """Premultiplied RGBA -> straight RGB (0 where alpha is 0), float64."""
    a = layer[..., 3:4].astype(np.float64)
    rgb = layer[..., :3].astype(np.float64)
    return np.where(a > 0, rgb / np.where(a > 0, a, 1.0), 0.0)


def fill_alpha(layer, domain, known, solve):
    """Alpha in the fill domain by the coverage rule (see the module docstring).

    Parameters
    ----------
    layer : (H, W, 4) float ndarray
        Premultiplied RGBA; only ``known`` pixels are read.
    domain, known : (H, W) bool ndarray
        Pixels to fill, pixels that may be read (disjoint).
    solve : callable
        ``solve(domain, known, weights, values, default) -> (N, C)``, e.g.
        :func:`posecore.fillers.diffusion.weighted_harmonic`.

    Returns
    -------
    (H, W) float64 ndarray
        Filled alpha on ``domain``, the layer's alpha on ``known``, 0 elsewhere.
    """
    alpha = np.where(known, layer[..., 3].astype(np.float64), 0.0)
    opaque = known & (alpha >= OPAQUE)
    clear = known & ~opaque
    edge = (opaque & ndimage.binary_dilation(clear, _BAND)) | \
           (clear & ndimage.binary_dilation(opaque, _BAND))
    ones = np.ones(alpha.shape)
    p_dom = solve(domain, known, ones, opaque.astype(np.float64), 0.0)[:, 0]
    hi = solve(domain, known, (opaque & ~edge).astype(np.float64), alpha, 1.0)[:, 0]
    lo = solve(domain, known, (clear & ~edge).astype(np.float64), alpha, 0.0)[:, 0]

    hi = np.where(hi > 1.0 - SNAP, 1.0, hi)
    lo = np.where(lo < SNAP, 0.0, lo)
    p = opaque.astype(np.float64)
    p[domain] = p_dom
    gy, gx = np.gradient(p)
    g = np.hypot(gy, gx)[domain]
    with np.errstate(divide="ignore", invalid="ignore"):
        sd = np.where(g > 1e-9, (p_dom - 0.5) / g, np.sign(p_dom - 0.5) * np.inf)
    c = np.clip(0.5 + sd, 0.0, 1.0)
    c = np.where(np.isnan(c), 0.0, c)
    out = alpha.copy()
    out[domain] = np.clip(c * hi + (1.0 - c) * lo, 0.0, 1.0)
    return out


def fill_colour(layer, domain, known, solve):
    """Straight RGB in the fill domain, from known pixels weighted by their opacity.

    The parameters are those of :func:`fill_alpha`.

    Returns
    -------
    (H, W, 3) float64 ndarray
        Straight colour on ``domain`` and ``known``, 0 elsewhere.
    """
    rgb = np.where(known[..., None], straight(layer), 0.0)
    a = np.where(known, layer[..., 3].astype(np.float64), 0.0)
    ring = known & ndimage.binary_dilation(domain)
    full = min(OPAQUE, float(a[ring].max())) if ring.any() else 1.0
    w = np.clip(a / max(full, 1e-6), 0.0, 1.0) ** 2
    rgb[domain] = solve(domain, known, w, rgb, 0.0)
    return rgb


def fill_rgba(layer, domain, known, solve):
    """Premultiplied RGBA filled on ``domain`` by the shared alpha and colour rules.

    Returns
    -------
    (H, W, 4) float32 ndarray
        The filled values on ``domain``; a copy of ``layer`` elsewhere.
    """
    alpha = fill_alpha(layer, domain, known, solve)
    rgb = fill_colour(layer, domain, known, solve)
    out = np.array(layer, dtype=np.float32, copy=True)
    a = alpha[domain]
    out[domain, :3] = np.clip(rgb[domain] * a[:, None], 0.0, 1.0)
    out[domain, 3] = a
    return out
