"""Soft shading towards a new silhouette: measured on a region's known pixels, rebuilt along the edge.

Soft shading darkens a body towards its edge.  Where the hole's fill draws a silhouette anew
(the arm hid the body's side), a harmonic fill of the colour stays as light as the ring;
:func:`edge_shading` measures how lightness falls with the distance to the backdrop on the known
pixels and gives the factors that take it out of the known colour and put it back at the
distance to the new edge (:func:`edge_distances`), trusted less where that edge is guessed.
Used by :mod:`.illustration` for untextured opaque regions.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage


#: the new silhouette is drawn from evidence within this many px of a drawn curve
EVIDENCE = 2.5
#: weight of the distance to the whole new silhouette (guessed parts too) against the distance
#: to its evidence (the known backdrop and the silhouette along drawn curves)
GUESSED = 0.7


def edge_distances(domain, known, cls, info, label, drawn=None):
    """Distances to the backdrop (clear classes), px: to the new silhouette (on the labelled
    crop) as far as it is trusted, and on the known pixels only; the distance to the domain.
    None when no class is clear or every class is.

    The silhouette in the domain is evidence where it runs along a drawn curve (continued
    line ends, within :data:`EVIDENCE` px of ``drawn``); elsewhere it is the harmonic guess,
    which may lie far inside or outside the hidden edge (13 px inside a torso's side under
    a bent arm).  The distance to the silhouette is the mean, weighted :data:`GUESSED`, of
    the distance to all of it and the distance to its evidence (the known backdrop and the
    silhouette along drawn curves): 0 at an edge drawn from evidence, a share of the distance
    to the evidence at a guessed one, so shading darkens less towards a guess.  ``drawn``
    None: all of it is trusted.
    """
    clear = np.array([c["clear"] for c in info])
    if clear.all() or not clear.any():
        return None
    full = np.where(domain, label, cls)
    backdrop = (full >= 0) & clear[np.maximum(full, 0)]
    known_backdrop = known & (cls >= 0) & clear[np.maximum(cls, 0)]
    to_edge = ndimage.distance_transform_edt(~backdrop)
    if drawn is not None:
        near_drawn = ndimage.distance_transform_edt(~drawn) <= EVIDENCE if drawn.any() else drawn
        evidenced = known_backdrop | (backdrop & domain & near_drawn)
        to_edge = GUESSED * to_edge + (1.0 - GUESSED) * ndimage.distance_transform_edt(~evidenced)
    return (to_edge, ndimage.distance_transform_edt(~known_backdrop),
            ndimage.distance_transform_edt(~domain))


#: shading towards the silhouette is measured up to this distance from it, px
SHADE_REACH = 24
#: and rebuilt when the lightness next to the edge is at most this share of the interior's
SHADE_DARKER = 0.92
#: a distance (1 px bin) counts with at least this many known pixels
SHADE_SAMPLES = 6
#: a profile rising by more than this between neighbouring distances is not a falloff
SHADE_STEP = 0.06


def edge_shading(lum, src, to_edge, to_known_edge, to_domain):
    """Multiplicative shading by the distance to the silhouette, or None.

    Soft shading darkens a body towards its edge; a silhouette drawn anew in the domain has
    no known pixels beside it, so a harmonic fill of the colour stays as light as the ring.
    The profile is measured on the region's known pixels ``src`` whose distance to the known
    backdrop is reliable (shorter than their distance to the domain, where a hidden edge may lie
    nearer): the median lightness per 1 px of distance up to :data:`SHADE_REACH` (at least
    :data:`SHADE_SAMPLES` pixels a distance), made non-decreasing inwards and 1 at
    :data:`SHADE_REACH`.  It is used when it has no step (:data:`SHADE_STEP`) and the pixels
    next to the edge are at most :data:`SHADE_DARKER` of the interior.

    Returns
    -------
    (known, new) : tuple of (H, W) ndarray, or None
        The factor at each known pixel's distance to the edge (the reliable one, else at least
        its distance to the domain) and at each pixel's distance to the labelled silhouette
        ``to_edge``: the region is filled as colour / ``known`` and multiplied by ``new``, so the
        darkening is rebuilt along the new edge.
    """
    fit = src & (to_known_edge < to_domain)
    d = np.minimum(to_known_edge[fit], SHADE_REACH + 1).astype(np.int64)
    if d.size < 4 * SHADE_SAMPLES:
        return None
    v = lum[fit]
    far = v[d > SHADE_REACH]
    if far.size < SHADE_SAMPLES:
        return None
    top = float(np.median(far))
    prof = np.ones(SHADE_REACH + 2)
    for b in range(1, SHADE_REACH + 1):
        sel = d == b
        if sel.sum() >= SHADE_SAMPLES:
            prof[b] = float(np.median(v[sel])) / max(top, 1e-6)
        else:
            prof[b] = np.nan
    # bins without samples take the next bin inwards; then non-decreasing inwards, at most 1
    for b in range(SHADE_REACH, 0, -1):
        if not np.isfinite(prof[b]):
            prof[b] = prof[b + 1]
    prof = np.minimum.accumulate(prof[::-1])[::-1]
    prof[0] = prof[1]
    # continuous with the interior: the deepest measured distance is the region's own light
    prof[:SHADE_REACH + 1] = np.minimum(prof[:SHADE_REACH + 1] / max(prof[SHADE_REACH], 1e-6), 1.0)
    prof[SHADE_REACH + 1] = 1.0
    if np.abs(np.diff(prof[1:SHADE_REACH + 1])).max() > SHADE_STEP:
        return None  # a step: samples of differently lit parts, not a falloff towards the edge
    if prof[1:4].mean() > SHADE_DARKER:
        return None
    def factor(dist):
        return np.clip(np.interp(np.clip(dist, 0, SHADE_REACH + 1), np.arange(SHADE_REACH + 2), prof), 0.2, 1.0)
    # a known pixel whose distance to the known backdrop is not reliable lies at least as far
    # from the hidden edge as from the domain
    known_dist = np.where(to_known_edge < to_domain, to_known_edge, np.maximum(to_edge, to_domain))
    return factor(known_dist), factor(to_edge)
