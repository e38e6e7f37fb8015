"""Segment a hole's surroundings into ink lines and regions, and find where lines enter it.

Everything here works on a crop (the hole's bounding box plus a context margin) and
reads only known pixels; unknown pixels take the value of their nearest known pixel
for filtering only.

* **Ink** (:func:`ink_mask`): thin dark strokes, found by a black top-hat on the
  picture's lightness over white (closing with a :data:`INK_MAX` x :data:`INK_MAX`
  square minus the picture): opaque known pixels more than :data:`INK_CONTRAST`
  darker than their surroundings and at most :data:`INK_LIGHTNESS` light.  Beside the
  hole the squares wholly of known pixels decide (:func:`known_closing`), so a line
  there is as thin as drawn; a pixel only they find is ink when it has the colour of
  the other ink and that ink is of one colour (:data:`INK_SAME`, :data:`INK_UNIFORM`).
* **Colour edges** (:func:`edge_mask`): steps, not ramps: the largest (over
  premultiplied R, G, B, A, and in art drawn without ink also the opponent axes,
  :data:`EDGE_AXES`) Gaussian gradient magnitude at sigma 1 minus the one at sigma 3 (a
  linear ramp measures 0, a step of height ``h`` about ``0.27 h``) above :data:`EDGE`; in
  art without ink, minus the sigma 3 gradient's component along the sigma 1 one
  (:func:`_hue_steps`).
* **Regions** are the 4-connected components of the remaining known pixels; tiny ones
  (< :data:`MIN_REGION` px) are dropped and every non-ink known pixel joins its nearest
  region, never one across ink (:func:`_join`).  **Classes** merge the regions that touch
  the hole's ring and look alike (same side of alpha 0.5 and, for opaque ones, median
  colours within :data:`SAME`),
  so the two halves of a torso cut by an arm are one class.
* **Line ends** (:func:`line_ends`): where an ink stroke or a class boundary meets the
  hole: entry point, direction into the hole (principal axis of the stroke's pixels
  within :data:`REACH` px; of an ink line's own branch when a blob is stuck to it,
  :func:`_branches`), width and colour (ink), and the classes on its two sides.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

#: side of the square whose closing defines the ink top-hat (strokes up to ~this wide)
INK_MAX = 11
#: an ink pixel is this much darker (over white, 0..1) than its closing
INK_CONTRAST = 0.15
#: and at most this light
INK_LIGHTNESS = 0.45
#: an ink line's core (its darkest 40 %) is at most this light
INK_DARK = 0.33
#: a dark pixel that only the known pixels' closing finds is ink when its colour is within this
#: (max over straight RGB) of the other ink's median colour
INK_SAME = 0.1
#: ... if the other ink is of one colour: 3/4 of its pixels within this of its median (drawn
#: outlines; painted and grained art has dark shading as dark as its ink)
INK_UNIFORM = 0.025
#: step strength above which a pixel is a colour edge
EDGE = 0.035
#: regions smaller than this many pixels are not regions (texture specks, edge debris)
MIN_REGION = 24
#: opaque regions whose median colours differ by less than this (max over RGB) are one class
SAME = 0.12
#: width of the ring around the hole whose pixels describe classes and lines, px
RING = 10
#: stroke pixels within this distance of the entry point give its direction, px
REACH = 12


@dataclass(frozen=True)
class End:
    """Where a line (ink stroke or class boundary) enters the hole."""

    point: np.ndarray      # (2,) (row, col) entry point
    direction: np.ndarray  # (2,) unit (drow, dcol) into the hole
    width: float           # ink width, px (0: a boundary between classes, no ink)
    colour: np.ndarray     # (3,) straight ink colour (zeros for boundaries)
    left: int              # class on the left of the direction (-1 unknown)
    right: int             # class on the right
    junction: bool = False  # one branch of an ink junction at the hole (see :func:`line_ends`)


def nearest_fill(values, known):
    """``values`` with every unknown pixel set to its nearest known pixel's value."""
    if known.all() or not known.any():
        return values
    idx = ndimage.distance_transform_edt(~known, return_distances=False, return_indices=True)
    return values[idx[0], idx[1]]


