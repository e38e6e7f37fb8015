"""The posed mesh as a per-pixel source map: for every output pixel, where to sample the part;
and the bilinear sampler that samples the part there (:func:`sample_map`).

One pass over the triangles in draw order fills, row span by row span, the rest position of
each covered pixel centre (an affine function of the pixel inside a triangle) as array
coordinates in the part's pixels.  Pixels no triangle covers get :data:`OUTSIDE`, a position
whose bilinear taps all fall outside the part, so that sampling them gives transparent pixels.

Coverage: a pixel centre inside a triangle, with a tolerance of :data:`TOL` pixels, so that
centres on an edge are covered by both triangles.  A row's span ends are where the row
crosses the triangle's edges, each edge evaluated from its lower vertex to its upper one,
so two triangles sharing an edge compute the same crossing: no cracks.  Where the posed mesh
folds over itself the triangle drawn last wins.

The map's buffer ends in one spill pixel: a span's first :data:`HEAD` stores are made
without a branch, those past the span's end into the spill (:func:`_span`).

Two builds of the kernel fill bitwise the same map: ``posecore.warpers._mapfill``, in C with
AVX2 (four rows of a triangle at a time), where it is built and the CPU has AVX2
(:data:`C_KERNEL`) and the screen coordinates are finite and below 2**52, and
:func:`_source_map`, in numba, everywhere else (a source tree whose extension is not built,
e.g. for another Python).

Sampling: :func:`sample_map` interpolates bilinearly exactly as OpenCV 5's ``cv2.remap``
(float32, constant border 0) does.  Where the extension runs and the CPU has AVX2 and FMA
(:data:`C_SAMPLER`), ``_mapfill.sample`` computes it for 4-channel parts, bitwise OpenCV's and
faster (on one thread); other channel counts take ``cv2.remap``, images past OpenCV's 16-bit
addressing (:data:`CV_LIMIT`) without the extension the numba sampler.
"""
from __future__ import annotations

import math
import threading

import numpy as np
from numba import njit, uint64

from .raster import triangle_at

try:
    from . import _mapfill
except ImportError:          # not built (a source tree) or built for another Python
    _mapfill = None

#: source coordinate of the pixels no triangle covers (every bilinear tap outside the part)
OUTSIDE = np.float32(-16.0)
#: pixel centres this close to a triangle (in pixels) count as inside it
TOL = 1e-6
#: pixels of every row span stored without a branch (the rest of a longer span in a loop)
HEAD = 4
#: whether the C kernel fills the maps (built, and the CPU has AVX2)
C_KERNEL = _mapfill is not None and _mapfill.has_avx2()
#: whether the C sampler samples them (built, and the CPU has AVX2 and FMA)
C_SAMPLER = _mapfill is not None and hasattr(_mapfill, "has_fma") and _mapfill.has_fma()
#: the C kernel keeps columns and rows in 32-bit lanes: boxes reaching further take numba
C_BOX_LIMIT = 2 ** 30


@njit(cache=True, nogil=True, inline="always", error_model="numpy")
def _slope(xa, ya, xb, yb):
    return (xb - xa) / (yb - ya) if yb > ya else 0.0


