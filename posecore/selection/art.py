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
    ring = ndimage.binary_dilation(core, structure=np.ones((3, 3), bool)) & ~core
    contact = np.bincount(labels[ring], minlength=n + 1)
    depth = np.asarray(depth, np.float64)
    keep &= depth >= MIN_DEPTH
    keep &= contact <= CONTACT_PER_DEPTH * depth + CONTACT_SLACK
    keep[0] = False
    return keep