def lightness(rgba):
    """Rec. 709 luma of premultiplied RGBA composited over white."""
    a = rgba[..., 3]
    return rgba[..., 0] * 0.2126 + rgba[..., 1] * 0.7152 + rgba[..., 2] * 0.0722 + (1.0 - a)


def known_closing(lum, known, size):
    """Grey closing of ``lum`` by a ``size`` x ``size`` square that the known pixels alone decide.

    The closing is the least, over the squares holding a pixel, of each square's brightest
    value.  A square reaching into the unknown pixels reads their stand-in values (the
    nearest known pixel's, :func:`nearest_fill`): beside the hole a dark line is continued
    into it and reads as wider than the square, so its closing stays dark.  Here only the
    squares wholly of known pixels count; a pixel that no such square holds keeps the
    closing over the stand-in values.

    Returns
    -------
    (closed, stand_in, filled) : tuple of (H, W) ndarray
        The closing the known pixels decide, the closing over the stand-in values, and
        ``lum`` with the stand-in values.
    """
    ext = nearest_fill(lum, known)
    top = ndimage.maximum_filter(ext, size=size)
    whole = ndimage.minimum_filter(known.astype(np.uint8), size=size).astype(bool)
    closed = ndimage.minimum_filter(np.where(whole, top, np.inf), size=size)
    stand_in = ndimage.minimum_filter(top, size=size)
    return np.where(np.isfinite(closed), closed, stand_in), stand_in, ext


def straight_colours(rgba, mask):
    """(N, 3) straight RGB of the pixels of ``mask`` (premultiplied ``rgba``), row-major."""
    px = rgba[mask]
    return px[:, :3] / np.maximum(px[:, 3:], 1e-6)


def ink_mask(rgba, known):
    """Thin dark strokes among the known pixels (see the module docstring)."""
    closed, stand_in, lum = known_closing(lightness(rgba), known, INK_MAX)
    dark = known & (lum < INK_LIGHTNESS) & (rgba[..., 3] >= 0.5)
    ink = dark & (stand_in - lum > INK_CONTRAST)
    more = dark & (closed - lum > INK_CONTRAST) & ~ink
    if more.any() and ink.any():
        known_ink = straight_colours(rgba, ink)
        ink_colour = np.median(known_ink, axis=0)
        if np.percentile(np.abs(known_ink - ink_colour).max(axis=-1), 75) <= INK_UNIFORM:
            ys, xs = np.nonzero(more)
            alike = ((np.abs(straight_colours(rgba, more) - ink_colour).max(axis=-1) <= INK_SAME)
                     & (lum[ys, xs] <= INK_DARK))
            ink[ys[alike], xs[alike]] = True
    lab, n = ndimage.label(ink, np.ones((3, 3), bool))
    if n:
        size = np.bincount(lab.ravel())
        ink &= size[lab] >= 8
    return ink


#: the axes steps are measured on, as weights of premultiplied (R, G, B, A): each channel, and
#: the orthonormal opponent basis: two chroma axes (red-green, yellow-blue), which see a
#: change of hue at about equal lightness (a yellow torso over a green leg, their light falling
#: off towards the edge) that no channel alone steps by much (a grey step has no chroma), and
#: lightness, on which a step darker in every channel (a shaded torso's dark lower edge over a
#: darker leg) measures up to sqrt(3) times its largest channel's (the opponent axes only for art
#: drawn without ink, :func:`edge_mask`)
EDGE_AXES = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0],
                      [0.0, 0.0, 0.0, 1.0],
                      [1.0 / np.sqrt(2.0), -1.0 / np.sqrt(2.0), 0.0, 0.0],
                      [1.0 / np.sqrt(6.0), 1.0 / np.sqrt(6.0), -2.0 / np.sqrt(6.0), 0.0],
                      [1.0 / np.sqrt(3.0), 1.0 / np.sqrt(3.0), 1.0 / np.sqrt(3.0), 0.0]])


