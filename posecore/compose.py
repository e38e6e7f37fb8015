"""Compose: fill the vacated area and put the posed parts back, on the window posing needs.

:func:`compose` works on the arrays it is given (a whole layer, or a window of one);
:func:`compose_window` cuts the window the parts need out of a canvas (converting only it) and
pastes the result back once (:class:`~posecore.pixels.PastedCanvas`).
"""
from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np

from . import plugins, root_seal
from .data import Patch, Rig, nonzero_box
from .document import place
from .pixels import CanvasView, PastedCanvas, disjoint_over_into, exceeds_alpha, over_into, window_of

#: a pixel is vacated when the part's alpha there dropped by more than this
VACATED = 1.0 / 512
#: context the hole-fillers get around the parts' rest footprints (px): at least what any
#: built-in filler reads around a hole (``illustration``'s crop margin is at most 64 px)
FILL_MARGIN = 72


def compose(layer: np.ndarray, remaining: np.ndarray, posed: Sequence["PosedPart"], fill: str,
            unread: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fill the vacated area and put the posed parts back.

    After the fill (any filler but ``none``) the root is sealed: vacated pixels left clear in
    a narrow notch between the posed parts and the body's kept rim take the body's colour
    (:func:`posecore.root_seal.seal_root`).

    Parameters
    ----------
    layer : the source layer, before any part was taken off.
    remaining : the layer with the parts taken off (``layer * (1 - coverage)``).
    posed : posed parts from this layer, in z-order (later on top).
    fill : a registered hole-filler's name.
    unread : (H, W) bool, pixels of ``remaining`` the filler must not read as context besides
        the parts' rest footprints: the cut art of the root seams the parts left with the body
        (:func:`unread_seams`) -- a sliver of the body's edge along the lasso, the end of the
        limb's outline where it joins the body's -- that the filler would continue as if
        drawn so.  They stay as they are (they are not vacated).

    Returns
    -------
    composite : the layer with the parts posed (disjoint-over, exact when unmoved).
    under : the layer to stack under the part layers: src-over of the parts on it
        gives ``composite`` exactly.
    hole : the vacated area that was filled.
    """
    composite, under, hole = _compose(layer[..., 3], exceeds_alpha(layer, 1e-4), remaining, posed,
                                      fill, unread)
    return composite, under(), hole


def _compose(layer_alpha, hdr: bool, remaining, posed, fill, unread, own_remaining: bool = False):
    """:func:`compose` given the layer's alpha and whether its colour exceeds its alpha (float
    colour above 1: kept), its ``under`` a function that computes it (only layered outputs need it).

    ``own_remaining``: ``remaining`` is the caller's scratch, filled and composed in place.
    Every step touches only what it can change (the parts' boxes, the hole's box); the float32
    operations are those of the whole-layer formulas, so the pixels are the same."""
    h, w = layer_alpha.shape[:2]
    boxes = [_patch_box(p.patch, w, h) for p in posed]
    x0, y0 = min([b[0] for b in boxes], default=0), min([b[1] for b in boxes], default=0)
    x1, y1 = max([b[2] for b in boxes], default=0), max([b[3] for b in boxes], default=0)
    x1, y1 = max(x1, x0), max(y1, y0)
    # the parts over each other, on the box they cover, each on its own box (outside it
    # ``over`` keeps the bottom)
    parts_all = np.zeros((y1 - y0, x1 - x0, 4), np.float32)
    for p, (bx0, by0, bx1, by1) in zip(posed, boxes):
        over_into(p.patch.pixels[by0 - p.patch.y:by1 - p.patch.y, bx0 - p.patch.x:bx1 - p.patch.x],
                  parts_all[by0 - y0:by1 - y0, bx0 - x0:bx1 - x0])
    rest_parts_alpha = layer_alpha - remaining[..., 3]
    footprint = rest_parts_alpha > 0
    rest_parts_alpha[y0:y1, x0:x1] -= parts_all[..., 3]
    hole = footprint & (rest_parts_alpha > VACATED)
    del rest_parts_alpha
    filled = remaining if own_remaining else np.array(remaining, np.float32, copy=True)
    hole_box = nonzero_box(hole)
    if hole_box is not None:
        given = remaining.view()
        given.flags.writeable = False  # the filler reads it (and must return a new array)
        avoid = footprint if unread is None else footprint | unread
        result = plugins.get("hole_fillers", fill).fill(given, hole.copy(), avoid.copy())
        hx0, hy0, hx1, hy1 = hole_box  # the filler's pixels in the hole, the layer's elsewhere
        np.copyto(filled[hy0:hy1, hx0:hx1], np.asarray(result[hy0:hy1, hx0:hx1], np.float32),
                  where=hole[hy0:hy1, hx0:hx1, None])
        del result, given
        if fill != "none":  # ("none": the vacated area stays clear, the root's notch too)
            _seal(filled, parts_all, (x0, y0), hole, remaining, hole_box)
    del footprint
    filled_box = filled[y0:y1, x0:x1].copy()  # what ``under`` keeps under opaque parts
    composite = filled  # (composed in place: the filled layer is no longer needed outside the box)
    for p, (bx0, by0, bx1, by1) in zip(posed, boxes):  # disjoint-over on each part's own box
        top = p.patch.pixels[by0 - p.patch.y:by1 - p.patch.y, bx0 - p.patch.x:bx1 - p.patch.x]
        disjoint_over_into(top, composite[by0:by1, bx0:bx1])
    if hdr:
        np.maximum(composite, 0.0, out=composite)
        np.clip(composite[..., 3], 0.0, 1.0, out=composite[..., 3])
    else:
        np.clip(composite, 0.0, 1.0, out=composite)

    def under() -> np.ndarray:
        """The layer under the parts, so that src-over of the part layers reproduces the
        composite; outside the parts' box (no part there) that is the composite itself."""
        out = composite.copy()
        if not hdr:
            np.minimum(out[..., :3], out[..., 3:4], out=out[..., :3])
        a = parts_all[..., 3]
        open_ = a < 1.0 - 1e-4
        box = out[y0:y1, x0:x1]
        np.copyto(box, filled_box, where=~open_[..., None])  # under an opaque part: the filled layer
        # where a part shows but does not cover: solved for; where no part paints, the solution
        # is the composite itself (as outside the box)
        ys, xs = np.nonzero(open_ & parts_all.any(axis=-1))
        top = parts_all[ys, xs]
        with np.errstate(divide="ignore", invalid="ignore"):
            solved = (composite[y0:y1, x0:x1][ys, xs] - top) / (1.0 - top[:, 3:4])
        if hdr:
            solved = np.maximum(solved, 0.0)
            solved[:, 3] = np.clip(solved[:, 3], 0.0, 1.0)
        else:
            solved = np.clip(solved, 0.0, 1.0)
            solved[:, :3] = np.minimum(solved[:, :3], solved[:, 3:4])
        box[ys, xs] = solved
        return out

    return composite, under, hole


