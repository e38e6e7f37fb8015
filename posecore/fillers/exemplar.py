"""``exemplar``: patch-based synthesis of the vacated area from the rest of the layer.

The hole's colour is re-synthesised from patches of the layer in the spirit of
Wexler, Shechtman & Irani (2007) with the PatchMatch nearest-neighbour search
of Barnes et al. (2009):

* **Alpha is decided first**, by the shared coverage rule of
  :mod:`posecore.fillers.coverage` (the same silhouette ``diffusion`` gives),
  and kept fixed.  The patch distance includes alpha, so a target patch on the
  new silhouette edge is matched by a source patch on an existing edge (with its
  outline), and a target inside the body by a patch from inside the body.
* **Sources** are the 7x7 patches lying entirely inside the image and entirely
  outside ``avoid`` (so no source ever contains a pixel of a moved part or of the
  hole), within a window around the hole that extends the hole's bounding box by
  its own size (at least 64 px) on every side.
* **Targets** are the patches overlapping the hole.  Their distance to a source
  is the sum of squared differences of premultiplied RGBA over the target's
  trusted pixels (known pixels and the current hole estimate; remnants of the
  part in ``avoid`` outside the hole and pixels outside the image are ignored).
* **Coarse to fine**: a pyramid of 2x box reductions, deep enough that the hole
  is about a patch thick at the coarsest level but at most 4x reduced (deeper
  pyramids lose the texture's scale and drift to flat average colours).  The
  coarsest level is initialised by *onion peeling*: ring by ring from the
  boundary inwards, each hole pixel takes the centre of its best source patch,
  compared on the pixels already filled (RGBA) and on the still pending ones
  (their fixed alpha).  At each level a few EM rounds alternate a PatchMatch
  search (random init or the upsampled field from the coarser level,
  propagation in alternating scan order, random search with halving radius)
  with voting: every hole pixel becomes the average of the source pixels the
  overlapping target patches map it to, weighted by ``exp(-cost / median)``.
  The voted colour is taken in straight space and premultiplied by the fixed
  alpha.

The kernels are compiled with numba (``cache=True``); the first call in a fresh
environment pays the compilation (a few seconds).  Results are deterministic
for a given ``seed``.
"""
from __future__ import annotations

import numpy as np
from numba import njit
from scipy import ndimage

from .base import FillerBase
from .coverage import bbox, fill_domain, fill_rgba
from .diffusion import weighted_harmonic

#: patch radius: patches are (2 R + 1)^2 = 7x7
R = 3
#: random candidates per peel, shared by its pixels (onion-peel init at the coarsest level)
ONION_BUDGET = 1 << 18
#: pyramid depth cap: the coarsest level is at most 4x reduced, so line work and
#: texture keep their scale there (deeper pyramids drift to flat "average" colours)
MAX_LEVELS = 3


@njit(cache=True, nogil=True)
def _cost(img, state, ty, tx, sy, sx, r, best):
    """Patch distance, stopped early past ``best``: the squared RGBA difference over the
    target's pixels of state 1 (trusted), alpha only over state 2 (pending hole pixels of
    the onion peel), nothing over state 0 (untrusted or outside the image)."""
    h, w = state.shape
    c = 0.0
    for dy in range(-r, r + 1):
        y = ty + dy
        if y < 0 or y >= h:
            continue
        yy = sy + dy
        for dx in range(-r, r + 1):
            x = tx + dx
            if x < 0 or x >= w:
                continue
            st = state[y, x]
            if st == 0:
                continue
            xx = sx + dx
            d3 = img[y, x, 3] - img[yy, xx, 3]
            c += d3 * d3
            if st == 1:
                d0 = img[y, x, 0] - img[yy, xx, 0]
                d1 = img[y, x, 1] - img[yy, xx, 1]
                d2 = img[y, x, 2] - img[yy, xx, 2]
                c += d0 * d0 + d1 * d1 + d2 * d2
        if c >= best:
            return c
    return c