def edge_mask(rgba, known, hue=False):
    """Colour and alpha steps among the known pixels (see the module docstring): on each of
    premultiplied R, G, B and A, the Gaussian gradient magnitude at sigma 1 minus the one at
    sigma 3.

    ``hue`` is for art drawn without ink lines (soft shading), whose regions are told apart by
    colour alone (:func:`_hue_steps`).  (Where ink outlines the regions a hue step without ink
    is a tone inside one, and a varied field of colour, a painting's, would split into specks.)
    """
    ext = nearest_fill(rgba, known).astype(np.float64)
    if hue:
        return known & (_hue_steps(ext) > EDGE)
    step = np.zeros(known.shape)
    for weights in EDGE_AXES[:4]:
        plane = ext @ weights
        g1 = ndimage.gaussian_gradient_magnitude(plane, 1.0)
        g3 = ndimage.gaussian_gradient_magnitude(plane, 3.0)
        step = np.maximum(step, g1 - g3)
    return known & (step > EDGE)


def _hue_steps(ext):
    """Step strength per pixel of premultiplied RGBA ``ext`` (no unknown pixels) in art without
    ink: the largest over every axis of :data:`EDGE_AXES` of the sigma 1 gradient's magnitude
    minus the sigma 3 gradient's component along it.

    A hue change at about equal lightness, or a step darker in every channel, bounds two
    regions there (the opponent axes).  The wide-scale gradient is taken along the step's own
    direction only: a linear ramp still measures 0 and a lone step the same as by magnitudes,
    but where a boundary meets the figure's silhouette at a T (a torso's lower edge over a leg,
    beside their outline, their light falling off towards it) the silhouette's alpha step 3-4
    px across no longer raises the wide gradient enough to cut the boundary short of the
    silhouette, leaving a gap through which the two regions are one.  (Gradients are linear:
    each axis's are those of the four channels, weighted.)
    """
    planes = [np.ascontiguousarray(ext[..., c]) for c in range(4)]
    # per channel: d/drow and d/dcol at sigma 1, then at sigma 3
    grads = [[ndimage.gaussian_filter(p, sigma, order=order) for p in planes]
             for sigma in (1.0, 3.0) for order in ((1, 0), (0, 1))]
    step = np.full(ext.shape[:2], -np.inf)
    for weights in EDGE_AXES:
        fine_y, fine_x, wide_y, wide_x = (sum(w * g[c] for c, w in enumerate(weights) if w)
                                          for g in grads)
        size = np.hypot(fine_y, fine_x)
        along = (fine_y * wide_y + fine_x * wide_x) / np.maximum(size, 1e-12)
        step = np.maximum(step, size - np.maximum(along, 0.0))
    return step


#: a free pixel whose nearest region lies across ink is joined through free pixels up to this
#: many px (farther, or with no region in its piece of free pixels, it keeps the nearest)
JOIN_STEPS = 2 * RING


