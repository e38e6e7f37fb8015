"""Continue the lines that enter a fill domain: which line ends join, and ink along new boundaries.

Step 2 of :mod:`posecore.fillers.illustration`.  The line ends found on the domain's ring
(:func:`.regions.line_ends`: ink strokes and class boundaries) are paired across the
domain (a thin class of the ink's colour counting as ink, :func:`ink_classes`) and joined
by curves, corners, U turns or a rounded box's side (:func:`.strokes.pair_ends`; ink lines by
region group, :func:`.regions.region_groups`, so a cel-shaded region's outline is one
line whatever tone lies beside it; the rounded corner a line enters on, :func:`bend`).  A line left unpaired runs on straight across the
domain when it lies inside a body (shadow edges, folds) or is the figure's edge without
ink (backdrop on one side, body on the other); a branch of an ink junction left unpaired
stops where it is (a leg's outline at the torso's) and is dropped.  A curve without ink that only runs along
the clear rim of the domain is dropped (:func:`along_rim`).  After labelling,
:func:`outline` inks the new boundaries between classes an ink line separates.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy import ndimage

from .regions import INK_DARK, INK_MAX, INK_SAME, REACH, lightness, line_ends, region_groups, straight_colours
from .strokes import EDGE_INSET, Corner, pair_ends, ray

#: most line ends considered (the longest-lived strokes first)
MAX_ENDS = 48
#: a boundary continued within this many px of the clear known pixels around the domain ...
RIM = 1.5
#: ... for at least this share of its samples in the domain only repeats the domain's outline
RIM_SHARE = 0.6


def continue_lines(rgba, known, cls, info, ink, domain, backdrop=()):
    """The line ends entering ``domain`` and the curves that continue them (``backdrop``: the
    classes of a printed wallpaper, :func:`.illustration.printed_pattern`, paired as clear ones are).

    Returns ``(ends, pairs)``: the :class:`~.regions.End` list (at most
    :data:`MAX_ENDS`) and the ``(i, j, points)`` pairs of :func:`.strokes.pair_ends`
    (``j`` None for a lone line run on straight, :func:`.strokes.ray`), ready for
    :func:`.strokes.draw`.
    """
    ink, cls = ink_classes(rgba, cls, info, ink)
    ends = line_ends(rgba, cls, ink, domain)[:MAX_ENDS]
    # a patterned backdrop (wallpaper) is a backdrop too: it alone does not make two outlines
    # one, and its own boundaries are not lines of a body to run on
    clear = {k for k, c in enumerate(info) if c["clear"]} | {int(k) for k in backdrop}
    group = region_groups(cls, info)
    by_group = [replace(e, left=int(group[e.left]) if e.left >= 0 else -1,
                        right=int(group[e.right]) if e.right >= 0 else -1) if e.width > 0 else e
                for e in ends]  # an ink line bounds a whole region, whatever its shading
    # (and so are the classes grouped with a patterned one: its dots, by group or on their own)
    if len(backdrop):
        clear |= {int(k) for k in np.flatnonzero(np.isin(group, group[np.asarray(backdrop, int)]))}
    corners = {}

    def corner(i, side):  # the rounded corner a line enters on, fitted to the region it bounds
        if (i, side) not in corners:
            e = by_group[i]
            k = e.left if side == "L" else e.right
            region = known & (cls >= 0) & ((group[np.maximum(cls, 0)] == k) if e.width > 0 else (cls == k))
            corners[i, side] = bend(e, region, known) if k >= 0 else None
        return corners[i, side]

    pairs = pair_ends(by_group, domain, clear, ink, corner)
    paired = {i for i, j, _ in pairs} | {j for i, j, _ in pairs}
    for i, e in enumerate(ends):  # lone lines inside a body (shadow edges, folds) run on straight
        inner = e.left >= 0 and e.right >= 0 and e.left not in clear and e.right not in clear
        # and lone silhouette boundaries without ink (backdrop on one side, body on the other)
        edge = e.width == 0 and e.left >= 0 and e.right >= 0 and (e.left in clear) != (e.right in clear)
        if i not in paired and not e.junction and ((inner and (e.width == 0 or e.left == e.right)) or edge):
            pts = ray(e, domain)
            if pts is not None:
                pairs.append((i, None, pts))
    # a branch of an ink junction left unpaired is no line of its own (a leg's outline stops
    # at the torso's): dropped, so no new boundary is inked for it either
    keep = [i for i, e in enumerate(ends) if i in paired or not e.junction]
    index = {i: k for k, i in enumerate(keep)}
    ends = [ends[i] for i in keep]
    pairs = [(index[i], None if j is None else index[j], pts) for i, j, pts in pairs]
    clear_px = known & (rgba[..., 3] < 0.5)
    if clear_px.any():
        to_clear = ndimage.distance_transform_edt(~clear_px)
        pairs = [pr for pr in pairs if pr[1] is None or not along_rim(pr[2], ends[pr[0]], to_clear, domain)]
    return ends, pairs


#: a line's rounded corner is sought on this many px of its region's contour behind the entry ...
BEND_REACH = 2.5 * REACH
#: ... whose farther half is the straight edge before the corner (at most this RMS off a line,
#: px); the nearer pixels more than :data:`BEND_OFF` px off that line lie on the corner's arc ...
BEND_FIT = 0.7
BEND_OFF = 1.0
#: ... on a circle tangent to the edge, of at most this radius, px
BEND_RADIUS = 4.0 * REACH


def bend(end, region, known):
    """The rounded corner (:class:`~.strokes.Corner`) on which ``end`` enters the hole, or None.

    A rounded box (a torso) whose corner lies in the hole enters it on that corner's arc:
    its direction, the principal axis over :data:`~.regions.REACH` px, is the arc's mean
    and says nothing of where the line goes on.  On the contour of ``region`` (the class
    the line bounds: its pixels beside a known pixel of another class or ink; the connected
    piece nearest the entry) within
    :data:`BEND_REACH` px behind the entry, the farther half gives the straight edge
    before the corner (a line within :data:`BEND_FIT` px RMS); the nearer pixels off it
    by more than :data:`BEND_OFF` px are the arc.  The outline "edge, then a circle tangent
    to it" whose radius and tangent point (searched on a 0.5 px grid) put the contour's
    pixels nearest to it is the corner, if they lie within :data:`BEND_FIT` px RMS of it.
    The radius is the line's own: the contour lies half the ink's width (and half a
    pixel) inside it.
    """
    rim = region & ~ndimage.binary_erosion(region | ~known, border_value=1)
    y0, x0 = (int(max(v - BEND_REACH - 1, 0)) for v in end.point)
    y1, x1 = (int(v + BEND_REACH + 2) for v in end.point)
    comps, _ = ndimage.label(rim[y0:y1, x0:x1], np.ones((3, 3), bool))
    ys, xs = np.nonzero(comps)
    rel = np.column_stack([ys + y0, xs + x0]).astype(np.float64) - end.point
    dist = np.hypot(rel[:, 0], rel[:, 1])
    if not len(rel):
        return None
    # the line's own contour: the piece of it nearest the entry (not another across the ink)
    mine = comps[ys, xs] == comps[ys[np.argmin(dist)], xs[np.argmin(dist)]]
    rel = rel[mine & (dist <= BEND_REACH) & (rel @ end.direction <= 1.0)]
    dist = np.hypot(rel[:, 0], rel[:, 1])
    far = rel[dist >= BEND_REACH / 2]
    if len(far) < 8:
        return None
    mean = far.mean(axis=0)
    vals, vecs = np.linalg.eigh(np.cov((far - mean).T))
    if np.sqrt(vals[0]) > BEND_FIT:
        return None
    u = vecs[:, 1] if np.dot(vecs[:, 1], -mean) > 0 else -vecs[:, 1]  # along the edge, to the entry
    n = np.array([-u[1], u[0]])
    s, h = (rel - mean) @ u, (rel - mean) @ n
    if np.median(h[dist < REACH]) < 0:  # the arc turns to the edge's other side
        n, h = -n, -h
    arc = (h > BEND_OFF) & (s > 0)
    if arc.sum() < 4 or h[arc].max() < 2 * BEND_OFF:
        return None
    # the edge, then the circle tangent to it at f: each pixel's distance to that outline
    rs = np.arange(2.0, BEND_RADIUS, 0.5)[:, None, None]
    fs = np.arange(float(s[arc].min()) - BEND_REACH, float(s[arc].max()), 0.5)[None, :, None]
    err = np.where(s <= fs, np.abs(h), np.abs(np.hypot(s - fs, h - rs) - rs))
    score = np.sqrt(np.mean(err ** 2, axis=-1))
    k, m = np.unravel_index(int(np.argmin(score)), score.shape)
    r, f = float(rs[k, 0, 0]), float(fs[0, m, 0])
    if score[k, m] > BEND_FIT or r >= BEND_RADIUS - 0.5:
        return None
    centre = end.point + mean + f * u + r * n
    turned = float(np.degrees(np.arcsin(np.clip((s[arc].max() - f) / r, 0.0, 1.0))))
    offset = 0.5 * end.width + 0.5
    return Corner(centre, float(r + offset), turned, end.point + mean - offset * n, u)


def ink_classes(rgba, cls, info, ink):
    """``(ink, cls)`` with every thin dark class taken for ink: an ink line that the ink mask
    missed (beside a dark region its top-hat is too shallow: a leg's outline over its
    shadowed tone) is segmented as a class of its own; as a region its two edges would be two boundaries
    paired with the regions beside it.  A class is ink when it is opaque, its colour at
    most :data:`~.regions.INK_DARK` light and within :data:`~.regions.INK_SAME` of the known ink's
    median colour, and no pixel of it farther than half of :data:`~.regions.INK_MAX`
    from its edge.  (For the line ends only: the class stays a region to label and fill.)"""
    if not ink.any():
        return ink, cls
    ink_colour = np.median(straight_colours(rgba, ink), axis=0)
    ink = ink.copy()
    cls = cls.copy()
    for k, c in enumerate(info):
        if c["clear"] or lightness(np.append(c["colour"], 1.0)) > INK_DARK:
            continue
        if np.abs(c["colour"] - ink_colour).max() > INK_SAME:
            continue
        m = cls == k
        if ndimage.distance_transform_edt(m).max() <= INK_MAX / 2:
            ink |= m
            cls[m] = -1
    return ink, cls


def along_rim(pts, end, to_clear, domain):
    """Whether a pair's curve joining boundaries without ink runs along the clear rim of the domain.

    A part cut from its body (a bar's end) leaves a footprint whose outline over the
    backdrop is the part's own: the body's two edges that reach the cut run on along it,
    and joining them (a U turn pushed to the footprint's far end) draws the cut part back.
    Such a curve lies within :data:`RIM` px of clear known pixels (``to_clear``, the
    distance to them, read between pixel centres at each sample), and a U turn's side
    without ink :data:`~.strokes.EDGE_INSET` farther, for
    :data:`RIM_SHARE` of its samples in the domain; the caller drops it, and the
    silhouette there is the harmonic one.  (A lone edge's straight run, :func:`.strokes.ray`, is
    kept: a torso's side under a hanging arm may run along the footprint's edge too.)
    """
    if end.width > 0:
        return False
    h, w = domain.shape
    y = np.clip(np.round(pts[:, 0]).astype(int), 0, h - 1)
    x = np.clip(np.round(pts[:, 1]).astype(int), 0, w - 1)
    inside = domain[y, x]
    if inside.sum() < 4:
        return False
    near = ndimage.map_coordinates(to_clear, pts[inside].T, order=1, mode="nearest")
    return float((near <= RIM + EDGE_INSET).mean()) >= RIM_SHARE


def outline(ends, label, cls, domain, cover, ink_rgb):
    """Ink along the new boundaries between classes that an ink line separates on the ring.

    Returns the ink coverage and colour ``(cover, ink_rgb)`` with the new ink added.
    """
    seps = {}
    for e in ends:
        if e.width > 0 and e.left >= 0 and e.right >= 0 and e.left != e.right:
            seps.setdefault((min(e.left, e.right), max(e.left, e.right)), []).append(e)
    full = np.where(domain, label, cls)
    for (a, b), es in seps.items():
        width = float(np.median([e.width for e in es]))
        colour = np.median([e.colour for e in es], axis=0)
        for s, t in ((a, b), (b, a)):
            mine = domain & (label == s)
            if not mine.any() or not (full == t).any():
                continue
            d = ndimage.distance_transform_edt(full != t)
            c = np.where(mine, np.clip(width / 2 + 1.0 - d, 0.0, 1.0), 0.0)
            more = c > cover
            cover = np.where(more, c, cover)
            ink_rgb[more] = colour
    return cover, ink_rgb
