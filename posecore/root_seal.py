"""Seal the root: close the notch a turned part opens against the body it was cut from.

Turning a part rigidly about its root joint swings the corners of its root end away from the
body's kept rim: a narrow wedge of the vacated area opens between them, which a hole-filler
reading a transparent backdrop leaves clear (a light notch in the outline where the arm meets
the shoulder).  :func:`seal_root` gives such pixels the colour of the body next to them.

A pixel is sealed when it is

* vacated (in the hole: the part's art was there at rest, so the backdrop is never painted),
* not opaque once filled and covered by the posed parts (their combined alpha below
  1 - 1/512),
* bridged: on a straight segment of at most :data:`GAP` px from opaque art to opaque art (a
  union of closings by segments) -- a notch, not an open gap such as the space
  between a lowered arm and the torso,
* within :data:`BAND` px of the root: the body's opaque kept pixels that touch the vacated area
  (where the selection cut through opaque art).

It takes the premultiplied colour and alpha of the nearest opaque kept pixel of the body.
Nothing vacated, nothing sealed: the identity pose stays exact.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from .fillers.coverage import bbox

#: widest gap (px) a notch may have: segments of this length + 1, in :data:`ORIENTATIONS`
#: directions, close it (a bridge from opaque to opaque), a wider opening stays open
GAP = 8
ORIENTATIONS = 16
#: how far (px) from the root (the body's kept pixels along the cut) a pixel may be sealed
BAND = 10
#: alpha from which a pixel counts as opaque (the outline the notch is judged on)
OPAQUE = 0.5


def _segment(angle: float, gap: int) -> np.ndarray:
    """A centred digital segment of ``gap + 1`` pixels in direction ``angle``."""
    half = gap // 2 + 1
    t = np.arange(-gap / 2, gap / 2 + 0.5)
    out = np.zeros((2 * half + 1, 2 * half + 1), bool)
    out[np.rint(half + t * np.sin(angle)).astype(int), np.rint(half + t * np.cos(angle)).astype(int)] = True
    return out


def bridged(opaque: np.ndarray, gap: int = GAP) -> np.ndarray:
    """(H, W) bool: ``opaque`` and what segments of ``gap`` px or less join across it (the
    union of its closings by segments in :data:`ORIENTATIONS` directions)."""
    pad = gap + 2  # the closing must not see the window's edge as backdrop
    grown = np.pad(opaque, pad, mode="edge")
    out = np.zeros_like(grown)
    for k in range(ORIENTATIONS):
        out |= ndimage.binary_closing(grown, _segment(np.pi * k / ORIENTATIONS, gap))
    return out[pad:-pad, pad:-pad] | opaque


def root_notch(filled_alpha: np.ndarray, parts_alpha: np.ndarray, hole: np.ndarray,
               kept: np.ndarray, gap: int = GAP, band: float = BAND) -> np.ndarray:
    """(H, W) bool: the vacated pixels in a notch at the root (see the module's notes).

    Parameters
    ----------
    filled_alpha : (H, W) alpha of the layer after the fill.
    parts_alpha : (H, W) alpha of the posed parts over each other.
    hole : (H, W) bool, the vacated area.
    kept : (H, W) bool, the body's opaque pixels the selection left (not vacated).
    """
    out = np.zeros_like(hole)
    shown = 1.0 - (1.0 - filled_alpha) * (1.0 - parts_alpha)
    candidates = hole & (shown < 1.0 - 1.0 / 512)
    # the root: kept opaque body pixels touching the vacated area
    root = kept & ndimage.binary_dilation(hole, np.ones((3, 3), bool))
    if not candidates.any() or not root.any():
        return out
    candidates &= ndimage.distance_transform_edt(~root) <= band
    if not candidates.any():
        return out
    box = bbox(candidates, gap + 3)
    opaque = (filled_alpha[box] >= OPAQUE) | (parts_alpha[box] >= OPAQUE)
    full = bridged(opaque, gap)  # (on the candidates' box: a bridge reads gap px around them)
    # clear pixels bridged over, and part-covered ones inside what the bridges close (not
    # the soft outline of the art against the backdrop)
    inside = ~opaque | ndimage.binary_erosion(full, np.ones((3, 3), bool), border_value=1)
    out[box] = candidates[box] & full & inside
    return out


def seal_root(filled: np.ndarray, parts_alpha: np.ndarray, hole: np.ndarray, kept: np.ndarray,
              gap: int = GAP, band: float = BAND) -> int:
    """Give the root's notch (:func:`root_notch`) the nearest kept body pixel, in place.

    Parameters
    ----------
    filled : (H, W, 4) premultiplied float, the layer after the fill (changed in place).
    parts_alpha, hole, kept : as for :func:`root_notch`.

    Returns
    -------
    The number of pixels sealed.
    """
    notch = root_notch(filled[..., 3], parts_alpha, hole, kept, gap, band)
    n = int(notch.sum())
    if n:  # (the nearest kept pixel is within ``band``: the root is kept)
        box = bbox(notch, int(np.ceil(band)) + 1)
        _, (iy, ix) = ndimage.distance_transform_edt(~kept[box], return_indices=True)
        sub = filled[box]
        ys, xs = np.nonzero(notch[box])
        sub[ys, xs] = sub[iy[ys, xs], ix[ys, xs]]
    return n