def _join(lab, free, ink, near=None):
    """``lab`` (regions > 0) with every ``free`` pixel given a region: the nearest one, unless
    that lies across ``ink`` (in another 4-connected piece of free pixels, with ink on the
    straight way to it: a pattern's dot cut by a body's outline is the pattern's), then the
    region reached first through free pixels (only for the pixels of ``near``, the ring, when
    given: the classes there are the ones lines and labels read)."""
    have = lab > 0
    if have.all() or not have.any():
        return np.where(free, lab, 0)
    idx = ndimage.distance_transform_edt(~have, return_distances=False, return_indices=True)
    out = np.where(free, lab[idx[0], idx[1]], 0)
    cand = free & ~have if near is None else free & ~have & near
    if not cand.any():
        return out
    piece, _ = ndimage.label(free)
    todo = cand & (piece[idx[0], idx[1]] != piece)
    ys, xs = np.nonzero(todo)
    if ys.size:
        ty, tx = idx[0][ys, xs], idx[1][ys, xs]
        across = np.zeros(ys.size, bool)
        for t in np.linspace(0.0, 1.0, 9)[1:-1]:
            across |= ink[np.round(ys + t * (ty - ys)).astype(int), np.round(xs + t * (tx - xs)).astype(int)]
        todo[ys[~across], xs[~across]] = False
    if not todo.any():
        return out
    # breadth-first through free pixels, on the box the steps can reach
    ys, xs = np.nonzero(todo)
    h, w = lab.shape
    box = (slice(max(ys.min() - JOIN_STEPS, 0), min(ys.max() + JOIN_STEPS + 1, h)),
           slice(max(xs.min() - JOIN_STEPS, 0), min(xs.max() + JOIN_STEPS + 1, w)))
    t = todo[box]
    done = np.pad(free[box] & ~t, 1)
    cur = np.pad(np.where(done[1:-1, 1:-1], out[box], 0), 1)
    t = np.pad(t, 1)
    for _ in range(JOIN_STEPS):
        got = np.zeros(cur.shape, lab.dtype)
        for dy, dx in ((0, 1), (1, 0), (0, -1), (-1, 0)):
            nb = np.roll(cur, (dy, dx), axis=(0, 1))  # the pad keeps the roll from wrapping
            ok = np.roll(done, (dy, dx), axis=(0, 1))
            got = np.where(t & ok & (got == 0), nb, got)
        new = got > 0
        if not new.any():
            break
        cur[new] = got[new]
        done |= new
        t &= ~new
        if not t.any():
            break
    sub = out[box]
    d = done[1:-1, 1:-1] & todo[box]
    sub[d] = cur[1:-1, 1:-1][d]
    return out


def classes(rgba, known, ink, edges, near):
    """Class per known pixel (-1: ink, or a region not touching the ring ``near``).

    Returns
    -------
    cls : (H, W) int ndarray
        Class index per known non-ink pixel, -1 elsewhere.
    info : list of dict
        Per class: ``clear`` (bool), ``colour`` (median straight RGB on the ring).
    """
    free = known & ~ink
    lab, n = ndimage.label(free & ~edges)
    if n == 0:
        lab, n = ndimage.label(free)
    size = np.bincount(lab.ravel(), minlength=n + 1)
    lab[size[lab] < MIN_REGION] = 0
    lab[~free] = 0
    if not lab.any():
        lab, n = ndimage.label(free)
    # every free pixel joins its nearest region (edges and specks included), never across ink
    lab = _join(lab, free, ink)
    ring = free & near
    ids = np.unique(lab[ring])
    ids = ids[ids > 0]
    a = rgba[..., 3]
    straight = rgba[..., :3] / np.maximum(a, 1e-6)[..., None]
    parent = {}
    reps = []  # (region id, clear, colour)
    for r in ids:
        m = ring & (lab == r)
        clear = bool(np.median(a[m]) < 0.5)
        colour = np.median(straight[m], axis=0) if not clear else np.zeros(3)
        parent[r] = r
        for r2, c2, col2 in reps:
            if c2 == clear and (clear or np.abs(col2 - colour).max() < SAME):
                parent[r] = parent[r2]
                break
        reps.append((r, clear, colour))
    roots = sorted({parent[r] for r in ids})
    index = {root: k for k, root in enumerate(roots)}
    lut = np.full(lab.max() + 1, -1, np.int64)
    for r in ids:
        lut[r] = index[parent[r]]
    cls = np.where(free, lut[lab], -1)
    info = []
    for k, root in enumerate(roots):
        m = ring & (cls == k)
        clear = bool(np.median(a[m]) < 0.5)
        info.append({"clear": clear,
                     "colour": np.zeros(3) if clear else np.median(straight[m], axis=0)})
    return cls, info


#: an unknown piece off the fill domain none of whose pixels lies farther than this from a known
#: pixel is a sliver (see :func:`across_slivers`), px
SLIVER = 2.0


