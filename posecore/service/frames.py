"""Preview frames: the posed parts over what the parts left of the layer, in the application's format.

A drag frame touches every pixel of the rectangle it changes.  :func:`compose` copies the
pixels no posed part covers from the already-encoded layer, and composites the others
(posecore's disjoint-over, :func:`posecore.pixels.disjoint_over`, later parts on top) and
converts them to stored straight-alpha pixels (:func:`posecore.pixels.from_working`) in
compiled loops that read the layer only where a part covers it.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .windows import DTYPES, ORDERS, SCALES


@njit(cache=True, nogil=True, inline="always")
def _blend(top, below, out):
    """Disjoint-over of premultiplied ``top`` onto ``below``, into ``out`` (all 4 floats)."""
    one, zero = np.float32(1.0), np.float32(0.0)
    a, b = top[3], below[3]
    k = one
    if a + b > one and b > zero:
        k = min(max((one - a) / b, zero), one)
    for c in range(4):
        out[c] = top[c] + below[c] * k


@njit(cache=True, nogil=True, inline="always")
def _store(v, s, out, y, x, order, scale, integer):
    """Premultiplied ``v`` -> straight alpha, rounded like posecore's ``from_working``, into out[y, x]
    (``s``: scratch for 4 floats)."""
    one, zero = np.float32(1.0), np.float32(0.0)
    alpha = min(max(v[3], zero), one)
    for c in range(3):
        s[c] = min(max(min(max(v[c], zero), one) / alpha, zero), one) if alpha > zero else zero
    s[3] = alpha
    if integer:
        for c in range(4):
            s[c] = np.rint(s[c] * scale)
        if s[3] == zero:
            s[0] = s[1] = s[2] = zero
    for c in range(4):
        out[y, x, c] = s[order[c]]


@njit(cache=True, nogil=True)
def _one(out, below, bx, by, patch, ox, oy, step, order, scale, integer):
    """One part straight into ``out``: its pixels over ``below`` (at ``out``'s (bx, by))."""
    one = np.float32(1.0)
    h, w = out.shape[0], out.shape[1]
    v = np.empty(4, np.float32)
    under = np.empty(4, np.float32)
    s = np.empty(4, np.float32)
    first_y = first_x = 0
    for qy in range(patch.shape[0]):
        for qx in range(patch.shape[1]):
            top = patch[qy, qx]
            if top[3] <= 0:
                continue
            opaque = top[3] >= one
            done = False
            for dy in range(step):
                y = oy + qy * step + dy
                if y < 0 or y >= h:
                    continue
                for dx in range(step):
                    x = ox + qx * step + dx
                    if x < 0 or x >= w:
                        continue
                    if opaque and done:  # the same value for the whole block
                        for c in range(4):
                            out[y, x, c] = out[first_y, first_x, c]
                        continue
                    for c in range(4):
                        under[c] = below[y + by, x + bx, c]
                    _blend(top, under, v)
                    _store(v, s, out, y, x, order, scale, integer)
                    if opaque and not done:
                        done, first_y, first_x = True, y, x


@njit(cache=True, nogil=True)
def _over(acc, touched, below, bx, by, patch, ox, oy, step):
    """Disjoint-over of ``patch`` onto ``acc`` (``below`` where nothing was drawn yet)."""
    h, w = acc.shape[0], acc.shape[1]
    under = np.empty(4, np.float32)
    v = np.empty(4, np.float32)
    for y in range(max(0, oy), min(h, oy + patch.shape[0] * step)):
        qy = (y - oy) // step
        for x in range(max(0, ox), min(w, ox + patch.shape[1] * step)):
            top = patch[qy, (x - ox) // step]
            if top[3] <= 0:
                continue
            for c in range(4):
                under[c] = acc[y, x, c] if touched[y, x] else below[y + by, x + bx, c]
            _blend(top, under, v)
            for c in range(4):
                acc[y, x, c] = v[c]
            touched[y, x] = True


@njit(cache=True, nogil=True)
def _encode(out, acc, touched, order, scale, integer):
    s = np.empty(4, np.float32)
    for y in range(acc.shape[0]):
        for x in range(acc.shape[1]):
            if touched[y, x]:
                _store(acc[y, x], s, out, y, x, order, scale, integer)


def compose(rect, below, below_stored, origin, patches, fmt) -> np.ndarray:
    """The stored pixels of ``rect``: ``patches`` ((pixels, x, y, step), bottom first) over ``below``.

    ``below`` (working pixels) and ``below_stored`` (the same, encoded in ``fmt``) are placed at
    ``origin`` (layer coordinates) and cover ``rect``; None: over nothing (transparent).  A patch
    of ``step`` 2 is at half resolution (a draft), each of its pixels covering 2 x 2 pixels
    from (x, y) on.
    """
    bx, by, w, h = rect[0] - origin[0], rect[1] - origin[1], rect[2], rect[3]
    if below is None:
        below, bx, by = np.broadcast_to(np.zeros(4, np.float32), (h, w, 4)), 0, 0
        out = np.zeros((h, w, 4), DTYPES[fmt["dtype"]])
    else:
        out = below_stored[by:by + h, bx:bx + w].copy()
    patches = [(np.ascontiguousarray(p, np.float32), x - rect[0], y - rect[1], k) for p, x, y, k in patches if p.size]
    args = (np.asarray(ORDERS[fmt["order"]], np.int64), np.float32(SCALES.get(fmt["dtype"], 1.0)),
            fmt["dtype"] in SCALES)
    if len(patches) == 1:
        _one(out, below, bx, by, *patches[0], *args)
    elif patches:
        acc = np.empty((h, w, 4), np.float32)  # written only where a part draws
        touched = np.zeros((h, w), np.bool_)
        for p in patches:
            _over(acc, touched, below, bx, by, *p)
        _encode(out, acc, touched, *args)
    return out
