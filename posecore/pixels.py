"""Conversions between stored pixels and posecore's working pixels.

Stored pixels are what a file holds: ``uint8``, ``uint16``, ``float16`` or
``float32`` arrays of 1-4 channels with **straight** (unassociated) alpha.
Working pixels are ``float32`` ``(H, W, 4)`` RGBA in [0, 1] with
**premultiplied** alpha — the form in which resampling and compositing are
correct.
"""
from __future__ import annotations

import numpy as np

from .data import PixelFormat

DTYPES = {"uint8": np.uint8, "uint16": np.uint16, "half": np.float16, "float": np.float32}
SCALE = {"uint8": 255.0, "uint16": 65535.0, "half": 1.0, "float": 1.0}


def format_of(values: np.ndarray, alpha: bool | None = None) -> PixelFormat:
    """The :class:`PixelFormat` of a stored array (alpha assumed for 2 and 4 channels)."""
    names = {np.dtype(v): k for k, v in DTYPES.items()}
    dtype = names.get(values.dtype)
    if dtype is None:
        raise ValueError(f"unsupported pixel type {values.dtype}")
    channels = 1 if values.ndim == 2 else values.shape[2]
    if alpha is None:
        alpha = channels in (2, 4)
    return PixelFormat(dtype, channels, alpha)


def to_straight_float(values: np.ndarray, fmt: PixelFormat) -> np.ndarray:
    """Stored pixels -> straight float32 (H, W, C) in [0, 1] (floats are not clipped)."""
    if values.ndim == 2:
        values = values[..., None]
    return values.astype(np.float32) / np.float32(SCALE[fmt.dtype])


def to_working(values: np.ndarray, fmt: PixelFormat) -> np.ndarray:
    """Stored (straight) pixels -> working premultiplied float32 RGBA."""
    v = to_straight_float(values, fmt)
    c = v.shape[2]
    h, w = v.shape[:2]
    out = np.empty((h, w, 4), np.float32)
    if c in (1, 2):
        out[..., :3] = v[..., :1]
    else:
        out[..., :3] = v[..., :3]
    if fmt.alpha:
        out[..., 3] = v[..., -1]
    else:
        out[..., 3] = 1.0
    np.clip(out[..., 3], 0.0, 1.0, out=out[..., 3])
    out[..., :3] *= out[..., 3:4]
    return out


def unpremultiply(pixels: np.ndarray) -> np.ndarray:
    """Premultiplied RGBA -> straight RGBA (colour 0 where alpha is 0)."""
    alpha = pixels[..., 3:4]
    safe = np.where(alpha > 0, alpha, 1.0)
    rgb = np.where(alpha > 0, pixels[..., :3] / safe, 0.0)
    return np.concatenate([rgb, alpha], axis=-1).astype(np.float32)


def from_working(pixels: np.ndarray, fmt: PixelFormat) -> np.ndarray:
    """Working premultiplied RGBA -> stored pixels in ``fmt`` (straight alpha, same depth).

    Images without an alpha channel get the straight colour; fully transparent
    pixels (a vacated area left unfilled) become black.
    """
    if fmt.dtype in ("uint8", "uint16") and fmt.channels in (3, 4) and pixels.dtype == np.float32 \
            and pixels.ndim == 3 and pixels.shape[2] == 4:  # the common case, compiled (same values)
        out = np.empty(pixels.shape[:2] + (fmt.channels,), DTYPES[fmt.dtype])
        _to_stored_integers(np.ascontiguousarray(pixels), np.float32(SCALE[fmt.dtype]), fmt.alpha, out)
        return out
    straight = unpremultiply(pixels)
    if fmt.channels in (1, 2):
        colour = straight[..., :3].mean(axis=2, keepdims=True)
    else:
        colour = straight[..., :3]
    parts = [colour]
    if fmt.alpha:
        parts.append(straight[..., 3:4])
    v = np.concatenate(parts, axis=2)
    if fmt.dtype in ("uint8", "uint16"):
        scale = SCALE[fmt.dtype]
        v = np.rint(np.clip(v, 0.0, 1.0) * scale).astype(DTYPES[fmt.dtype])
    else:
        v = v.astype(DTYPES[fmt.dtype])
    if fmt.alpha:
        v[..., :-1][v[..., -1] == 0] = 0  # no colour under a stored alpha of 0
    return v


def over(top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
    """Porter-Duff src-over of premultiplied layers."""
    return top + bottom * (1.0 - top[..., 3:4])


def disjoint_over(top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
    """Disjoint-over of premultiplied layers (Porter-Duff/Blinn, as in compositors).

    Treats the two coverages as disjoint where they fit in one pixel (``a + b <= 1``:
    plain sum) and as ``over`` otherwise.  A part cut from a layer with a soft
    selection and put back unmoved therefore restores the layer exactly, while a
    moved part covers what it lands on as ``over`` would.
    """
    a = top[..., 3:4]
    b = bottom[..., 3:4]
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(a + b > 1.0, (1.0 - a) / np.where(b > 0, b, 1.0), 1.0)
    return (top + bottom * np.clip(k, 0.0, 1.0)).astype(np.float32)


def _compiled(fn):
    from numba import njit
    return njit(cache=True, nogil=True)(fn)


@_compiled
def _to_stored_integers(pixels, scale, alpha, out):  # pragma: no cover - compiled
    """:func:`from_working` for 3-4 integer channels, pixel by pixel in float32 as numpy does it."""
    zero, one = np.float32(0.0), np.float32(1.0)
    h, w = pixels.shape[0], pixels.shape[1]
    for y in range(h):
        for x in range(w):
            a = pixels[y, x, 3]
            for c in range(3):
                v = pixels[y, x, c] / a if a > zero else zero
                v = min(max(v, zero), one)
                out[y, x, c] = np.rint(v * scale)
            if alpha:
                q = np.rint(min(max(a, zero), one) * scale)
                out[y, x, 3] = q
                if q == zero:
                    out[y, x, 0] = 0
                    out[y, x, 1] = 0
                    out[y, x, 2] = 0
