"""What of a selection is art: the part the rig is built from, and pieces the lasso cut off.

A lasso is drawn by hand; how loosely it was drawn must not change how the part
bends.  :func:`art_within` keeps of a selection only the pixels that carry art
(alpha above :data:`CLEAR`), so empty background inside a lasso changes nothing
downstream (cage offsets, bone pairs).  :func:`severed_pieces` decides which
pieces of art just outside a selection were cut off the part (a fingertip: they
travel with it) and which are another part's edge along the lasso line (they
stay).
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..data import Selection

#: alpha at or below this is empty background
CLEAR = 1.0 / 255
#: a severed piece must reach at least this far (px) beyond the lasso line
MIN_DEPTH = 2.5
#: ... and touch the selection along at most this many times its depth, plus SLACK px
CONTACT_PER_DEPTH = 4.0
CONTACT_SLACK = 8.0


def art_within(layer: np.ndarray, selection: Selection) -> Selection:
    """The selection's coverage where the layer has art; the selection itself when it holds none.

    Parameters
    ----------
    layer : (H, W, 4) premultiplied pixels.
    selection : a selection of the layer's size.

    Returns
    -------
    Selection : coverage zero wherever the layer's alpha is at most :data:`CLEAR`.
    """
    cov = selection.coverage
    art = np.where(layer[..., 3] > CLEAR, cov, 0.0).astype(np.float32)
    return Selection(art) if art.any() else selection


def dilate8(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by one pixel to its 8 neighbours (as ``ndimage.binary_dilation`` with a
    3 x 3 structure and a clear border), by shifted ORs."""
    m = np.asarray(mask, bool)
    rows = m.copy()
    rows[1:] |= m[:-1]
    rows[:-1] |= m[1:]
    out = rows.copy()
    out[:, 1:] |= rows[:, :-1]
    out[:, :-1] |= rows[:, 1:]
    return out


def severed_pieces(labels: np.ndarray, candidates: np.ndarray, core: np.ndarray) -> np.ndarray:
    """Which labelled pieces outside ``core`` stick out of it like a cut-off tip.

    A piece is taken when it reaches at least :data:`MIN_DEPTH` px beyond the
    selection (its farthest pixel from ``core``) and its contact with the
    selection (its pixels 8-adjacent to ``core``) is short for that depth: at most
    ``CONTACT_PER_DEPTH * depth + CONTACT_SLACK`` pixels.  A fingertip cut across
    reaches out several px through a short cut; a strip of another part's
    antialiased edge left along the lasso line is 1-2 px deep and as long as
    the lasso runs beside it.

    Parameters
    ----------
    labels : (h, w) int piece labels (0 = none).
    candidates : (n + 1,) bool, pieces allowed at all (size, touching the selection).
    core : (h, w) bool, the selection.

    Returns
    -------
    (n + 1,) bool, the pieces to take in.
    """
    n = len(candidates) - 1
    keep = candidates.copy()
    if not keep.any():
        return keep
    depth_map = ndimage.distance_transform_edt(~core)
    depth = ndimage.maximum(depth_map, labels, index=np.arange(n + 1))
    ring = dilate8(core) & ~core
    contact = np.bincount(labels[ring], minlength=n + 1)
    depth = np.asarray(depth, np.float64)
    keep &= depth >= MIN_DEPTH
    keep &= contact <= CONTACT_PER_DEPTH * depth + CONTACT_SLACK
    keep[0] = False
    return keep




#: the body keeps the part's pixels this close (px) to it at the root
ROOT_BAND = 5.0
#: ... when they continue the body's art there (straight colour within this of a body pixel nearby)
SAME_ART = 0.12
#: ... or lie behind a strip of the body's edge at most this wide (px) that the selection left
EDGE_STRIP = 3.0
#: ... and at least this many pixels long (not a corner where the limb meets the body's edge)
STRIP_LENGTH = 10
#: the same colour is looked for this many times the band away: a stripe or the body's outline
#: beside the cut can leave no pixel of the cut art's own colour within the band itself
COLOUR_REACH = 2.0
#: ink: straight colour whose lightest channel is at most this (an outline, a line)
INK = 0.45


def straight_at(px: np.ndarray, ys: np.ndarray, xs: np.ndarray) -> np.ndarray:
    """``(k, 3)`` straight colour of the premultiplied pixels ``px[ys, xs]``."""
    p = px[ys, xs]
    return p[:, :3] / np.maximum(p[:, 3:4], 1e-6)


def disk_offsets(reach: int) -> np.ndarray:
    """``(k, 2)`` int ``(dy, dx)`` within ``reach`` px of the origin (inclusive), nearest first."""
    r = np.arange(-reach, reach + 1)
    dy, dx = np.meshgrid(r, r, indexing="ij")
    d2 = (dy * dy + dx * dx).ravel()
    inside = np.flatnonzero(d2 <= reach * reach)
    order = inside[np.argsort(d2[inside], kind="stable")]
    return np.column_stack([dy.ravel()[order], dx.ravel()[order]])