@njit(cache=True, nogil=True, error_model="numpy", boundscheck=False)
def _source_map(screen, tris, order, attr, x0, y0, h, w, sx, sy, flat):
    ylast = y0 + h - 1
    xlast = x0 + w - 1
    for oi in range(order.shape[0]):
        a, b, c, ax, ay, bx, by, cx, cy = triangle_at(screen, tris, order[oi])
        # vertices sorted by y: (qx0, qy0) lowest, (qx2, qy2) highest
        qx0, qy0, qx1, qy1, qx2, qy2 = ax, ay, bx, by, cx, cy
        if qy1 < qy0:
            qx0, qy0, qx1, qy1 = qx1, qy1, qx0, qy0
        if qy2 < qy1:
            qx1, qy1, qx2, qy2 = qx2, qy2, qx1, qy1
            if qy1 < qy0:
                qx0, qy0, qx1, qy1 = qx1, qy1, qx0, qy0
        r0 = max(int(math.ceil(qy0 - TOL - 0.5)), y0)
        r1 = min(int(math.floor(qy2 + TOL - 0.5)), ylast)
        if r0 > r1:
            continue
        area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax)
        if abs(area) < 1e-12:
            continue
        inv = 1.0 / area
        # the rest position minus the origin and the half pixel is an affine function of the
        # posed pixel (column px, row py): u = uo + ux * px + uy * py (likewise v)
        ua = attr[a, 0] - sx; ub = attr[b, 0] - sx; uc = attr[c, 0] - sx
        va = attr[a, 1] - sy; vb = attr[b, 1] - sy; vc = attr[c, 1] - sy
        ux = ((ub - ua) * (cy - ay) - (uc - ua) * (by - ay)) * inv
        uy = ((uc - ua) * (bx - ax) - (ub - ua) * (cx - ax)) * inv
        vx = ((vb - va) * (cy - ay) - (vc - va) * (by - ay)) * inv
        vy = ((vc - va) * (bx - ax) - (vb - va) * (cx - ax)) * inv
        uo = ua + ux * (0.5 - ax) + uy * (0.5 - ay)
        vo = va + vx * (0.5 - ax) + vy * (0.5 - ay)
        # a row's span lies between the long edge (0-2) and a short one (0-1 below vertex 1,
        # 1-2 above), each evaluated from its lower vertex up, so that triangles sharing an
        # edge agree on where a row crosses it; near vertex 1 both short edges count
        s02 = _slope(qx0, qy0, qx2, qy2)
        s01 = _slope(qx0, qy0, qx1, qy1)
        s12 = _slope(qx1, qy1, qx2, qy2)
        below1 = qy1 + TOL
        above1 = qy1 - TOL
        row = (r0 - y0) * w - x0      # flat pixel index of column 0 of row py
        py = r0
        yc = r0 + 0.5                 # the row's centre, py + 0.5 (kept as a float: no conversion a row)
        # rows below vertex 1: the long edge and edge 0-1
        while py <= r1 and yc < above1:
            dy = max(yc, qy0) - qy0
            xa = qx0 + dy * s02
            xb = qx0 + dy * s01
            _span(flat, row, min(xa, xb), max(xa, xb), x0, xlast, uo, ux, uy, vo, vx, vy, yc - 0.5)
            row += w
            py += 1
            yc += 1.0
        # rows at vertex 1 (within TOL of it): both short edges and the vertex itself
        while py <= r1 and yc <= below1:
            ycl = min(max(yc, qy0), qy2)
            xa = qx0 + (ycl - qy0) * s02
            xb = qx0 + (min(ycl, qy1) - qy0) * s01
            xc = qx1 + (max(ycl, qy1) - qy1) * s12
            _span(flat, row, min(min(min(xa, xb), xc), qx1), max(max(max(xa, xb), xc), qx1),
                  x0, xlast, uo, ux, uy, vo, vx, vy, yc - 0.5)
            row += w
            py += 1
            yc += 1.0
        # rows above vertex 1: the long edge and edge 1-2
        while py <= r1:
            ycl = min(yc, qy2)
            xa = qx0 + (ycl - qy0) * s02
            xb = qx1 + (ycl - qy1) * s12
            _span(flat, row, min(xa, xb), max(xa, xb), x0, xlast, uo, ux, uy, vo, vx, vy, yc - 0.5)
            row += w
            py += 1
            yc += 1.0