def across_slivers(cls, known, domain):
    """``cls`` with the pixels of unknown slivers off ``domain`` given their nearest known
    pixel's class (-1 when that is ink), for finding where lines enter the domain.

    A selection's antialiased edge can leave a thin piece of unknown pixels that is not part
    of the fill domain (it is not filled), lying along a class boundary up to a few px before it
    reaches the domain: the boundary then holds too few pixels near the domain to give a line
    end (a torso's top edge at the shoulder).  Through a sliver (an unknown 8-connected piece off
    the domain within :data:`SLIVER` px of known pixels everywhere) the boundary runs on as the
    classes on its two sides meet; larger unknown pieces keep no class.
    """
    off = ~known & ~domain
    if not off.any() or not known.any():
        return cls
    lab, _ = ndimage.label(off, np.ones((3, 3), bool))
    out = cls
    h, w = cls.shape
    pad = int(np.ceil(SLIVER)) + 1  # a sliver's nearest known pixels lie within its box + pad
    for i, (ys, xs) in enumerate(ndimage.find_objects(lab), start=1):
        box = (slice(max(ys.start - pad, 0), min(ys.stop + pad, h)),
               slice(max(xs.start - pad, 0), min(xs.stop + pad, w)))
        piece = lab[box] == i
        depth, (iy, ix) = ndimage.distance_transform_edt(~known[box], return_indices=True)
        if depth[piece].max() > SLIVER:
            continue
        if out is cls:
            out = cls.copy()
        sub = cls[box]
        out[box][piece] = sub[iy[piece], ix[piece]]
    return out


#: opaque classes touching along at least this many pixel sides without ink are one region
TOUCH = 12


def region_groups(cls, info):
    """Group per class (an array): opaque classes that touch without ink between are one group.

    Cel shading and colour edges split one painted region into classes; an ink line bounds
    the whole region, so lines are paired by group (clear classes stay on their own).
    """
    n = len(info)
    parent = list(range(n))

    def root(k):
        while parent[k] != k:
            k = parent[k]
        return k

    for a, b in ((cls[:, 1:], cls[:, :-1]), (cls[1:, :], cls[:-1, :])):
        m = (a >= 0) & (b >= 0) & (a != b)
        if not m.any():
            continue
        pairs, count = np.unique(np.stack([np.minimum(a[m], b[m]), np.maximum(a[m], b[m])], -1),
                                 axis=0, return_counts=True)
        for (k1, k2), c in zip(pairs, count):
            if c >= TOUCH and not info[k1]["clear"] and not info[k2]["clear"]:
                parent[root(k2)] = root(k1)
    return np.array([root(k) for k in range(n)], np.int64)


def _axis(pts, entry):
    """Unit principal axis of ``pts`` oriented from their centroid towards ``entry``; elongation."""
    c = pts.mean(axis=0)
    d = pts - c
    cov = d.T @ d / max(len(pts), 1)
    vals, vecs = np.linalg.eigh(cov)
    axis = vecs[:, 1]
    if np.dot(entry - c, axis) < 0:
        axis = -axis
    return axis, float(vals[1] / max(vals[0], 1e-3))


#: (px back along the stroke, px farther out) probed for the class beside a line end, in order
#: (up to 30 px back: an arm lying along the inside of an outline hides the body beside it)
_SIDE_PROBES = tuple((b, e) for b in (2.0, 5.0, 8.0, REACH, 18.0, 24.0, 30.0) for e in (0.0, 2.0, 4.0))


def _side_classes(cls, point, direction, offset):
    """Classes found ``offset`` px to the left and right of ``point`` (nearest known)."""
    h, w = cls.shape
    normal = np.array([-direction[1], direction[0]])  # left of (drow, dcol) on screen
    out = []
    for s in (1.0, -1.0):
        found = -1
        # beside the entry first, then farther back along the stroke (the pixels beside the
        # entry may be unknown when the hole's footprint runs along the line)
        for back, extra in _SIDE_PROBES:
            q = point - direction * back + s * normal * (offset + extra)
            y, x = int(round(q[0])), int(round(q[1]))
            if 0 <= y < h and 0 <= x < w and cls[y, x] >= 0:
                found = int(cls[y, x])
                break
        out.append(found)
    return out[0], out[1]