@njit(cache=True, nogil=True)
def _search(img, state, valid, y, x, by, bx, bc, r, maxrad):
    """Random search around the current best source ``(by, bx)`` (cost ``bc``), radius halving."""
    h, w = valid.shape
    rad = maxrad
    while rad >= 1:
        cy = min(max(by + np.random.randint(-rad, rad + 1), 0), h - 1)
        cx = min(max(bx + np.random.randint(-rad, rad + 1), 0), w - 1)
        if valid[cy, cx] and (cy != by or cx != bx):
            c = _cost(img, state, y, x, cy, cx, r, bc)
            if c < bc:
                by, bx, bc = cy, cx, c
        rad //= 2
    return by, bx, bc


@njit(cache=True, nogil=True)
def _init(img, state, valid, tys, txs, srcy, srcx, nnf_y, nnf_x, cost, r, seed):
    """Random source for every target whose field entry is unset or invalid; costs."""
    np.random.seed(seed)
    ns = srcy.size
    for k in range(tys.size):
        y = tys[k]
        x = txs[k]
        sy = nnf_y[y, x]
        sx = nnf_x[y, x]
        if sy < 0 or not valid[sy, sx]:
            i = np.random.randint(0, ns)
            sy = srcy[i]
            sx = srcx[i]
            nnf_y[y, x] = sy
            nnf_x[y, x] = sx
        cost[y, x] = _cost(img, state, y, x, sy, sx, r, np.inf)


@njit(cache=True, nogil=True)
def _patchmatch(img, state, valid, is_target, tys, txs, nnf_y, nnf_x, cost, r, iters, seed):
    """PatchMatch iterations: propagation (alternating scan order) + random search."""
    np.random.seed(seed)
    h, w = valid.shape
    n = tys.size
    maxrad = max(h, w)
    for it in range(iters):
        if it % 2 == 0:
            start, stop, step, d = 0, n, 1, 1
        else:
            start, stop, step, d = n - 1, -1, -1, -1
        for k in range(start, stop, step):
            y = tys[k]
            x = txs[k]
            by = nnf_y[y, x]
            bx = nnf_x[y, x]
            bc = cost[y, x]
            # propagation from the left/right and upper/lower neighbour
            px = x - d
            if 0 <= px < w and is_target[y, px]:
                cy = nnf_y[y, px]
                cx = nnf_x[y, px] + d
                if 0 <= cx < w and valid[cy, cx] and (cy != by or cx != bx):
                    c = _cost(img, state, y, x, cy, cx, r, bc)
                    if c < bc:
                        by, bx, bc = cy, cx, c
            py = y - d
            if 0 <= py < h and is_target[py, x]:
                cy = nnf_y[py, x] + d
                cx = nnf_x[py, x]
                if 0 <= cy < h and valid[cy, cx] and (cy != by or cx != bx):
                    c = _cost(img, state, y, x, cy, cx, r, bc)
                    if c < bc:
                        by, bx, bc = cy, cx, c
            by, bx, bc = _search(img, state, valid, y, x, by, bx, bc, r, maxrad)
            nnf_y[y, x] = by
            nnf_x[y, x] = bx
            cost[y, x] = bc


@njit(cache=True, nogil=True)
def _vote(img, hole, tys, txs, nnf_y, nnf_x, cost, r, scale, acc, wsum):
    """Accumulate, for every hole pixel, the source pixels the covering targets map it to."""
    h, w = hole.shape
    for k in range(tys.size):
        y = tys[k]
        x = txs[k]
        sy = nnf_y[y, x]
        sx = nnf_x[y, x]
        wgt = 1.0 if scale <= 0.0 else np.exp(-cost[y, x] / scale)
        for dy in range(-r, r + 1):
            yy = y + dy
            if yy < 0 or yy >= h:
                continue
            for dx in range(-r, r + 1):
                xx = x + dx
                if xx < 0 or xx >= w or not hole[yy, xx]:
                    continue
                for ch in range(4):
                    acc[yy, xx, ch] += wgt * img[sy + dy, sx + dx, ch]
                wsum[yy, xx] += wgt