def continues_body(px: np.ndarray, body: np.ndarray, where: np.ndarray, reach: int) -> np.ndarray:
    """Per pixel of ``where``: is some ``body`` pixel within ``reach`` px of the same straight colour
    (within :data:`SAME_ART`)?  (``reach``: :data:`COLOUR_REACH` times the band.)

    Only the pixels of ``where`` are looked at (a thin band along the cut): each shift of the
    disk gathers the body pixels it reaches from the ``where`` pixels not yet decided, so the
    cost grows with the band, not with the part's box.
    """
    h, w = body.shape
    out = np.zeros((h, w), bool)
    ys, xs = np.nonzero(where)
    if ys.size == 0:
        return out
    own = straight_at(px, ys, xs)
    hit = np.zeros(ys.size, bool)
    for dy, dx in disk_offsets(reach):
        todo = np.flatnonzero(~hit)
        if todo.size == 0:
            break
        yy, xx = ys[todo] + dy, xs[todo] + dx
        ok = (yy >= 0) & (yy < h) & (xx >= 0) & (xx < w)
        todo, yy, xx = todo[ok], yy[ok], xx[ok]
        on = body[yy, xx]
        todo, yy, xx = todo[on], yy[on], xx[on]
        close = np.abs(own[todo] - straight_at(px, yy, xx)).max(axis=-1) <= SAME_ART
        hit[todo[close]] = True
    out[ys, xs] = hit
    return out


def edge_strip(px: np.ndarray, body: np.ndarray, coverage: np.ndarray) -> np.ndarray:
    """Body pixels in strips the selection left along its line: at most :data:`EDGE_STRIP` px
    between the selection and clear background, and at least :data:`STRIP_LENGTH` pixels long."""
    d_clear = ndimage.distance_transform_edt(px[..., 3] > CLEAR)
    d_sel = ndimage.distance_transform_edt(coverage <= 0)
    thin = body & (d_clear + d_sel <= EDGE_STRIP + 1)
    labels, n = ndimage.label(thin, structure=np.ones((3, 3), bool))
    if n == 0:
        return thin
    long_ = np.bincount(labels.ravel(), minlength=n + 1) >= STRIP_LENGTH
    long_[0] = False
    return long_[labels]


def leave_root_seam(layer: np.ndarray, coverage: np.ndarray, bones: np.ndarray,
                    band: float = ROOT_BAND, drawn: np.ndarray | None = None) -> np.ndarray:
    """``coverage`` without the seam where it cuts through the body at the chain's root.

    Where a lasso crosses opaque art at a limb's root (the torso at the
    shoulder), the selected pixels within ``band`` px of the opaque art the
    selection leaves behind (alpha >= 0.5, not selected at all; or ``band - 1``
    px of the lasso line's own pixels, selected less than half: where the line
    leaves the body through a rounded corner no unselected pixel may lie
    within the band) stay with the body when they continue it -- some unselected
    pixel within :data:`COLOUR_REACH` bands has their straight colour (within
    :data:`SAME_ART`), or they blend two kept pixels across them
    (:func:`between_kept`: the antialiased inner edge of an outline, round a
    corner): the cut ran through one piece of art.  When the
    limb turns, the body keeps its own pixels along the cut instead of a notch
    that only a filler could hide.  A selection that follows the limb's own
    outline over the body (a mask) ends at a change of colour and keeps its
    rim; a lasso that ran just inside the body's outline, leaving a strip of it
    (:func:`edge_strip`), cut the body (what lies behind an outline is the body).  Only the root counts -- pixels whose nearest point of the chain lies
    before the middle of the first bone -- so a limb lying over the body along
    its length keeps its outline.

    Parameters
    ----------
    layer : (H, W, 4) premultiplied pixels.
    coverage : (H, W) the part's selection.
    bones : (n, 2) rest chain, root first.
    band : width of the seam, px.
    drawn : the selection as drawn, before pieces were captured into ``coverage``
        (default ``coverage``): the body is what *it* leaves, so a captured edge
        of the body at the root goes back to the body too.

    Returns
    -------
    (H, W) float32 coverage (a copy when something changed).
    """
    from ..geometry import distance_to_segments
    cov = np.asarray(coverage, np.float32)
    sel = cov > 0
    rows = np.flatnonzero(sel.any(axis=1))
    if rows.size == 0:
        return cov
    cols = np.flatnonzero(sel.any(axis=0))
    pad = int(np.ceil(band)) + 2
    h, w = cov.shape
    y0, y1 = max(rows[0] - pad, 0), min(rows[-1] + pad + 1, h)
    x0, x1 = max(cols[0] - pad, 0), min(cols[-1] + pad + 1, w)
    c = cov[y0:y1, x0:x1]
    first = c if drawn is None else np.asarray(drawn, np.float32)[y0:y1, x0:x1]
    px = layer[y0:y1, x0:x1]
    opaque = px[..., 3] >= 0.5
    body = opaque & (first <= 0)
    left = opaque & (first < 0.5)   # what the cut leaves to the body: the lasso line's own pixels too
    if not body.any():
        return cov
    # the line's own pixels lie a pixel nearer the cut than the first the lasso missed wholly
    near = (c > 0) & opaque & ((ndimage.distance_transform_edt(~body) <= band)
                               | (ndimage.distance_transform_edt(~left) <= band - 1))
    ys, xs = np.nonzero(near)
    if ys.size == 0:
        return cov
    b = np.asarray(bones, np.float64)
    _, seg, t = distance_to_segments(np.column_stack([xs + x0 + 0.5, ys + y0 + 0.5]), b[:-1], b[1:])
    root = (seg == 0) & (t < 0.5)
    near[ys[~root], xs[~root]] = False
    if not near.any():
        return cov
    reach = int(np.ceil(COLOUR_REACH * band))
    seam = continues_body(px, body, near, reach)
    seam |= near & (ndimage.distance_transform_edt(~edge_strip(px, body, first)) <= band)
    seam = between_kept(px, body | seam, near & ~seam) | seam
    if not seam.any():
        return cov
    out = cov.copy()
    out[y0:y1, x0:x1][seam] = 0.0
    return out