#: directions tried for a stroke leaving a line end (one per this many degrees)
RAY_STEP = 4.0
#: a stroke pixel within this many px of a tried ray lies on it (the search's thin band)
RAY_BAND = 1.5
#: a line end's stroke whose main branch holds less than this share of its pixels near the
#: entry has something stuck to it (a pattern's dot): the branch alone gives the end
ALL_SHARE = 0.75


def _ray_run(rel):
    """The ray from a line end along which its stroke runs best: ``(run px, unit ray)``.

    ``rel`` (N, 2) are the stroke's pixels relative to the entry.  A ray's *run* is the
    number of 1 px bins of distance along it, up to :data:`REACH`, holding a pixel within
    :data:`RAY_BAND` of it, if the first lies within 3 px of the entry; among the longest
    runs, the ray with the most pixels in its band.  A line's own direction runs
    farthest; a blob stuck to it (a pattern's dot, a speck) runs no farther than its size.
    """
    ang = np.radians(np.arange(0.0, 360.0, RAY_STEP))
    u = np.column_stack([np.cos(ang), np.sin(ang)])
    t = rel @ u.T
    perp = np.abs(rel @ np.column_stack([-u[:, 1], u[:, 0]]).T)
    nbins = int(REACH) + 1
    occ = np.zeros((len(ang), nbins), bool)
    on = (perp <= RAY_BAND) & (t >= -0.5) & (t < nbins - 0.5)
    k, i = np.nonzero(on.T)
    occ[k, np.round(t.T[k, i]).astype(int)] = True
    run = np.where(occ[:, :3].any(axis=1), occ.sum(axis=1), 0)
    score = run * (len(rel) + 1) + on.sum(axis=0)
    best = int(np.argmax(score))
    return float(run[best]), u[best]


def _branches(pts, entry):
    """The line branches of a stroke's pixels ``pts`` at ``entry`` (at most two):
    ``[(pixels, axis, elongation)]`` (:func:`_axis` of each branch's pixels).

    The branch whose ray runs farthest (:func:`_ray_run`) is taken with the pixels in a
    band around its ray (as wide as the stroke measured within 3 px of the ray), then the
    farthest among the rest.  A blob stuck to a line (a pattern's dot) is left over and
    never bends the line's direction; two branches are a junction at the hole (a torso's
    bottom outline meeting a leg's).
    """
    out = []
    rest = pts
    for _ in range(2):
        if len(rest) < 6:
            break
        rel = rest - entry
        run, ray = _ray_run(rel)
        if run < 0.6 * REACH:
            break
        t = rel @ ray
        perp = np.abs(rel @ np.array([-ray[1], ray[0]]))
        along = (t >= -1.0) & (t <= REACH)
        core = along & (perp <= 3.0)
        span = float(np.ptp(t[core])) + 1.0 if core.any() else 1.0
        band = along & (perp <= max(core.sum() / span / 2.0, 1.0) + 1.0)
        if band.sum() < 6:
            break
        axis, elong = _axis(rest[band], entry)
        if np.dot(axis, ray) > -0.7:  # the band's axis points back along its ray
            break
        out.append((rest[band], axis, elong))
        rest = rest[~band]
    return out