@njit(cache=True, nogil=True, inline="always", error_model="numpy", boundscheck=False)
def _span(flat, row, xl, xr, x0, xlast, uo, ux, uy, vo, vx, vy, py):
    """Fill the pixels of row ``py`` whose centres lie in [xl - TOL, xr + TOL].

    The first :data:`HEAD` pixels are stored unconditionally, those past the span's end into
    the spill pixel (the last of ``flat``): most spans of a small triangle are that short,
    and a loop whose length varies row by row costs a mispredicted branch per row.
    """
    c0 = max(int(math.ceil(xl - TOL - 0.5)), x0)
    c1 = min(int(math.floor(xr + TOL - 0.5)), xlast)
    n = c1 - c0 + 1
    u = uo + ux * c0 + uy * py
    v = vo + vx * c0 + vy * py
    # unsigned indices: no negative-index wraparound in the stores
    i = uint64(2 * (row + c0))
    spill = uint64(flat.shape[0] - 2)
    for j in range(HEAD):
        k = i + uint64(2 * j) if j < n else spill
        flat[k] = u
        flat[k + uint64(1)] = v
        u += ux
        v += vx
    if n > HEAD:
        k = i + uint64(2 * HEAD)
        for _ in range(n - HEAD):
            flat[k] = u
            flat[k + uint64(1)] = v
            u += ux
            v += vx
            k += uint64(2)


def source_map(screen: np.ndarray, triangles: np.ndarray, order: np.ndarray, attr: np.ndarray,
               box: tuple[int, int, int, int], origin: tuple[int, int]) -> np.ndarray:
    """Array coordinates (x, y) in the part (placed at ``origin``) of every pixel of ``box``.

    Parameters
    ----------
    screen : (V, 2) posed vertex positions in pixels.
    triangles : (T, 3) vertex indices.
    order : (T,) drawing order (later wins on overlap).
    attr : (V, 2) rest vertex positions in pixels.
    box : ``(x0, y0, x1, y1)`` pixel box to cover (end exclusive).
    origin : the part's pixel ``(x, y)`` in the same frame as ``attr``.

    Returns
    -------
    (h, w, 2) float32: ``(column, row)`` to sample in the part's array, the rest position
    of the pixel centre minus the origin and the half pixel; :data:`OUTSIDE` where nothing
    covers the pixel.
    """
    x0, y0, x1, y1 = box
    h, w = max(y1 - y0, 0), max(x1 - x0, 0)
    return fill_source_map(screen, triangles, order, attr, box, origin,
                           np.full(map_floats(h, w), OUTSIDE, np.float32))


def map_floats(h: int, w: int) -> int:
    """Floats in the buffer of an (h, w) source map: the map, then one spill pixel."""
    return 2 * h * w + 2


def fill_source_map(screen, triangles, order, attr, box, origin, buf: np.ndarray) -> np.ndarray:
    """:func:`source_map` into ``buf``, a buffer of :func:`map_floats` float32 already :data:`OUTSIDE`.

    Returns the (h, w, 2) map, a view of ``buf``; the spill pixel after it takes the stores of
    the span heads that fall past a span's end (:func:`_span`).
    """
    x0, y0, x1, y1 = box
    h, w = max(y1 - y0, 0), max(x1 - x0, 0)
    if buf.dtype != np.float32 or buf.shape != (map_floats(h, w),) or not buf.flags.c_contiguous:
        raise ValueError(f"fill_source_map needs a C-contiguous float32 buffer of {map_floats(h, w)} floats")
    if h and w and len(order):
        args = (np.ascontiguousarray(screen, np.float64), _indices(triangles), _indices(order),
                np.ascontiguousarray(attr, np.float64), x0, y0, h, w,
                float(origin[0]) + 0.5, float(origin[1]) + 0.5, buf)
        in_c = C_KERNEL and min(x0, y0) >= -C_BOX_LIMIT and max(x1, y1) <= C_BOX_LIMIT
        # the C kernel declines (False) screen coordinates that are not finite or 2**52 and more
        if not (in_c and _mapfill.fill(*args)):
            _source_map(*args)
    return buf[:2 * h * w].reshape(h, w, 2)