def between_kept(px: np.ndarray, kept: np.ndarray, where: np.ndarray, rounds: int = 3) -> np.ndarray:
    """Pixels of ``where`` that blend two ``kept`` pixels across them: an antialiased boundary.

    A pixel continues the body also when two opposite 8-neighbours (left and right, up and
    down, or the two diagonals) are kept and its straight colour lies within :data:`SAME_ART`
    of the segment between theirs: the 1 px blend between the body's outline and its fill,
    whose colour no single body pixel need have.  Repeated ``rounds`` times (a kept blend
    can hold up its neighbour).
    """
    h, w = kept.shape
    kept = kept.copy()
    out = np.zeros((h, w), bool)
    ys, xs = np.nonzero(where)
    if ys.size == 0:
        return out
    for _ in range(rounds):
        own = straight_at(px, ys, xs)
        hit = np.zeros(ys.size, bool)
        for dy, dx in ((0, 1), (1, 0), (1, 1), (1, -1)):
            ya, xa, yb, xb = ys + dy, xs + dx, ys - dy, xs - dx
            ok = (ya >= 0) & (ya < h) & (yb >= 0) & (yb < h) & (xa >= 0) & (xa < w) & (xb >= 0) & (xb < w) & ~hit
            i = np.flatnonzero(ok)
            i = i[kept[ya[i], xa[i]] & kept[yb[i], xb[i]]]
            if i.size == 0:
                continue
            a, bb = straight_at(px, ya[i], xa[i]), straight_at(px, yb[i], xb[i])
            d = bb - a
            f = np.clip(((own[i] - a) * d).sum(axis=-1) / np.maximum((d * d).sum(axis=-1), 1e-12), 0.0, 1.0)
            hit[i[np.abs(own[i] - (a + f[:, None] * d)).max(axis=-1) <= SAME_ART]] = True
        if not hit.any():
            break
        out[ys[hit], xs[hit]] = True
        kept[ys[hit], xs[hit]] = True
        ys, xs = ys[~hit], xs[~hit]
    return out


def cut_art(layer: np.ndarray, kept: np.ndarray, drawn: np.ndarray) -> np.ndarray:
    """Of the root seam ``kept`` (:func:`leave_root_seam`), what a hole-filler must not read as
    drawn: the pixels outside the selection as drawn (a sliver of the body's edge along the
    lasso, captured and given back), the ink (lightest straight channel at most :data:`INK`:
    the end of the limb's outline where it joins the body's).  Their shape is the cut's, not the
    drawing's; a filler continues them as lines (the body's outline bent into a stub).  The
    body's fill colour continuing across the cut is good context and stays readable, and so is
    the seam's rim against clear background: hidden, it lets the backdrop's transparency into
    a vacated hole inside the body (``tests/test_clean_edges.py``, kid_01's right shoulder).

    Parameters
    ----------
    layer : (H, W, 4) premultiplied pixels.
    kept, drawn : (H, W) the seam (bool) and the selection as drawn (coverage).

    Returns
    -------
    (H, W) bool.
    """
    out = np.zeros(kept.shape, bool)
    ys, xs = np.nonzero(kept)
    if ys.size == 0:
        return out
    p = layer[ys, xs]  # only the seam's pixels are looked at
    ink = (p[:, :3] / np.maximum(p[:, 3:4], 1e-6)).max(axis=-1) <= INK
    out[ys, xs] = (np.asarray(drawn)[ys, xs] <= 0) | ink
    return out
