"""Windows: rectangles of a layer, the pixels that travel in them, and rigs moved between them.

The service never holds a whole canvas.  A layer is known through a *window* (a rectangle of
it, ``(x, y, w, h)`` in the layer's pixels); a rig is kept in layer coordinates, with its
selection's coverage cropped to its own box, and is moved into whatever window an operation
runs on (:func:`rig_in`).
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..data import Patch, PixelFormat, Rig, Selection
from ..errors import PosecoreError
from ..pixels import from_working, to_working

DTYPES = {"uint8": np.uint8, "uint16": np.uint16, "half": np.float16, "float": np.float32}
ORDERS = {"RGBA": [0, 1, 2, 3], "BGRA": [2, 1, 0, 3]}
SCALES = {"uint8": 255.0, "uint16": 65535.0}


# ------------------------------------------------------------------ rectangles

def union(*rects):
    rects = [r for r in rects if r is not None and r[2] > 0 and r[3] > 0]
    if not rects:
        return None
    x0 = min(r[0] for r in rects)
    y0 = min(r[1] for r in rects)
    x1 = max(r[0] + r[2] for r in rects)
    y1 = max(r[1] + r[3] for r in rects)
    return (x0, y0, x1 - x0, y1 - y0)


def clip(rect, size):
    """``rect`` inside ``(0, 0) .. size (W, H)``, or None when nothing is left."""
    if rect is None:
        return None
    x0, y0 = max(rect[0], 0), max(rect[1], 0)
    x1, y1 = min(rect[0] + rect[2], size[0]), min(rect[1] + rect[3], size[1])
    return (x0, y0, x1 - x0, y1 - y0) if x1 > x0 and y1 > y0 else None


def grow(rect, margin: int):
    return (rect[0] - margin, rect[1] - margin, rect[2] + 2 * margin, rect[3] + 2 * margin)


def contains(outer, inner) -> bool:
    return (inner is None or outer is not None and outer[0] <= inner[0] and outer[1] <= inner[1]
            and inner[0] + inner[2] <= outer[0] + outer[2] and inner[1] + inner[3] <= outer[1] + outer[3])


def crop(pixels: np.ndarray, origin, rect) -> np.ndarray:
    """The part of ``pixels`` (placed at ``origin``) over ``rect`` (which it must contain)."""
    x, y = rect[0] - origin[0], rect[1] - origin[1]
    return pixels[y:y + rect[3], x:x + rect[2]]


def place(values: np.ndarray, origin, rect) -> np.ndarray:
    """``values`` (placed at ``origin``) on a zero array covering ``rect``."""
    out = np.zeros((rect[3], rect[2]) + values.shape[2:], values.dtype)
    src = clip((origin[0] - rect[0], origin[1] - rect[1], values.shape[1], values.shape[0]),
               (rect[2], rect[3]))
    if src is not None:
        sx, sy = src[0] - (origin[0] - rect[0]), src[1] - (origin[1] - rect[1])
        out[src[1]:src[1] + src[3], src[0]:src[0] + src[2]] = values[sy:sy + src[3], sx:sx + src[2]]
    return out


def points_box(points: np.ndarray, pad: int = 1):
    """The integer box around ``points`` (x, y), grown by ``pad``."""
    x0 = int(math.floor(points[:, 0].min())) - pad
    y0 = int(math.floor(points[:, 1].min())) - pad
    x1 = int(math.ceil(points[:, 0].max())) + pad
    y1 = int(math.ceil(points[:, 1].max())) + pad
    return (x0, y0, x1 - x0, y1 - y0)


# ------------------------------------------------------------------ pixels

def check_format(fmt) -> dict:
    if not isinstance(fmt, dict) or fmt.get("dtype") not in DTYPES or fmt.get("order") not in ORDERS:
        raise PosecoreError(f"unknown pixel format {fmt!r} (dtype one of {', '.join(DTYPES)}; "
                            f"order RGBA or BGRA)")
    return {"dtype": fmt["dtype"], "order": fmt["order"]}


def pixel_format(fmt) -> PixelFormat:
    return PixelFormat(fmt["dtype"], 4, True)


def decode(buf, rect, fmt) -> np.ndarray:
    """Stored straight-alpha pixels of ``rect`` -> working pixels (premultiplied float32 RGBA)."""
    w, h = rect[2], rect[3]
    dtype = DTYPES[fmt["dtype"]]
    need = w * h * 4 * np.dtype(dtype).itemsize
    if len(buf) < need:
        raise PosecoreError(f"{w}x{h} pixels need {need} bytes, got {len(buf)}")
    stored = np.frombuffer(buf, dtype, count=w * h * 4).reshape(h, w, 4)[..., ORDERS[fmt["order"]]]
    return to_working(stored, pixel_format(fmt))


def encode(pixels: np.ndarray, fmt) -> np.ndarray:
    """Working pixels -> stored straight-alpha pixels in ``fmt``'s type and channel order.

    The same values as :func:`posecore.pixels.from_working`; integer types take a path with
    fewer temporaries (the live preview encodes every frame).
    """
    pixels = np.asarray(pixels, np.float32)
    if fmt["dtype"] not in SCALES:
        stored = from_working(pixels, pixel_format(fmt))
    else:
        alpha = pixels[..., 3:4]
        work = np.zeros(pixels.shape, np.float32)
        np.divide(pixels[..., :3], alpha, out=work[..., :3], where=alpha > 0)
        work[..., 3:4] = alpha
        np.clip(work, 0.0, 1.0, out=work)
        work *= np.float32(SCALES[fmt["dtype"]])
        np.rint(work, out=work)
        stored = work.astype(DTYPES[fmt["dtype"]])
        stored[..., :3][stored[..., 3] == 0] = 0  # no colour under a stored alpha of 0
    return np.ascontiguousarray(stored[..., ORDERS[fmt["order"]]])


# ------------------------------------------------------------------ rigs

def shifted(rig: Rig, dx: int, dy: int, selection: Selection, seam: np.ndarray | None = None) -> Rig:
    """``rig`` moved by (dx, dy), with ``selection`` and its root ``seam`` (already placed for the
    new frame)."""
    d = np.array([dx, dy], np.float64)
    return replace(rig, bones=rig.bones + d, selection=selection, seam=seam,
                   part=Patch(rig.part.pixels, rig.part.x + dx, rig.part.y + dy),
                   cage=replace(rig.cage, vertices=rig.cage.vertices + d),
                   weights=replace(rig.weights, points=rig.weights.points + d))


def placed_seam(rig: Rig, box, window) -> np.ndarray | None:
    """The root seam of a rig kept in its own ``box`` (:attr:`~posecore.data.Rig.seam`), placed
    on ``window``; None when it has none."""
    return None if rig.seam is None else place(rig.seam, box[:2], window)


def coverage_box(coverage: np.ndarray):
    """``(x, y, w, h)`` of the non-zero coverage, or None."""
    box = Selection(coverage).bbox()
    return None if box is None else (box[0], box[1], box[2] - box[0], box[3] - box[1])