def _indices(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a)
    return np.ascontiguousarray(a, a.dtype if a.dtype in (np.int32, np.int64) else np.int64)


_scratch = threading.local()
#: the largest map buffer a thread keeps for reuse (in floats: 32 MB, a 4-megapixel frame's map
#: and its spill pixel)
KEEP_FLOATS = 2 ** 23 + 2


def scratch_map(h: int, w: int) -> np.ndarray:
    """A buffer for an (h, w) source map (:func:`map_floats`) filled with :data:`OUTSIDE`, in
    memory this thread reuses.

    A frame's map is dropped as soon as it is sampled; reusing its memory spares the page
    faults of a fresh allocation.  Valid until the thread's next call.
    """
    n = map_floats(h, w)
    buf = getattr(_scratch, "buf", None)
    if buf is None or buf.size < n:
        buf = np.empty(n, np.float32)
        if n <= KEEP_FLOATS:
            _scratch.buf = buf
    out = buf[:n]
    out.fill(OUTSIDE)
    return out


#: OpenCV addresses pixels with 16-bit integers: larger images take the numba sampler
CV_LIMIT = 32000


def sample_map(src: np.ndarray, where: np.ndarray) -> np.ndarray:
    """Bilinear samples of premultiplied ``src`` at the array coordinates ``where`` (h, w, 2).

    Taps outside ``src`` count as transparent.  Returns float32 (h, w, C).

    The kernel computes what OpenCV's ``remap`` (bilinear, constant border 0) computes: from
    OpenCV 5 it interpolates float images with the exact fractional offsets (OpenCV 4 rounded
    them to 1/32 pixel), each channel as ``top = p00 + fx (p01 - p00)``, likewise ``bottom``,
    then ``top + fy (bottom - top)``, each step a fused multiply-add.  Where the C extension
    runs (:data:`C_SAMPLER`) and ``src`` has 4 channels, ``_mapfill.sample`` computes it, bitwise
    OpenCV's where the map is finite (tests/test_sampler.py), and faster than OpenCV on one
    thread (the taps of two pixels per AVX2 vector).  A coordinate that is not finite samples 0
    there, transparent; OpenCV gives 0 or nan, depending on the pixels around it (a map of
    :func:`source_map` holds finite rest positions or :data:`OUTSIDE`, unless a nearly
    degenerate triangle's positions overflow float32).

    The C sampler runs on the calling thread, where OpenCV spreads a remap over its threads
    (``cv2.setNumThreads``, all cores by default): on a big frame and a machine with idle
    cores OpenCV's remap can be the faster one.  Measured on the 2-core benchmark machine, a
    4.3-megapixel frame (``drag-4mp``'s): cv2.remap 19.0 ms on its 2 default threads, 18.5 ms
    on 1, the C sampler 17.1 ms; a fresh frame that size is bound by memory (about 8 ms of it is
    the first touch of the new output's pages), which more threads barely share.  Other channel
    counts take OpenCV (up to :data:`CV_LIMIT` pixels a side), images larger still the numba
    sampler.
    """
    h, w = where.shape[:2]
    src = np.ascontiguousarray(src, np.float32)
    if not (h and w and src.shape[0] and src.shape[1]):
        return np.zeros((h, w, src.shape[2]), np.float32)
    if C_SAMPLER and src.shape[2] == 4:
        out = np.empty((h, w, 4), np.float32)
        # False: an image past the kernel's limits (2**24 a side, 2**31 floats)
        if _mapfill.sample(src, np.ascontiguousarray(where, np.float32), out):
            return out
    if max(h, w, src.shape[0], src.shape[1]) > CV_LIMIT:
        from .raster import sample_bilinear
        hit = where[..., 0] != OUTSIDE
        return sample_bilinear(src, (0, 0), where.astype(np.float64) + 0.5, hit)
    import cv2
    out = cv2.remap(src, np.ascontiguousarray(where, np.float32), None, cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return out.reshape(h, w, src.shape[2])
