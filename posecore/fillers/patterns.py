"""Patterned backdrops (wallpaper): the classes of a crop that are pieces of a pattern, and its dots.

A wallpaper cut by segmentation falls into many pieces of one class (stripes, checks, large
dots), or into small dots that could not be kept as regions (taken as ink, merged into the class
around them or into a body of their colour).  :mod:`.illustration` re-synthesises such a
backdrop by patches of itself, dots included, or copies it along its period where it repeats
exactly (:func:`repeats`, :func:`periodic`).
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from .coverage import bbox, straight
from .regions import SAME


#: a class on the ring in at least this many pieces of median size within PIECE px is a
#: piece of a pattern (see :func:`patterned`)
PIECES = 5
PIECE = (50, 400)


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
    own colour elsewhere) are the pattern's too.  Large dots, which the ring cuts into parts
    of any size, are measured whole (:func:`_whole_pieces`); and the class a pattern's pieces
    lie in, or whose dots they are, is the pattern's too (:func:`_grounds`).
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
        if not out[k]:
            out[k] = _whole_pieces(cls, k, near)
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
    if rgba is not None and out.any():
        out |= _grounds(cls, info, near, rgba, ink, rgb, out)
    return out


#: at least this many of a class's pieces touching the ring are seen whole to be measured
WHOLE = 3


def _whole_pieces(cls, k, near):
    """Whether class ``k`` has at least :data:`PIECES` pieces touching the ring ``near`` (large
    dots of a wallpaper, which the ring cuts into parts of any size) and those of them seen whole
    (nothing without a class around them: not cut by the hole, by a region off the ring or by
    the crop's border; at least :data:`WHOLE`) are of median size within :data:`PIECE` and alike
    (upper quartile of their sizes at most :data:`DOT_ALIKE` times the lower)."""
    mine = cls == k
    lab, n = ndimage.label(mine)
    if n < PIECES:
        return False
    touch = np.zeros(n + 1, bool)
    touch[np.unique(lab[near & mine])] = True
    touch[0] = False
    if touch.sum() < PIECES:
        return False
    cut = ndimage.binary_dilation(np.pad(cls < 0, 1, constant_values=True))[1:-1, 1:-1]
    touch[np.unique(lab[cut & mine])] = False
    touch[0] = False
    if touch.sum() < WHOLE:
        return False
    size = np.bincount(lab.ravel(), minlength=n + 1)[touch]
    q1, q2, q3 = np.percentile(size, [25, 50, 75])
    return bool(PIECE[0] <= q2 < PIECE[1] and q3 <= DOT_ALIKE * q1)


def _grounds(cls, info, near, rgba, ink, rgb, pat):
    """The classes that make a pattern with the patterned classes ``pat``: the ground their
    pieces lie in, and the pieces that lie in them.  A class is such a ground when the dots
    (:func:`dots`) it holds touching the ring ``near`` are, most of their pixels, of patterned
    classes (dots of a colour of their own are a class of pieces, the ground around them is one
    piece); a class is such a piece when most of its pixels on the ring are dots of a patterned
    class (the narrower stripes of two, which the ring cuts into small parts)."""
    out = np.zeros(len(info), bool)
    for k in range(len(info)):
        ring_k = near & (cls == k)
        if ring_k.sum() < PIECES * DOT[0] // 2:
            continue
        win = bbox(ring_k, int(np.sqrt(DOT[1])) + 1)
        m = dots(rgba[win], cls[win], info, k, near[win], None if ink is None else ink[win],
                 labels=True, rgb=rgb[win])
        if not m.any():
            continue
        c = cls[win][m]
        if pat[k]:  # the classes of its dots that are, on the ring, mostly its dots
            for j in np.unique(c[c >= 0]):
                ring_j = near[win] & (cls[win] == j)
                out[j] |= not pat[j] and float((m & ring_j).sum()) >= 0.5 * ring_j.sum()
        else:
            out[k] |= float(np.mean((c >= 0) & pat[np.maximum(c, 0)])) >= 0.5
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


#: a pattern's repeats are searched among the shifts up to this many px along each axis
PERIOD_MAX = 48
#: shorter shifts (px) than this are not repeats (copying from next door smears, not repeats)
PERIOD_MIN = 4
#: a shift repeats the pattern when its source pixels differ from their shifted selves by at most
#: this share of what unrelated pixels differ by (mean squared, twice the pattern's variance)
REPEAT = 0.06
#: ... over at least this many pairs of source pixels
OVERLAP = 256
#: the pattern is copied along the best repeat of each of this many sectors of direction (a
#: stripe's repeats along itself are all exact: the ones across it reach where those do not)
SECTORS = 16


def repeats(rgb, src):
    """Integer shifts ``(dy, dx)`` under which the pattern's source pixels ``src`` repeat, best first.

    For every shift up to :data:`PERIOD_MAX` px, the mean squared difference (over R, G, B) of
    the source pixels and the source pixels that shift away (by FFT correlation); a shift
    repeats the pattern when that is at most :data:`REPEAT` of twice the pattern's variance and
    it is a local minimum (a printed wallpaper's stripes, checks and dots repeat exactly, the
    grain of a painted one does not).  The best of each of :data:`SECTORS` directions, the
    closest repeats first (a period that is not a whole number of px repeats best over a few
    periods).
    """
    from scipy import fft
    h, w = src.shape
    m = src.astype(np.float64)
    if m.sum() < OVERLAP:
        return []
    # zero padding by PERIOD_MAX keeps the shifts searched from wrapping round
    shape = (fft.next_fast_len(h + PERIOD_MAX + 1, real=True),
             fft.next_fast_len(w + PERIOD_MAX + 1, real=True))
    fm = fft.rfft2(m, shape)
    # sum_x a(x) b(x + s) for every s is irfft2(conj(A) B); the sums of squared differences of
    # the source pixels and their shifted selves, over R, G, B, summed before the one inverse
    acc = np.zeros_like(fm)
    var = 0.0
    for c in range(3):
        v = np.where(src, rgb[..., c], 0.0)
        fv, fv2 = fft.rfft2(v, shape), fft.rfft2(v * v, shape)
        acc += np.conj(fv2) * fm + np.conj(fm) * fv2 - 2.0 * np.conj(fv) * fv
        var += float(np.var(rgb[..., c][src]))
    if var <= 1e-6:
        return []
    n = fft.irfft2(np.conj(fm) * fm, shape)
    ssd = fft.irfft2(acc, shape)
    ok = n >= OVERLAP
    msd = np.where(ok, np.maximum(ssd, 0.0) / np.maximum(n, 1.0), np.inf)
    dy = np.fft.fftfreq(shape[0], 1.0 / shape[0]).astype(int)
    dx = np.fft.fftfreq(shape[1], 1.0 / shape[1]).astype(int)
    DY, DX = np.meshgrid(dy, dx, indexing="ij")
    near = (np.abs(DY) <= PERIOD_MAX) & (np.abs(DX) <= PERIOD_MAX) & (np.hypot(DY, DX) >= PERIOD_MIN)
    low = msd == ndimage.minimum_filter(msd, size=3, mode="wrap")
    good = near & low & (msd <= REPEAT * 2.0 * var)
    ys, xs = np.nonzero(good)
    sy, sx, v = DY[ys, xs], DX[ys, xs], msd[ys, xs]
    sector = ((np.arctan2(sy, sx) + np.pi) / (2 * np.pi) * SECTORS).astype(int) % SECTORS
    best = []
    for k in range(SECTORS):
        i = np.flatnonzero(sector == k)
        if i.size:
            j = i[np.argmin(v[i])]
            best.append((float(v[j]), int(sy[j]), int(sx[j])))
    return [(a, b) for _, a, b in sorted(best)]


def periodic(rgb, src, part, shifts):
    """Straight colour (H, W, 3) on ``part`` copied from ``src`` along the pattern's repeats
    ``shifts`` (:func:`repeats`): each pixel from the best shift that lands on a source pixel,
    or on a pixel filled so already (a few rounds); None when some pixel of ``part`` gets none."""
    h, w = src.shape
    out = np.zeros(rgb.shape)
    have = src.copy()
    val = np.where(src[..., None], rgb, 0.0)
    todo = part & ~src
    for _ in range(8):
        if not todo.any():
            break
        got = np.zeros(src.shape, bool)
        for sy, sx in shifts:
            ys, xs = np.nonzero(todo & ~got)
            ty, tx = ys + sy, xs + sx
            inb = (ty >= 0) & (ty < h) & (tx >= 0) & (tx < w)
            ys, xs, ty, tx = ys[inb], xs[inb], ty[inb], tx[inb]
            use = have[ty, tx]
            ys, xs, ty, tx = ys[use], xs[use], ty[use], tx[use]
            val[ys, xs] = val[ty, tx]
            got[ys, xs] = True
        if not got.any():
            break
        have |= got
        todo &= ~got
    if todo.any():
        return None
    out[part] = val[part]
    return out