def _seal(filled, parts_all, parts_origin, hole, remaining, hole_box) -> None:
    """:func:`~posecore.root_seal.seal_root` on the hole's box grown by what it reads, in place."""
    h, w = hole.shape
    m = root_seal.GAP + int(root_seal.BAND) + 2
    sx0, sy0 = max(hole_box[0] - m, 0), max(hole_box[1] - m, 0)
    sx1, sy1 = min(hole_box[2] + m, w), min(hole_box[3] + m, h)
    px, py = parts_origin
    parts_alpha = np.zeros((sy1 - sy0, sx1 - sx0), np.float32)
    ax0, ay0 = max(sx0, px), max(sy0, py)
    ax1, ay1 = min(sx1, px + parts_all.shape[1]), min(sy1, py + parts_all.shape[0])
    if ax1 > ax0 and ay1 > ay0:
        parts_alpha[ay0 - sy0:ay1 - sy0, ax0 - sx0:ax1 - sx0] = parts_all[ay0 - py:ay1 - py, ax0 - px:ax1 - px, 3]
    sub_hole = hole[sy0:sy1, sx0:sx1]
    kept = (remaining[sy0:sy1, sx0:sx1, 3] >= root_seal.OPAQUE) & ~sub_hole
    root_seal.seal_root(filled[sy0:sy1, sx0:sx1], parts_alpha, sub_hole, kept)


