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
   guessed, not drawn along continued lines (:func:`.shading.edge_shading`, :func:`.shading.edge_distances`).
   A class whose ring is grained (the robust
   std of its fine detail above :data:`TEXTURE`, :func:`grain`) then gets its grain
   re-synthesised by PatchMatch (:func:`posecore.fillers.exemplar.synthesise`) from
   patches lying wholly inside that class, laid over the harmonic fill's shading
   (detail finer than :data:`GRAIN_SIGMA` only, at the strength of the source's).  A class
   that is clear on the ring (alpha < 0.5, the backdrop) fills with its own alpha, so a
   transparent backdrop stays transparent.  Where an opaque class meets a clear one without ink the
   silhouette gets a 1 px antialiased edge
   (the coverage rule of :mod:`.coverage` on the summed indicators).  A thick outline
   drawn as a dark region of its own is continued along the new silhouette
   (:func:`_outline_band`), and a patterned opaque backdrop (wallpaper) is one region
   re-synthesised by patches of itself (:func:`.patterns.patterned`), or copied along its
   period where it repeats exactly (a printed wallpaper, :func:`.patterns.repeats`); such a
   printed backdrop is paired as a clear one is (it alone does not make two outlines one), not
   the grain of a painting that segmentation took for a pattern (:func:`printed_pattern`); its
   pieces off the ring are its source too (:func:`pattern_source`), and a body as light as its
   ground, one class with it by colour, is split off as a region of its own (:func:`plain_bodies`).  Parts of
   the hole far apart are filled each on its own crop (:func:`separate`); a crop above :data:`SCALE_ABOVE`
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
from .patterns import PERIOD_MAX, dots, patterned, periodic, repeats
from .regions import RING, SAME, across_slivers, classes, edge_mask, ink_mask, lightness
from .shading import edge_distances, edge_shading
from .strokes import draw

MIN_MARGIN = 24
MAX_MARGIN = 64
#: a class is textured when the grain of its ring (the robust std, 1.4826 x the median absolute
#: deviation, of its colour minus its Gaussian blur at sigma 1.5; the largest over R, G, B)
#: exceeds this: painted grain lies everywhere, while the few antialiased edge pixels of flat or
#: shaded art do not move a median
TEXTURE = 0.028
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
    return _robust_std(detail[mask])


def _robust_std(d):
    """:func:`grain` of the values ``d`` (N, 3)."""
    return float((1.4826 * np.median(np.abs(d - np.median(d, axis=0)), axis=0)).max())


def _fill_regions(layer, domain, known, ink, cls, info, label, near, seed, drawn, pattern):
    """Straight colour (H, W, 3) and alpha (H, W) on the domain, region by region (``drawn``:
    the pixels of the drawn curves, the silhouette's evidence, :func:`.shading.edge_distances`;
    ``pattern``: the pattern's classes, source pixels and repeats, :func:`printed_pattern`)."""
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
    to_edge = edge_distances(domain, known, cls, info, label, drawn)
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
    _fill_pattern(layer, domain, seed, out_rgb, out_a, label, *pattern)
    return out_rgb, out_a


def pattern_source(layer, domain, ink, cls, info, pat):
    """The pixels a pattern (:func:`.patterns.patterned`, classes ``pat``) is re-made from: its
    known pixels, its dots, the ink drawn in it (dark stripes) and its pieces that reach no ring
    (regions without a class) of its colours (:func:`of_colours`), away from every other region
    by more than an outline's width."""
    inside = np.zeros(cls.shape, bool)
    for k in np.flatnonzero(pat):
        inside |= dots(layer, cls, info, k, np.ones(cls.shape, bool), ink, labels=True)
    # its pieces that do not reach the ring (no class of their own) are of its classes' colours
    loose = ~domain & (cls < 0) & ~ink & (layer[..., 3] >= 0.5)
    inside |= loose & of_colours(straight(layer), [info[k]["colour"] for k in np.flatnonzero(pat)])
    known = ~domain & ((cls >= 0) | ink | inside)
    # (a region that does not reach the ring, a head beside the hole, is another region too)
    other = ((cls >= 0) & ~pat[np.maximum(cls, 0)] | ~domain & (cls < 0) & ~ink) & ~inside
    src = known & ~(domain | other) & ~ndimage.binary_dilation(other, iterations=INK_AWAY)
    return src & ((cls < 0) | pat[np.maximum(cls, 0)] | inside)


#: a printed pattern changes colour within every repeat (:data:`.patterns.PERIOD_MAX` px at
#: most): a piece of one of its classes with pixels farther than half of that from every change
#: of colour is a body of that colour on it (a torso as light as the wallpaper's ground), px
PLAIN = PERIOD_MAX / 2


def plain_bodies(rgba, known, cls, info, pat, ring):
    """``cls``, ``info`` and ``pat`` with the plain pieces of the patterned classes ``pat`` (see
    :data:`PLAIN`) split off as a class of their own (a body segmentation merged with the
    pattern for its colour), or left without a class where they do not reach the ring ``ring``.
    A change of colour is where two known (``known``) 4-neighbours differ in class (ink,
    another class) or where a pixel lies more than :data:`.SAME` from its class's colour (a dot
    merged in; beside ink, the line's antialiased rim).  A piece of a patterned class that meets
    no other colour of the pattern, only ink and the unknown (the body's sliver between its
    outline and the hole), is the body's too."""
    if not pat.any():
        return cls, info, pat
    rgb = straight(rgba)
    colours = np.array([c["colour"] for c in info])
    kind = np.where(cls >= 0, cls, -1)
    off = (cls >= 0) & (np.abs(rgb - colours[np.maximum(cls, 0)]).max(axis=-1) > SAME)
    kind[off] = -2
    kind[off & ndimage.binary_dilation(cls < 0)] = -1  # a line's antialiased rim, not a dot
    kind[~known] = -3  # (the unknown is no change)
    change = _between(kind, lambda a, b: (a != b) & (a != -3) & (b != -3))
    if not change.any():
        return cls, info, pat
    far = ndimage.distance_transform_edt(~change) > PLAIN
    # pixels next to another colour of the pattern (a class, or a dot merged in), not ink
    beside = _between(kind, lambda a, b: (a != b) & (a >= -2) & (b >= -2) & (a != -1) & (b != -1))
    body = np.zeros(cls.shape, bool)
    for k in np.flatnonzero(pat):
        lab, n = ndimage.label(cls == k)
        hit = np.unique(lab[far & (lab > 0)])
        if 0 < hit.size < n:  # (a pattern has pieces that are not plain)
            plain = np.isin(lab, hit[hit > 0])
            body |= plain
            # a piece that meets no other colour of the pattern, only ink and the unknown (a
            # body's sliver between its outline and the hole; or a stripe's, between two of
            # ink), is the body's too when nearer the body's colour than the pattern's
            mixed = np.zeros(n + 1, bool)
            mixed[np.unique(lab[beside & (lab > 0)])] = True
            lone = (lab > 0) & ~mixed[lab] & ~plain
            rest = (lab > 0) & mixed[lab] & ~plain
            if lone.any() and rest.any():
                own, theirs = np.median(rgb[plain], axis=0), np.median(rgb[rest], axis=0)
                for i in np.unique(lab[lone]):
                    c = np.median(rgb[lab == i], axis=0)
                    if np.abs(c - own).max() < np.abs(c - theirs).max():
                        body |= lab == i
    if not body.any():
        return cls, info, pat
    cls = cls.copy()
    info = list(info)
    for k in np.flatnonzero(pat):  # the pattern's colour without the body's
        rest = ring & (cls == k) & ~body
        if rest.any():
            info[k] = dict(info[k], colour=np.median(rgb[rest], axis=0))
    if (body & ring).any():
        info.append({"clear": False, "colour": np.median(rgb[body & ring], axis=0)})
        pat = np.append(pat, False)
        cls[body] = len(info) - 1
    else:
        cls[body] = -1
    return cls, info, pat


def _between(kind, differ):
    """Both pixels of every pair of 4-neighbours of ``kind`` (H, W) for which ``differ(a, b)``
    holds (elementwise on the two shifted arrays)."""
    out = np.zeros(kind.shape, bool)
    for a, b, ca, cb in ((kind[:, 1:], kind[:, :-1], out[:, 1:], out[:, :-1]),
                         (kind[1:, :], kind[:-1, :], out[1:, :], out[:-1, :])):
        d = differ(a, b)
        ca |= d
        cb |= d
    return out


def of_colours(rgb, colours):
    """Where the colour ``rgb`` (H, W, 3) is within :data:`.SAME` of one of ``colours``, or of a
    mixture of two of them within 2 px of such a pixel (a pattern's antialiased edges)."""
    cs = [np.asarray(c, float) for c in colours]
    pure = np.zeros(rgb.shape[:2], bool)
    mix = np.zeros(rgb.shape[:2], bool)
    for i, a in enumerate(cs):
        pure |= np.abs(rgb - a).max(axis=-1) <= SAME
        for b in cs[i + 1:]:
            d = b - a
            t = np.clip(((rgb - a) @ d) / max(float(d @ d), 1e-12), 0.0, 1.0)
            mix |= np.abs(rgb - a - t[..., None] * d).max(axis=-1) <= SAME
    return pure | (mix & ndimage.binary_dilation(pure, iterations=2))


def printed_pattern(layer, domain, ink, cls, info, pat):
    """The pattern's source pixels (:func:`pattern_source`) and the shifts under which they
    repeat exactly (:func:`.patterns.repeats`; none for the grain of a painting, which
    segmentation can take for a pattern too, or when the pattern shows too few pixels)."""
    if not pat.any():
        return None, []
    src = pattern_source(layer, domain, ink, cls, info, pat)
    return src, (repeats(straight(layer), src) if src.sum() >= 64 else [])


def _fill_pattern(layer, domain, seed, out_rgb, out_a, label, pat, src, shifts):
    """Re-synthesise, by patches of the pattern itself, the domain pixels whose class is a
    piece of a pattern (:func:`.patterns.patterned`, classes ``pat``): the pattern's classes and
    their dots are one region there, made from ``src`` (:func:`pattern_source`).  A pattern
    that repeats exactly (``shifts``, :func:`printed_pattern`) is copied along its repeats
    instead (:func:`.patterns.periodic`)."""
    if not pat.any():
        return
    part = domain & (label >= 0) & pat[np.maximum(label, 0)]
    if part.sum() < 16 or src.sum() < 64:
        return
    copied = periodic(straight(layer), src, part, shifts) if shifts else None
    if copied is not None:
        out_rgb[part] = np.clip(copied[part], 0, 1)
        return
    _resynthesise(layer, src, part, out_rgb, out_a, seed)


#: a textured class keeps the harmonic fill's shading (its colour blurred by a Gaussian of
#: this sigma, px) and takes only the finer grain from the re-synthesised patches; brush
#: streaks run longer than the grain is wide (10-20 px along the stroke), and a split at 4 px
#: left their length to the smooth harmonic fill (washed-out streaks, their edges lost); a
#: coarser split carries the patches' own light in, where the ring's is to be continued
GRAIN_SIGMA = 5.0
#: the re-synthesised grain is scaled to its source's strength by a factor of at most this (or
#: at least its inverse; a guard for a source of a few patches)
GRAIN_GAIN = 2.0


def _resynthesise(layer, src, part, out_rgb, out_a, seed, grain_only=False):
    """Straight colour ``out_rgb`` on ``part`` re-synthesised by patches lying wholly in
    ``src`` (:func:`posecore.fillers.exemplar.synthesise`), the harmonic fill as its start
    and the alpha ``out_a`` kept; in place.

    With ``grain_only`` only the patches' detail finer than :data:`GRAIN_SIGMA` is taken and
    laid over the harmonic fill's own shading (a painted region: its grain re-synthesised, its
    light and colour continued from its ring, never carried in from a distant part of it), at
    the strength of the source's own detail (its robust std, scaled by at most
    :data:`GRAIN_GAIN`): patches chosen to match the smooth start are calmer than the source.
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
        low = low / np.maximum(w, 1e-6)[..., None]
        # the patches' detail, and the source's to compare, each without the light the
        # high-pass leaves in (:func:`_finer`)
        detail = _finer(synth - low[part], part)
        source = _finer((straight_res - low)[src], src)
        # the patches best matching a smooth start are the calmer ones: the grain laid in is
        # brought to the strength of the source's own (robust std, :func:`grain`)
        gain = _robust_std(source) / max(_robust_std(detail), 1e-6)
        detail = detail * float(np.clip(gain, 1 / GRAIN_GAIN, GRAIN_GAIN))
        synth = np.clip(out_rgb[part] + detail, 0, 1)
    out_rgb[part] = synth


def _finer(values, mask):
    """``values`` (N, 3) on ``mask`` less their Gaussian blur at twice :data:`GRAIN_SIGMA`
    (normalised over ``mask``): the light a high-pass at :data:`GRAIN_SIGMA` leaves in, while
    the streaks it kept stay."""
    # (a blur this wide is taken on a grid 4 times coarser, bilinearly brought back)
    f = 4
    h, w = mask.shape
    hh, ww = -(-h // f), -(-w // f)
    full = np.zeros((hh * f, ww * f, 4))
    full[:h, :w][mask] = np.concatenate([values, np.ones((len(values), 1))], -1)
    small = full.reshape(hh, f, ww, f, 4).mean(axis=(1, 3))
    small = ndimage.gaussian_filter(small, (2 * GRAIN_SIGMA / f, 2 * GRAIN_SIGMA / f, 0))
    ys, xs = np.nonzero(mask)
    at = [(ys + 0.5) / f - 0.5, (xs + 0.5) / f - 0.5]
    low = np.stack([ndimage.map_coordinates(small[..., c], at, order=1, mode="nearest")
                    for c in range(4)], -1)
    return values - low[:, :3] / np.maximum(low[:, 3:], 1e-6)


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
    edges = edge_mask(rgba, known, hue=not ink.any())  # art without ink: hue steps bound regions
    cls, info = classes(rgba, known, ink, edges, near & known)
    frag = fragments(rgba, known, near)
    ink &= ~frag
    cls[frag] = -1  # neither a region nor a line: the hole beside it takes the backdrop
    if not info:
        out[hole] = 0.0
        return out
    pat = patterned(cls, info, near & known, rgba, ink)
    cls, info, pat = plain_bodies(rgba, known, cls, info, pat, near & known)
    src, shifts = printed_pattern(rgba, domain, ink, cls, info, pat)
    # a printed wallpaper is a backdrop: it alone does not make two outlines one; a painting's
    # grain taken for a pattern may be a body's (a tunic), whose outlines pair as a body's do
    # (lines run on through a sliver of unknown pixels off the domain, :func:`.regions.across_slivers`)
    ends, pairs = continue_lines(rgba, known, across_slivers(cls, known, domain), info, ink, domain,
                                 np.flatnonzero(pat) if shifts else ())
    cover, ink_rgb, wall = draw(ends, pairs, domain.shape)
    wall &= domain
    label, p = _label(domain, wall, known, cls, info, ink)
    label = _outline_band(label, cls, info, domain, near & known)
    cover, ink_rgb = outline(ends, label, cls, domain, cover, ink_rgb)
    rgb, alpha = _fill_regions(rgba, domain, known, ink, cls, info, label, near & known, seed, wall,
                                (pat, src, shifts))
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
