"""``illustration``: fill a vacated area region by region, continuing the lines across it.

Made for illustration, where regions are flat or softly shaded and bounded by ink
lines and colour edges (``auto`` uses it).  The steps, all on a crop (the hole's
bounding box plus a context margin of a third of its size, :data:`MIN_MARGIN` to
:data:`MAX_MARGIN` px), never on the whole canvas:

1. **Segment** the known pixels of the crop into ink strokes and classes of regions
   (:mod:`.regions`).  The *domain* is the unknown pixels around the hole (the
   connected components of ``avoid`` that contain hole pixels).
2. **Continue the lines** that enter the domain (:mod:`.continuation`): ink strokes and class boundaries are
   paired across it and joined by curves, corners or U turns (:mod:`.strokes`; ink
   lines by region group, :func:`.regions.region_groups`, so a cel-shaded region's
   outline is one line whatever tone lies beside it); ink curves are drawn with the
   stroke's own colour and width; every curve is a wall.  A line left unpaired runs on
   straight across the domain when it lies inside a body (shadow edges, folds) or is the
   figure's edge without ink (backdrop on one side, body on the other).
3. **Label** the domain: first the silhouette, a harmonic fill of "opaque" (known
   ink and opaque classes 1, clear classes 0; the drawn curves reflecting) cut at
   0.5; then each class's indicator is diffused harmonically from its known pixels
   into the domain, walls (known ink, the drawn curves) reflecting (Neumann), and
   every pixel takes the class of its side of the silhouette whose indicator is
   highest.  So a pixel gets the class of the region it lies in, never one across a
   line.
4. **Fill each region from itself**: straight colour and alpha by a harmonic fill of
   that class's own known pixels only (pixels next to ink or other classes left out),
   inside that class's part of the domain; an untextured opaque class whose known pixels
   darken towards the backdrop (soft shading) is filled as colour over that darkening and
   multiplied back by it at the distance to the new silhouette, trusted less where it is
   guessed, not drawn along continued lines (:func:`edge_shading`, :func:`_edge_distances`).
   A class whose ring is grained (the robust
   std of its fine detail above :data:`TEXTURE`, :func:`grain`) then gets its grain
   re-synthesised by PatchMatch (:func:`posecore.fillers.exemplar.synthesise`) from
   patches lying wholly inside that class, laid over the harmonic fill's shading
   (detail finer than :data:`GRAIN_SIGMA` only).  A class that is clear on the ring
   (alpha < 0.5, the backdrop) fills with its own alpha, so a transparent backdrop
   stays transparent.  Where an opaque class meets a clear one without ink the
   silhouette gets a 1 px antialiased edge
   (the coverage rule of :mod:`.coverage` on the summed indicators).  A thick outline
   drawn as a dark region of its own is continued along the new silhouette
   (:func:`_outline_band`), and a patterned opaque backdrop (wallpaper) is one region
   re-synthesised by patches of itself (:func:`patterned`).  Parts of the hole far apart
   are filled each on its own crop (:func:`separate`); a crop above :data:`SCALE_ABOVE`
   pixels (a limb of a poster-sized picture) on a coarser grid (:func:`fill_scaled`).
5. **Ink over**: the drawn curves are composited over the filled regions.

Only hole pixels change; nothing in ``avoid`` is read.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from .base import FillerBase
from .continuation import continue_lines, outline
from .coverage import bbox, fill_domain, straight
from .diffusion import weighted_harmonic
from .regions import RING, classes, edge_mask, ink_mask, lightness
from .strokes import draw

MIN_MARGIN = 24
MAX_MARGIN = 64
#: a class is textured when the grain of its ring (the robust std, 1.4826 x the median absolute
#: deviation, of its colour minus its Gaussian blur at sigma 1.5; the largest over R, G, B)
#: exceeds this: painted grain lies everywhere, while the few antialiased edge pixels of flat or
#: shaded art do not move a median
TEXTURE = 0.028
#: a class on the ring in at least this many pieces of median size within PIECE px is a
#: piece of a pattern (see :func:`patterned`)
PIECES = 5
PIECE = (50, 400)
#: pattern sources lie farther than this from every other region, px
INK_AWAY = 5
#: an opaque piece wholly inside the crop, over a clear backdrop, smaller than this share of
#: the crop's opaque pixels is a fragment (see :func:`fragments`)
FRAGMENT = 0.05


def crop_box(hole):
    """The hole's bounding box plus the context margin (see the module docstring)."""
    r = bbox(hole, 0)
    extent = max(r[0].stop - r[0].start, r[1].stop - r[1].start)
    return bbox(hole, int(np.clip(extent // 3, MIN_MARGIN, MAX_MARGIN)))


def _label(domain, wall, known, cls, info, ink):
    """Class per domain pixel (-1 for none) and the opaque indicator ``p`` (see below).

    First the silhouette: ``p`` is the harmonic fill of "opaque" (ink and opaque classes 1,
    clear classes 0) and a pixel is opaque where ``p >= 0.5`` (ink is part of the figure).
    Then, among the opaque (clear) pixels, the opaque (clear) class whose harmonic
    indicator is highest, ink reflecting.
    """
    n = len(info)
    free = domain & ~wall
    src = known & (cls >= 0)
    clear = np.array([c["clear"] for c in info])
    ones = np.ones(cls.shape)
    if n == 1:
        label = np.where(domain, 0, -1)
        return label, np.full(cls.shape, 0.0 if clear[0] else 1.0)
    onehot = np.zeros(cls.shape + (n,))
    ys, xs = np.nonzero(src)
    onehot[ys, xs, cls[ys, xs]] = 1.0
    soft = np.zeros(cls.shape + (n,))
    soft[free] = weighted_harmonic(free, src, ones, onehot, 0.0, coarse=True)
    total = soft.sum(axis=-1)
    reached = free & (total > 1e-9)
    if clear.any() and not clear.all():
        body = known & (ink | ((cls >= 0) & ~clear[np.maximum(cls, 0)]))
        p = np.where(body, 1.0, 0.0)
        p[free] = weighted_harmonic(free, src | (known & ink), ones, body.astype(float), 0.0,
                                   coarse=True)[:, 0]
        side = p >= 0.5
        soft = np.where((side[..., None] == ~clear[None, None, :]), soft, -1.0)
    else:
        p = np.full(cls.shape, 0.0 if clear.all() else 1.0)
    label = np.where(reached, soft.argmax(axis=-1), -1)
    # walls and unreached pixels take their nearest labelled neighbour
    todo = domain & (label < 0)
    have = label >= 0
    if todo.any() and have.any():
        idx = ndimage.distance_transform_edt(~have, return_distances=False, return_indices=True)
        label[todo] = label[idx[0], idx[1]][todo]
        p[todo] = p[idx[0], idx[1]][todo]
    return label, p


def fragments(rgba, known, near):
    """Opaque known pieces that are left-overs of the cut part, not bodies to grow.

    A lasso that misses a sliver of the moved part's outline leaves it on the backdrop
    beside the hole; grown into the hole it makes a blob.  A fragment is a connected
    piece of opaque known pixels (alpha >= 0.5) that touches the ring ``near``, lies
    wholly inside the crop (a body enters a crop across its border) and holds less
    than :data:`FRAGMENT` of the crop's opaque known pixels, and is dark (its mean at most
    :data:`BAND_DARK` light: ink; a body's corner cut off by the footprint keeps its
    region); only over a clear backdrop.
    """
    opaque = known & (rgba[..., 3] >= 0.5)
    if not (known & ~opaque).any() or not opaque.any():
        return np.zeros(known.shape, bool)
    lab, n = ndimage.label(opaque, structure=np.ones((3, 3)))
    size = np.bincount(lab.ravel(), minlength=n + 1)
    border = np.zeros(n + 1, bool)
    border[np.unique(np.concatenate([lab[0], lab[-1], lab[:, 0], lab[:, -1]]))] = True
    touch = np.zeros(n + 1, bool)
    touch[np.unique(lab[near & opaque])] = True
    light = ndimage.mean(lightness(rgba), lab, np.arange(n + 1))
    small = (size < FRAGMENT * opaque.sum()) & touch & ~border & (np.asarray(light) <= BAND_DARK)
    small[0] = False
    return small[lab]


def _textured(rgba, ring):
    if ring.sum() < 64:
        return False
    rgb = rgba[..., :3].astype(np.float64)
    blur = ndimage.gaussian_filter(rgb, (1.5, 1.5, 0))  # each channel on its own
    inner = ndimage.binary_erosion(ring, iterations=2)
    if inner.sum() < 32:
        return False
    return grain(rgb - blur, inner) > TEXTURE


def grain(detail, mask):
    """Robust std (1.4826 x the median absolute deviation) of ``detail`` (H, W, 3) on ``mask``,
    the largest over the channels."""
    d = detail[mask]
    return float((1.4826 * np.median(np.abs(d - np.median(d, axis=0)), axis=0)).max())


def _fill_regions(layer, domain, known, ink, cls, info, label, near, seed, drawn=None):
    """Straight colour (H, W, 3) and alpha (H, W) on the domain, region by region (``drawn``:
    the pixels of the drawn curves, the silhouette's evidence, :func:`_edge_distances`)."""
    rgb = straight(layer)
    alpha = layer[..., 3].astype(np.float64)
    out_rgb = np.zeros(rgb.shape)
    out_a = np.zeros(alpha.shape)
    # a source pixel is a core pixel of its class: no known pixel of its 3x3 neighbourhood is
    # of another class or ink (antialiased mixtures); unknown neighbours do not count
    h, w = cls.shape
    pad_c = np.pad(cls, 1, constant_values=-1)
    pad_k = np.pad(known, 1, constant_values=False)
    same = np.ones(cls.shape, bool)
    for dy, dx in ((0, 1), (1, 0), (0, -1), (-1, 0), (1, 1), (-1, -1), (1, -1), (-1, 1)):
        nc = pad_c[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
        nk = pad_k[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
        same &= ~nk | (nc == cls)
    core = known & (cls >= 0) & same
    values = np.concatenate([rgb, alpha[..., None]], -1)
    to_edge = _edge_distances(domain, known, cls, info, label, drawn)
    lum = lightness(layer)
    for k in np.unique(label[domain]):
        if k < 0:
            continue
        part = domain & (label == k)
        src = core & (cls == k)
        if not src.any():
            src = known & (cls == k)
        shade = None
        textured = not info[k]["clear"] and _textured(layer, src & near)
        if to_edge is not None and not info[k]["clear"] and not textured:
            shade = edge_shading(lum, src, *to_edge)
        vals = values if shade is None else np.concatenate([rgb / shade[0][..., None], alpha[..., None]], -1)
        filled = weighted_harmonic(part, src, np.ones(cls.shape), vals,
                                   [*info[k]["colour"], 0.0 if info[k]["clear"] else 1.0], coarse=True)
        if shade is not None:
            filled[:, :3] *= shade[1][part][:, None]
        out_rgb[part] = np.clip(filled[:, :3], 0, 1)
        out_a[part] = np.clip(filled[:, 3], 0, 1)
        if info[k]["clear"]:
            continue
        a_part = out_a[part]
        out_a[part] = np.where(a_part > 1 - 1 / 255, 1.0, a_part)
        if textured:
            _resynthesise(layer, src, part, out_rgb, out_a, seed, grain_only=True)
    out_a[domain & (out_a < 1 / 255)] = 0.0
    _fill_pattern(layer, domain, ink, cls, info, label, near, seed, out_rgb, out_a)
    return out_rgb, out_a


#: the new silhouette is drawn from evidence within this many px of a drawn curve
EVIDENCE = 2.5
#: weight of the distance to the whole new silhouette (guessed parts too) against the distance
#: to its evidence (the known backdrop and the silhouette along drawn curves)
GUESSED = 0.7


def _edge_distances(domain, known, cls, info, label, drawn=None):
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


def patterned(cls, info, near, rgba=None, ink=None):
    """The classes that are pieces of a patterned backdrop (an opaque layer: no class is
    clear; on a figure over a clear backdrop none is), as a bool array per class.

    A class is one when on the ring ``near`` it falls into at least :data:`PIECES` connected
    pieces of median size within :data:`PIECE` pixels (stripes, checks, large dots of a
    wallpaper; the specks of painted texture are smaller), or when it holds at least
    :data:`PIECES` dots (:func:`dots`) touching the ring, alike in size (the upper quartile of
    their sizes at most :data:`DOT_ALIKE` times the lower: a printed pattern's dots are one
    shape, the specks of painted texture are not): small dots that segmentation could not keep
    as regions (taken as ink, or merged into the class around them, or into a class of their
    own colour elsewhere) are the pattern's too.
    """
    out = np.zeros(len(info), bool)
    if any(c["clear"] for c in info):  # a backdrop the figure stands on, not a painted body
        return out
    rgb = None if rgba is None else straight(rgba)
    for k, c in enumerate(info):
        lab, n = ndimage.label(near & (cls == k))
        if n >= PIECES:
            size = np.bincount(lab.ravel())[1:]
            out[k] = PIECE[0] <= float(np.median(size)) < PIECE[1]
        ring_k = near & (cls == k)
        # (around PIECES dots there are at least half their pixels' worth of the class's own)
        if not out[k] and rgba is not None and ring_k.sum() >= PIECES * DOT[0] // 2:
            # dots inside the class touching the ring lie within a dot's extent of its ring pixels
            win = bbox(ring_k, int(np.sqrt(DOT[1])) + 1)
            size = dots(rgba[win], cls[win], info, k, near[win], None if ink is None else ink[win],
                        rgb=rgb[win])
            if size.size >= PIECES:
                q1, q3 = np.percentile(size, [25, 75])
                out[k] = q3 <= DOT_ALIKE * q1
    return out


#: a dot of a pattern holds DOT[0] up to DOT[1] pixels, and this share of the pixels around it
#: are its backdrop's
DOT = (16, 400)
DOT_AROUND = 0.75
#: the dots of a pattern are alike: upper quartile of their sizes over the lower at most this
DOT_ALIKE = 1.5


def dots(rgba, cls, info, k, near, ink=None, labels=False, rgb=None):
    """Dots inside class ``k`` that touch the ring ``near``: connected pieces of known pixels unlike
    it (ink, another class, or its own pixels whose straight colour is more than :data:`.SAME`
    from its colour) of :data:`DOT` pixels, with at least :data:`DOT_AROUND` of the known
    pixels around each of class ``k``; none when fewer than :data:`PIECES` pieces are of that
    size and touch the ring.

    Returns the dots' sizes in pixels (``labels=False``) or the bool mask of their pixels.
    ``rgb`` is ``straight(rgba)`` when the caller has it.
    """
    from .regions import SAME
    none = np.zeros(cls.shape, bool) if labels else np.zeros(0, np.int64)
    known = cls >= 0 if ink is None else (cls >= 0) | ink
    own = known & (cls == k)
    colour = np.asarray(info[k]["colour"], float)
    rgb = straight(rgba) if rgb is None else rgb
    off = own & (np.abs(rgb - colour).max(axis=-1) > SAME)
    unlike = known & ((cls != k) | off)
    lab, n = ndimage.label(unlike)
    size = np.bincount(lab.ravel(), minlength=n + 1)
    touch = np.zeros(n + 1, bool)
    touch[np.unique(lab[near & unlike])] = True
    ok = (size >= DOT[0]) & (size < DOT[1]) & touch
    ok[0] = False
    if ok.sum() < PIECES:
        return none
    lab = np.where(ok[lab], lab, 0)  # only the candidates' surroundings are looked at
    around = ndimage.binary_dilation(lab > 0) & ~unlike & known
    beside = ndimage.grey_dilation(lab, size=(3, 3))
    total = np.bincount(beside[around], minlength=n + 1)
    mine = np.bincount(beside[around & own & ~off], minlength=n + 1)
    ok &= mine >= DOT_AROUND * np.maximum(total, 1)
    return ok[lab] & (lab > 0) if labels else size[ok]


def _fill_pattern(layer, domain, ink, cls, info, label, near, seed, out_rgb, out_a):
    """Re-synthesise, by patches of the pattern itself, the domain pixels whose class is a
    piece of a pattern (:func:`patterned`): the pattern's classes and their dots are one
    region there."""
    pat = patterned(cls, info, near, layer, ink)
    if not pat.any():
        return
    part = domain & (label >= 0) & pat[np.maximum(label, 0)]
    # sources: the pattern's pixels, its dots and the ink drawn in it (dark stripes), away from
    # every other region by more than an outline's width
    inside = np.zeros(cls.shape, bool)
    for k in np.flatnonzero(pat):
        inside |= dots(layer, cls, info, k, np.ones(cls.shape, bool), ink, labels=True)
    other = (cls >= 0) & ~pat[np.maximum(cls, 0)] & ~inside
    known = ~domain & ((cls >= 0) | ink)
    src = known & ~(domain | other) & ~ndimage.binary_dilation(other, iterations=INK_AWAY)
    src &= (cls < 0) | pat[np.maximum(cls, 0)] | inside
    if part.sum() < 16 or src.sum() < 64:
        return
    _resynthesise(layer, src, part, out_rgb, out_a, seed)


#: a textured class keeps the harmonic fill's shading (its colour blurred by a Gaussian of
#: this sigma, px) and takes only the finer grain from the re-synthesised patches
GRAIN_SIGMA = 4.0


def _resynthesise(layer, src, part, out_rgb, out_a, seed, grain_only=False):
    """Straight colour ``out_rgb`` on ``part`` re-synthesised by patches lying wholly in
    ``src`` (:func:`posecore.fillers.exemplar.synthesise`), the harmonic fill as its start
    and the alpha ``out_a`` kept; in place.

    With ``grain_only`` only the patches' detail finer than :data:`GRAIN_SIGMA` is taken and
    laid over the harmonic fill's own shading (a painted region: its grain re-synthesised, its
    light and colour continued from its ring, never carried in from a distant part of it).
    """
    from .exemplar import synthesise
    est = np.zeros(layer.shape, np.float32)
    est[src] = layer[src]
    est[part, :3] = out_rgb[part] * out_a[part, None]
    est[part, 3] = out_a[part]
    res = synthesise(est, src, part, seed=seed, sharp=grain_only)
    if res is None:
        return
    a = np.maximum(res[part, 3].astype(np.float64), 1e-6)
    synth = np.clip(res[part, :3] / a[:, None], 0, 1)
    if grain_only:
        both = src | part
        straight_res = np.zeros(layer.shape[:2] + (3,))
        straight_res[both] = res[both, :3] / np.maximum(res[both, 3:4], 1e-6)
        w = ndimage.gaussian_filter(both.astype(np.float64), GRAIN_SIGMA)
        low = ndimage.gaussian_filter(straight_res, (GRAIN_SIGMA, GRAIN_SIGMA, 0))
        low = low[part] / np.maximum(w[part], 1e-6)[:, None]
        synth = np.clip(out_rgb[part] + synth - low, 0, 1)
    out_rgb[part] = synth


def _silhouette(alpha, label, p, info, domain, cls):
    """1 px antialiased edge where an opaque class meets a clear one (no ink)."""
    clear = np.array([c["clear"] for c in info])
    if clear.all() or not clear.any():
        return alpha
    gy, gx = np.gradient(p)
    g = np.hypot(gy, gx)
    full = np.where(domain, label, cls)
    beside = ndimage.binary_dilation((full >= 0) & clear[np.maximum(full, 0)])
    opq = domain & beside & (label >= 0) & ~clear[np.maximum(label, 0)]
    with np.errstate(divide="ignore", invalid="ignore"):
        c = np.clip(0.5 + (p - 0.5) / g, 0.0, 1.0)
    edge = opq & (g > 0.05) & np.isfinite(c)
    out = alpha.copy()
    out[edge] = alpha[edge] * c[edge]
    return out


#: a dark class is the silhouette's outline when it holds this share of the opaque ring
#: pixels that touch the backdrop
BAND_SHARE = 0.6
#: widths of an outline band measured up to this many px (a band is at most 3/4 of it)
BAND_MAX = 12
#: and the band's colour at most this light (over white, 0..1)
BAND_DARK = 0.2


def _outline_band(label, cls, info, domain, ring):
    """Continue a thick outline drawn as a region of its own along the new silhouette.

    A dark class (an outline too wide to be ink, at most :data:`BAND_DARK` light) that holds :data:`BAND_SHARE` of the
    opaque ring pixels touching the backdrop outlines the figure: the opaque domain pixels
    within its width of the backdrop take that class.  The width is its pixels within
    :data:`BAND_MAX` px of the backdrop on the ring over those touching it.
    """
    clear = np.array([c["clear"] for c in info])
    if clear.all() or not clear.any():
        return label
    full = np.where(domain, label, cls)
    backdrop = (full >= 0) & clear[np.maximum(full, 0)]
    d = ndimage.distance_transform_edt(~backdrop)
    opaque = ring & (cls >= 0) & ~clear[np.maximum(cls, 0)]
    touch = opaque & (d <= 1.5)
    if touch.sum() < 8:
        return label
    share = np.bincount(cls[touch], minlength=len(info)) / touch.sum()
    k = int(share.argmax())
    if share[k] < BAND_SHARE or lightness(np.append(info[k]["colour"], 1.0)) > BAND_DARK:
        return label
    width = float((opaque & (cls == k) & (d <= BAND_MAX)).sum()) / touch.sum()
    if width > 0.75 * BAND_MAX:  # a dark region, not a band along the edge
        return label
    band = domain & (label >= 0) & ~clear[np.maximum(label, 0)] & (d <= width)
    return np.where(band, k, label)


def fill_crop(layer, hole, avoid, seed=0):
    """Fill ``hole`` of a crop; returns premultiplied RGBA (values only matter on ``hole``)."""
    known = ~avoid
    domain = fill_domain(hole, avoid)
    out = np.array(layer, np.float32, copy=True)
    if not known.any():
        out[hole] = 0.0
        return out
    rgba = np.where(known[..., None], layer.astype(np.float64), 0.0)
    near = ndimage.distance_transform_edt(~domain) <= RING
    ink = ink_mask(rgba, known)
    edges = edge_mask(rgba, known)
    cls, info = classes(rgba, known, ink, edges, near & known)
    frag = fragments(rgba, known, near)
    ink &= ~frag
    cls[frag] = -1  # neither a region nor a line: the hole beside it takes the backdrop
    if not info:
        out[hole] = 0.0
        return out
    ends, pairs = continue_lines(rgba, known, cls, info, ink, domain)
    cover, ink_rgb, wall = draw(ends, pairs, domain.shape)
    wall &= domain
    label, p = _label(domain, wall, known, cls, info, ink)
    label = _outline_band(label, cls, info, domain, near & known)
    cover, ink_rgb = outline(ends, label, cls, domain, cover, ink_rgb)
    rgb, alpha = _fill_regions(rgba, domain, known, ink, cls, info, label, near & known, seed, wall)
    alpha = _silhouette(alpha, label, p, info, domain, cls)
    prem = rgb * alpha[..., None]
    cover = np.where(domain, cover, 0.0)
    prem = ink_rgb * cover[..., None] + prem * (1.0 - cover[..., None])
    alpha = cover + alpha * (1.0 - cover)
    res = np.concatenate([np.minimum(prem, alpha[..., None]), alpha[..., None]], -1)
    out[hole] = np.clip(res[hole], 0.0, 1.0)
    return out


class IllustrationFiller(FillerBase):
    """Region-by-region fill that continues ink lines across the hole (see the module docstring).

    Parameters
    ----------
    seed : int
        Seed of the patch search in textured regions (results are deterministic).
    """

    name = "illustration"

    def __init__(self, seed=0):
        self.seed = seed

    def box(self, hole, avoid):
        return crop_box(hole)

    def fill_hole(self, layer, hole, avoid):
        """(:class:`~posecore.fillers.base.FillerBase` normalises the inputs, crops to
        :meth:`box` and keeps only the hole.)  Parts of the hole whose crops do not overlap
        (two arms far apart) are filled each on its own crop (:func:`separate`)."""
        out = np.array(layer, np.float32, copy=True)
        for part in separate(hole, avoid):
            box = crop_box(part)
            sub = out[box]
            sub[part[box]] = fill_scaled(layer[box], part[box], avoid[box], self.seed)[part[box]]
        return out


#: crops larger than this many pixels are filled on a grid coarser by an integer factor
#: (:func:`fill_scaled`)
SCALE_ABOVE = 200_000


def fill_scaled(layer, hole, avoid, seed=0):
    """:func:`fill_crop` on a crop of at most about :data:`SCALE_ABOVE` pixels.

    A larger crop (a limb of a poster-sized picture) is filled on a grid ``f`` times
    coarser (``f`` the smallest integer that brings it under the limit): the known pixels
    averaged per ``f x f`` block (a block with any unknown pixel is unknown, a block with
    any hole pixel is hole), filled by :func:`fill_crop`, and the result interpolated
    bilinearly back onto the hole's pixels.  Art that large is drawn with lines and
    regions many pixels wide, which the coarser grid keeps.
    """
    f = int(np.ceil(np.sqrt(hole.size / SCALE_ABOVE)))
    if f < 2:
        return fill_crop(layer, hole, avoid, seed)
    h, w = hole.shape
    hh, ww = -(-h // f), -(-w // f)
    pad = ((0, hh * f - h), (0, ww * f - w))
    known = np.pad(~avoid, pad)
    lay = np.pad(np.where(known[:h, :w, None], layer, 0.0), pad + ((0, 0),))

    def blocks(a):
        return a.reshape(hh, f, ww, f, *a.shape[2:]).sum(axis=(1, 3))
    count = blocks(known.astype(np.float64))
    small_known = count == f * f
    small = blocks(lay.astype(np.float64)) / np.maximum(count, 1)[..., None]
    small_hole = blocks(np.pad(hole, pad).astype(np.int32)) > 0
    res = fill_crop(small.astype(np.float32), small_hole, ~small_known | small_hole, seed)
    ys, xs = np.nonzero(hole)
    cy, cx = (ys + 0.5) / f - 0.5, (xs + 0.5) / f - 0.5
    out = np.array(layer, np.float32, copy=True)
    for c in range(4):
        out[ys, xs, c] = ndimage.map_coordinates(res[..., c], [cy, cx], order=1, mode="nearest")
    return out


def separate(hole, avoid):
    """The hole split into parts whose crops (:func:`crop_box`) do not overlap: the hole
    pixels of groups of fill-domain components, as bool masks."""
    lab, n = ndimage.label(fill_domain(hole, avoid))
    groups = [lab == i for i in range(1, n + 1)]
    groups = [g & hole for g in groups if (g & hole).any()]
    merged = True
    while merged and len(groups) > 1:
        merged = False
        for i in range(len(groups)):
            for j in range(i + 1, len(groups)):
                a, b = crop_box(groups[i]), crop_box(groups[j])
                if all(x.start < y.stop and y.start < x.stop for x, y in zip(a, b)):
                    groups[i] = groups[i] | groups.pop(j)
                    merged = True
                    break
            if merged:
                break
    return groups