def _ends_of(strokes, group_of, rgba, cls, dist, ink):
    """Ends of the stroke pixels ``strokes`` (ink or boundaries) adjacent to the hole."""
    contact = strokes & (dist <= 1.5)
    groups, n = ndimage.label(ndimage.binary_dilation(contact, np.ones((3, 3), bool)) & strokes,
                              np.ones((3, 3), bool))
    ys, xs = np.nonzero(strokes & (dist <= REACH + 2))
    pts_all = np.column_stack([ys, xs]).astype(np.float64)
    comp_all = group_of[ys, xs]
    a = rgba[..., 3]
    out = []
    for g in range(1, n + 1):
        gy, gx = np.nonzero((groups == g) & contact)
        if gy.size == 0:
            continue
        entry = np.array([gy.mean(), gx.mean()])
        comp = group_of[gy[0], gx[0]]
        near = (comp_all == comp) & (np.hypot(pts_all[:, 0] - entry[0], pts_all[:, 1] - entry[1]) <= REACH)
        pts = pts_all[near]
        if len(pts) < 6:
            continue
        branches = [(pts, *_axis(pts, entry))]
        junction = False
        if ink is not None:
            # an ink line with a blob stuck to it near the hole (a pattern's dot): the line's
            # own branch gives the end; a junction (two branches) that is no line as a whole (a
            # torso's bottom outline meeting a leg's at the corner, an L) gives an end per branch
            found = _branches(pts, entry)
            if len(found) == 1 and len(found[0][0]) < ALL_SHARE * len(pts):
                branches = found
            elif len(found) == 2 and branches[0][2] < 4.0:
                branches = found
                junction = True
        for pts, axis, elong in branches:
            proj = (pts - entry) @ axis
            length = max(float(np.ptp(proj)), 1.0)
            if elong < 4.0 or length < 0.6 * REACH:
                continue
            if ink is not None:
                width = float(np.clip(len(pts) / length, 1.0, INK_MAX))
                py, px = pts[:, 0].astype(int), pts[:, 1].astype(int)
                lum = lightness(rgba[py, px])
                core = lum <= np.percentile(lum, 40)
                colour = np.median(rgba[py[core], px[core], :3]
                                   / np.maximum(a[py[core], px[core]], 1e-6)[:, None], axis=0)
                if lightness(np.append(colour, 1.0)) > INK_DARK:
                    continue
            else:
                width, colour = 0.0, np.zeros(3)
            probe = pts.mean(axis=0) if junction else entry  # (the branch's own sides)
            left, right = _side_classes(cls, probe, axis, width / 2 + 2.0)
            out.append(End(entry, axis, width, np.clip(colour, 0, 1), left, right, junction))
    return out


def line_ends(rgba, cls, ink, domain):
    """Every :class:`End` of an ink stroke or a class boundary at the edge of ``domain``.

    Where two ink branches meet at the hole and are no one line (a torso's bottom outline
    meeting a leg's at its corner), each branch is an end of its own, marked ``junction``,
    its sides read beside its own pixels: only the branch that goes on round a rounded
    corner it enters on pairs (:func:`.strokes.curve`); the other stops there.
    """
    dist = ndimage.distance_transform_edt(~domain)
    ends = []
    if ink.any():
        comps, _ = ndimage.label(ink, np.ones((3, 3), bool))
        ends += _ends_of(ink, comps, rgba, cls, dist, ink)
    # boundaries between classes (no ink between them): known pixels with a neighbour of another class
    c = cls
    bound = np.zeros(c.shape, bool)
    pair = np.zeros(c.shape, np.int64)
    k = int(c.max()) + 2
    for dy, dx in ((0, 1), (1, 0), (0, -1), (-1, 0)):
        sh = np.full(c.shape, -1)
        ys = slice(max(dy, 0), c.shape[0] + min(dy, 0))
        yd = slice(max(-dy, 0), c.shape[0] + min(-dy, 0))
        xs = slice(max(dx, 0), c.shape[1] + min(dx, 0))
        xd = slice(max(-dx, 0), c.shape[1] + min(-dx, 0))
        sh[yd, xd] = c[ys, xs]
        diff = (c >= 0) & (sh >= 0) & (sh != c)
        bound |= diff
        pair = np.where(diff, np.minimum(c, sh) * k + np.maximum(c, sh) + 1, pair)
    if bound.any():
        ends += _ends_of(bound, pair, rgba, cls, dist, None)
    return ends