@njit(cache=True, nogil=True)
def _onion(img, known, hole, valid, srcy, srcx, nnf_y, nnf_x, r, budget, seed):
    """Initialise the hole from the boundary inwards, one ring ("peel") at a time.

    Each pixel of a peel takes the centre colour of its best source patch, the
    patch distance counting the already filled pixels (RGBA) and the still
    pending hole pixels (their fixed alpha only).  Candidates: the neighbours'
    sources shifted (propagation), random sources, then a random search.
    """
    np.random.seed(seed)
    h, w = hole.shape
    # 0 untrusted, 1 filled/known, 2 pending hole pixel
    state = np.zeros((h, w), dtype=np.int8)
    for y in range(h):
        for x in range(w):
            if known[y, x]:
                state[y, x] = 1
            elif hole[y, x]:
                state[y, x] = 2
    ns = srcy.size
    maxrad = max(h, w)
    py = np.empty(h * w, dtype=np.int64)
    px = np.empty(h * w, dtype=np.int64)
    while True:
        n = 0
        for y in range(h):
            for x in range(w):
                if state[y, x] != 2:
                    continue
                touch = False
                for dy in range(-1, 2):
                    for dx in range(-1, 2):
                        yy = y + dy
                        xx = x + dx
                        if 0 <= yy < h and 0 <= xx < w and state[yy, xx] == 1:
                            touch = True
                if touch:
                    py[n] = y
                    px[n] = x
                    n += 1
        if n == 0:
            break
        k = max(16, min(ns, budget // n))
        for i in range(n):
            y = py[i]
            x = px[i]
            by = -1
            bx = -1
            bc = np.inf
            for dy in range(-1, 2):
                for dx in range(-1, 2):
                    yy = y + dy
                    xx = x + dx
                    if 0 <= yy < h and 0 <= xx < w and nnf_y[yy, xx] >= 0 and hole[yy, xx]:
                        cy = nnf_y[yy, xx] - dy
                        cx = nnf_x[yy, xx] - dx
                        if 0 <= cy < h and 0 <= cx < w and valid[cy, cx]:
                            c = _cost(img, state, y, x, cy, cx, r, bc)
                            if c < bc:
                                by, bx, bc = cy, cx, c
            for j in range(k):
                q = np.random.randint(0, ns)
                c = _cost(img, state, y, x, srcy[q], srcx[q], r, bc)
                if c < bc:
                    by, bx, bc = srcy[q], srcx[q], c
            by, bx, bc = _search(img, state, valid, y, x, by, bx, bc, r, maxrad)
            nnf_y[y, x] = by
            nnf_x[y, x] = bx
            a = img[y, x, 3]
            sa = img[by, bx, 3]
            if sa > 1e-3:
                for ch in range(3):
                    v = img[by, bx, ch] / sa
                    img[y, x, ch] = min(max(v, 0.0), 1.0) * a
        for i in range(n):
            state[py[i], px[i]] = 1


class _Level:
    """One pyramid level: current estimate, masks, fixed hole alpha, sources, targets."""

    def __init__(self, img, known, hole, alpha, r):
        self.img = np.ascontiguousarray(img, dtype=np.float32)
        self.known = known
        self.hole = hole
        self.alpha = alpha
        self.wt = (known | hole).astype(np.int8)  # state 1 trusted, 0 not (see _cost)
        h, w = known.shape
        interior = np.zeros((h, w), dtype=bool)
        if h > 2 * r and w > 2 * r:
            interior[r:h - r, r:w - r] = True
        blocked = ndimage.binary_dilation(~known, np.ones((2 * r + 1, 2 * r + 1), bool))
        self.valid = interior & ~blocked
        self.srcy, self.srcx = (a.astype(np.int64) for a in np.nonzero(self.valid))
        self.is_target = ndimage.binary_dilation(hole, np.ones((2 * r + 1, 2 * r + 1), bool))
        self.tys, self.txs = (a.astype(np.int64) for a in np.nonzero(self.is_target))
        self.nnf_y = np.full((h, w), -1, dtype=np.int64)
        self.nnf_x = np.full((h, w), -1, dtype=np.int64)
        self.cost = np.zeros((h, w), dtype=np.float64)


def _down(level_img, known, hole, alpha):
    """2x box reduction (odd sizes padded by untrusted pixels)."""
    h, w = known.shape
    ph, pw = h % 2, w % 2
    img = np.pad(level_img, ((0, ph), (0, pw), (0, 0)))
    kn = np.pad(known, ((0, ph), (0, pw)), constant_values=False)
    ho = np.pad(hole, ((0, ph), (0, pw)), constant_values=False)
    al = np.pad(alpha, ((0, ph), (0, pw)))
    h2, w2 = kn.shape[0] // 2, kn.shape[1] // 2
    img = img.reshape(h2, 2, w2, 2, 4).mean(axis=(1, 3))
    al = al.reshape(h2, 2, w2, 2).mean(axis=(1, 3))
    kn = kn.reshape(h2, 2, w2, 2).all(axis=(1, 3))
    ho = ho.reshape(h2, 2, w2, 2).any(axis=(1, 3))
    return img.astype(np.float32), kn, ho & ~kn, al.astype(np.float32)


def _apply_vote(lv, scale):
    acc = np.zeros(lv.img.shape, dtype=np.float64)
    wsum = np.zeros(lv.hole.shape, dtype=np.float64)
    _vote(lv.img, lv.hole, lv.tys, lv.txs, lv.nnf_y, lv.nnf_x, lv.cost, R, scale, acc, wsum)
    m = lv.hole & (wsum > 0)
    voted = acc[m] / wsum[m][:, None]
    va = voted[:, 3]
    a = lv.alpha[m].astype(np.float64)
    ok = va > 1e-3
    rgb = lv.img[m, :3].astype(np.float64)
    rgb[ok] = np.clip(voted[ok, :3] / va[ok, None], 0.0, 1.0) * a[ok, None]
    lv.img[m, :3] = rgb
    lv.img[m, 3] = a


def synthesise(init, known, hole, seed=0, em_coarse=2, em_fine=2, pm_iters=3,
               max_levels=MAX_LEVELS, sharp=False):
    """Patch-synthesise the hole colour of ``init`` (premultiplied, hole alpha fixed).

    Parameters
    ----------
    init : (H, W, 4) float32 ndarray
        Known pixels, and an initial estimate (with its final alpha) in the hole.
    known : (H, W) bool ndarray
        Pixels that may serve as sources; every source patch lies inside it.
    hole : (H, W) bool ndarray
        Pixels to synthesise (disjoint from ``known``).
    seed : int
        Random seed.
    em_coarse, em_fine : int
        EM rounds at the coarsest and at the finest level (interpolated between).
    pm_iters : int
        PatchMatch iterations per EM round.
    max_levels : int or None
        At most this many pyramid levels (None: as deep as the hole needs).
    sharp : bool
        Finish with every hole pixel the centre of its own best source patch instead of
        the vote (the vote's average of overlapping patches softens fine grain).

    Returns
    -------
    (H, W, 4) float32 ndarray or None
        The synthesised image (``init`` outside the hole), or None when no
        source patch fits.
    """
    alpha = init[..., 3].copy()
    depth = ndimage.distance_transform_edt(hole).max()
    want = max(0, int(np.ceil(np.log2(max(depth, 1.0) / (2 * R)))))
    if max_levels is not None:
        want = min(want, max_levels - 1)
    levels = [(init, known, hole, alpha)]
    while len(levels) <= want:
        nxt = _down(*levels[-1])
        if min(nxt[1].shape) < 8 * R or nxt[1].sum() < 16 * (2 * R + 1) ** 2:
            break
        levels.append(nxt)
    pyramid = [_Level(*lv, R) for lv in levels]
    # drop coarse levels without sources
    while len(pyramid) > 1 and pyramid[-1].srcy.size == 0:
        pyramid.pop()
    if pyramid[0].srcy.size == 0:
        return None
    nlev = len(pyramid)
    prev = None
    for li in range(nlev - 1, -1, -1):
        lv = pyramid[li]
        if not lv.tys.size:
            continue
        if prev is not None:
            # upsample the coarser field: parent's source, doubled, plus the child offset
            py = np.minimum(lv.tys // 2, prev.nnf_y.shape[0] - 1)
            px = np.minimum(lv.txs // 2, prev.nnf_x.shape[1] - 1)
            sy, sx = prev.nnf_y[py, px], prev.nnf_x[py, px]
            has = sy >= 0
            cy = np.clip(2 * sy + lv.tys % 2, 0, lv.valid.shape[0] - 1)
            cx = np.clip(2 * sx + lv.txs % 2, 0, lv.valid.shape[1] - 1)
            has &= lv.valid[cy, cx]
            lv.nnf_y[lv.tys[has], lv.txs[has]] = cy[has]
            lv.nnf_x[lv.tys[has], lv.txs[has]] = cx[has]
            # the coarse solution, brought up
            up = np.repeat(np.repeat(prev.img, 2, axis=0), 2, axis=1)[:lv.hole.shape[0],
                                                                      :lv.hole.shape[1]]
            a = lv.alpha[lv.hole]
            ua = up[lv.hole, 3]
            ok = ua > 1e-3
            rgb = lv.img[lv.hole, :3]
            rgb[ok] = np.clip(up[lv.hole, :3][ok] / ua[ok, None], 0, 1) * a[ok, None]
            lv.img[lv.hole, :3] = rgb
        else:
            _onion(lv.img, lv.known, lv.hole, lv.valid, lv.srcy, lv.srcx,
                   lv.nnf_y, lv.nnf_x, R, ONION_BUDGET, seed + 7)
        _init(lv.img, lv.wt, lv.valid, lv.tys, lv.txs, lv.srcy, lv.srcx,
              lv.nnf_y, lv.nnf_x, lv.cost, R, seed + li)
        t = li / max(nlev - 1, 1)
        rounds = int(round(em_fine + t * (em_coarse - em_fine)))
        for em in range(rounds):
            _patchmatch(lv.img, lv.wt, lv.valid, lv.is_target, lv.tys, lv.txs,
                        lv.nnf_y, lv.nnf_x, lv.cost, R, pm_iters, seed + 1000 * li + em)
            scale = float(np.median(lv.cost[lv.tys, lv.txs])) + 1e-6
            _apply_vote(lv, scale)
        prev = lv
    lv = pyramid[0]
    if sharp and lv.tys.size:
        ys, xs = np.nonzero(lv.hole & (lv.nnf_y >= 0))
        sy, sx = lv.nnf_y[ys, xs], lv.nnf_x[ys, xs]
        sa = np.maximum(lv.img[sy, sx, 3:4], 1e-3)
        lv.img[ys, xs, :3] = np.clip(lv.img[sy, sx, :3] / sa, 0, 1) * lv.alpha[ys, xs, None]
    return lv.img


class ExemplarFiller(FillerBase):
    """Patch-based synthesis (PatchMatch, coarse-to-fine voting) from the rest of the layer.

    Good for texture and line work.  Alpha follows the silhouette rule of
    :mod:`posecore.fillers.coverage`; source patches never touch ``avoid``.

    Parameters
    ----------
    seed : int
        Random seed of the search (the result is deterministic for a seed).
    """

    name = "exemplar"

    def __init__(self, seed=0):
        self.seed = seed

    def fill_hole(self, layer, hole, avoid):
        """(:class:`~posecore.fillers.base.FillerBase` normalises the inputs and keeps only the hole.)"""
        out = layer.copy()
        domain = fill_domain(hole, avoid)
        box = bbox(domain, 2)
        known_box = ~avoid[box]
        init = fill_rgba(layer[box], domain[box], known_box, weighted_harmonic)
        # the estimate: known pixels, the diffusion fill on the domain, 0 on
        # other footprints (remnants of the parts are never read)
        est = out.copy()
        est[avoid & ~domain] = 0.0
        sub = est[box]
        db = domain[box]
        sub[db] = init[db]
        hr = bbox(hole, 0)
        margin = max(64, hr[0].stop - hr[0].start, hr[1].stop - hr[1].start)
        win = bbox(hole, margin)
        w_hole = hole[win]
        result = synthesise(est[win], ~avoid[win], w_hole, seed=self.seed)
        if result is None:  # no source patch fits: keep the diffusion fill
            result = est[win]
        sub = out[win]
        sub[w_hole] = result[w_hole]
        return out