def unread_seams(rigs: Sequence[Rig], box=None) -> np.ndarray | None:
    """The rigs' root seams (:attr:`~posecore.data.Rig.seam`) as one (H, W) mask, cut to
    ``box`` ``(x0, y0, x1, y1)`` when given; None when no rig has one."""
    seams = [r.seam for r in rigs if r.seam is not None]
    if not seams:
        return None
    out = np.logical_or.reduce(seams) if len(seams) > 1 else seams[0]
    if box is not None:
        x0, y0, x1, y1 = box
        out = out[y0:y1, x0:x1]
    return np.array(out, bool)


def _patch_box(patch: Patch, width: int, height: int) -> tuple[int, int, int, int]:
    """``(x0, y0, x1, y1)`` of a patch on the canvas, clipped to it."""
    ph, pw = patch.pixels.shape[:2]
    x0, y0 = min(max(patch.x, 0), width), min(max(patch.y, 0), height)
    return x0, y0, max(min(patch.x + pw, width), x0), max(min(patch.y + ph, height), y0)


def work_window(rigs: Sequence[Rig], posed: Sequence["PosedPart"], width: int, height: int,
                margin: int = FILL_MARGIN) -> tuple[int, int, int, int]:
    """``(x0, y0, x1, y1)``: all that posing ``rigs`` as ``posed`` can change or read on a layer.

    The parts' rest footprints (the vacated area lies in them) grown by the fill's context
    ``margin``, joined with the posed parts' boxes, clipped to the canvas."""
    boxes = [r.selection.bbox() for r in rigs]
    boxes = [(b[0] - margin, b[1] - margin, b[2] + margin, b[3] + margin) for b in boxes if b is not None]
    boxes += [(p.patch.x, p.patch.y, p.patch.x + p.patch.pixels.shape[1], p.patch.y + p.patch.pixels.shape[0])
              for p in posed]
    if not boxes:
        return 0, 0, 0, 0
    x0, y0 = max(min(b[0] for b in boxes), 0), max(min(b[1] for b in boxes), 0)
    x1, y1 = min(max(b[2] for b in boxes), width), min(max(b[3] for b in boxes), height)
    return x0, y0, max(x1, x0), max(y1, y0)


def compose_window(layer, rigs: Sequence[Rig], posed: Sequence["PosedPart"], fill: str):
    """:func:`compose` on the window posing can change (:func:`work_window`), pasted once.

    Parameters
    ----------
    layer : (H, W, 4) the source layer (an array or a :class:`~posecore.pixels.CanvasView`):
        only the window is converted to working pixels.
    rigs, posed : the parts taken from this layer and their poses, in z-order.
    fill : a registered hole-filler's name (it gets the window: the hole and its context).

    Returns
    -------
    composite, under : :class:`~posecore.pixels.PastedCanvas` views, ``layer`` outside the
        window (the same pixels :func:`compose` gives on the whole canvas).
    hole : the vacated area inside the window.
    window : ``(x0, y0, x1, y1)``.
    """
    h, w = layer.shape[:2]
    x0, y0, x1, y1 = box = work_window(rigs, posed, w, h)
    remaining = window_of(layer, y0, y1, x0, x1)
    if not isinstance(layer, CanvasView):  # a view of the caller's array (a view's windows are new)
        remaining = remaining.copy()
    layer_alpha, hdr = remaining[..., 3].copy(), exceeds_alpha(remaining, 1e-4)
    for rig in rigs:  # the parts taken off one after another, as apply_spec takes them
        taken = rig.selection.bbox()  # (the coverage is zero outside it: ``* 1`` keeps the pixel)
        if taken is None:
            continue
        sx0, sy0 = max(taken[0], x0), max(taken[1], y0)
        sx1, sy1 = max(min(taken[2], x1), sx0), max(min(taken[3], y1), sy0)
        sub = remaining[sy0 - y0:sy1 - y0, sx0 - x0:sx1 - x0]
        sub *= (1.0 - rig.selection.coverage[sy0:sy1, sx0:sx1])[..., None]
    moved = [replace(p, patch=Patch(p.patch.pixels, p.patch.x - x0, p.patch.y - y0)) for p in posed]
    composite, under, hole = _compose(layer_alpha, hdr, remaining, moved, fill,
                                      unread_seams(rigs, box), own_remaining=True)
    composite.flags.writeable = False  # ``under`` is computed from it when first read
    return PastedCanvas(layer, composite, x0, y0), PastedCanvas(layer, under, x0, y0), hole, box
