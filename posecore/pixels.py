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
    if values.ndim == 3 and values.dtype in (np.uint8, np.uint16) and values.shape[2] in (3, 4) \
            and fmt.channels == values.shape[2] and fmt.alpha == (values.shape[2] == 4):
        # the common case, compiled: one pass, the same float32 operations as below
        out = np.empty(values.shape[:2] + (4,), np.float32)
        _integers_to_working(values, _fractions(values.dtype), fmt.alpha, out)
        return out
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
    pixels (a vacated area left unfilled) become black.  A :class:`CanvasView` over a
    file's own pixels in ``fmt`` gives them back without converting what was not touched.
    """
    if isinstance(pixels, CanvasView):
        values = pixels.stored(fmt)
        if values is not None:
            return values
        pixels = np.asarray(pixels, np.float32)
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


def over_into(top: np.ndarray, bottom: np.ndarray) -> None:
    """``bottom[...] = over(top, bottom)``, in place (the same float32 values)."""
    if _compilable(top, bottom):
        _over_into(top, bottom)
    else:
        bottom[...] = over(top, bottom)


def disjoint_over_into(top: np.ndarray, bottom: np.ndarray) -> None:
    """``bottom[...] = disjoint_over(top, bottom)``, in place (the same float32 values)."""
    if _compilable(top, bottom):
        _disjoint_over_into(top, bottom)
    else:
        bottom[...] = disjoint_over(top, bottom)


def _compilable(top, bottom) -> bool:
    return all(isinstance(a, np.ndarray) and a.dtype == np.float32 and a.ndim == 3 and a.shape[2] == 4
               for a in (top, bottom)) and top.shape == bottom.shape


def exceeds_alpha(pixels: np.ndarray, tolerance: float) -> bool:
    """Whether some colour channel of premultiplied RGBA ``pixels`` exceeds its pixel's alpha by
    more than ``tolerance`` (float colour above 1: high dynamic range)."""
    pixels = np.asarray(pixels)
    if pixels.dtype != np.float32 or pixels.ndim != 3 or pixels.shape[2] != 4:
        return bool((pixels[..., :3] > pixels[..., 3:4] + tolerance).any())
    return bool(_exceeds_alpha(pixels, np.float32(tolerance)))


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


@_compiled
def _over_into(top, bottom):  # pragma: no cover - compiled
    """:func:`over_into`, pixel by pixel in float32 as numpy does it."""
    one = np.float32(1.0)
    for y in range(top.shape[0]):
        for x in range(top.shape[1]):
            k = one - top[y, x, 3]
            for c in range(4):
                bottom[y, x, c] = top[y, x, c] + bottom[y, x, c] * k


@_compiled
def _disjoint_over_into(top, bottom):  # pragma: no cover - compiled
    """:func:`disjoint_over_into`, pixel by pixel in float32 as numpy does it."""
    zero, one = np.float32(0.0), np.float32(1.0)
    for y in range(top.shape[0]):
        for x in range(top.shape[1]):
            a, b = top[y, x, 3], bottom[y, x, 3]
            k = one
            if a + b > one:
                k = (one - a) / (b if b > zero else one)
            k = min(max(k, zero), one)
            for c in range(4):
                bottom[y, x, c] = top[y, x, c] + bottom[y, x, c] * k


@_compiled
def _exceeds_alpha(pixels, tolerance):  # pragma: no cover - compiled
    """:func:`exceeds_alpha` in float32 as numpy does it, stopping at the first such pixel."""
    h, w = pixels.shape[0], pixels.shape[1]
    for y in range(h):
        for x in range(w):
            limit = pixels[y, x, 3] + tolerance
            if pixels[y, x, 0] > limit or pixels[y, x, 1] > limit or pixels[y, x, 2] > limit:
                return True
    return False


_FRACTIONS: dict = {}


def _fractions(dtype) -> np.ndarray:
    """float32 ``i / scale`` for every value ``i`` of an integer type (what numpy's division gives)."""
    key = np.dtype(dtype)
    if key not in _FRACTIONS:
        _FRACTIONS[key] = np.arange(np.iinfo(key).max + 1).astype(np.float32) / np.float32(np.iinfo(key).max)
    return _FRACTIONS[key]


@_compiled
def _integers_to_working(values, fractions, alpha, out):  # pragma: no cover - compiled
    """:func:`to_working` for 3-4 integer channels, pixel by pixel in float32 as numpy does it
    (``fractions[i]`` is ``i / scale``; those lie in [0, 1]: the alpha needs no clipping)."""
    one = np.float32(1.0)
    h, w = values.shape[0], values.shape[1]
    for y in range(h):
        for x in range(w):
            a = fractions[values[y, x, 3]] if alpha else one
            for c in range(3):
                out[y, x, c] = fractions[values[y, x, c]] * a
            out[y, x, 3] = a


# --------------------------------------------------------------------------- canvases read by windows

#: rows converted at a time when a whole canvas view must become an array
STRIP = 256


class CanvasView:
    """A canvas-sized image that converts to working pixels only where it is read.

    Subclasses say what a window holds (:meth:`window`); everything else is derived.  Slicing
    ``view[y0:y1, x0:x1]`` converts that window alone; ``np.asarray(view)`` (and any other use
    as an array) converts the whole canvas, strip by strip, into one float32 array.
    """

    dtype = np.dtype(np.float32)
    ndim = 3

    def __init__(self, height: int, width: int):
        self.shape = (int(height), int(width), 4)

    def window(self, y0: int, y1: int, x0: int, x1: int) -> np.ndarray:
        """Working pixels (premultiplied float32 RGBA) of rows ``y0:y1``, columns ``x0:x1``: a new
        array, the caller's to change."""
        raise NotImplementedError

    def stored(self, fmt: PixelFormat) -> np.ndarray | None:
        """The stored pixels in ``fmt`` without converting untouched pixels (a new array), or None
        when this view cannot give them (then convert :func:`numpy.asarray` of it)."""
        return self.stored_rows(fmt, 0, self.shape[0], fresh=True)

    def stored_rows(self, fmt: PixelFormat, y0: int, y1: int, fresh: bool = False) -> np.ndarray | None:
        """:meth:`stored` of rows ``y0:y1``; unless ``fresh``, possibly a view of what this view
        holds (read it, do not change it)."""
        return None

    def __len__(self):
        return self.shape[0]

    def __array__(self, dtype=None, copy=None):
        h, w = self.shape[:2]
        out = np.empty((h, w, 4), np.float32)
        for y in range(0, h, STRIP):
            out[y:y + STRIP] = self.window(y, min(y + STRIP, h), 0, w)
        return out if dtype is None else out.astype(dtype)

    def __getitem__(self, key):
        key = key if isinstance(key, tuple) else (key,)
        h, w = self.shape[:2]
        if len(key) == 2 and key[0] is Ellipsis:  # a channel (or a few) of the whole canvas, by strips
            parts = [self.window(y, min(y + STRIP, h), 0, w)[..., key[1]] for y in range(0, h, STRIP)]
            return np.concatenate(parts, axis=0)
        rows = key[0] if key else slice(None)
        cols = key[1] if len(key) > 1 else slice(None)
        if _plain(rows) and _plain(cols):  # a window: only it is converted
            y0, y1, _ = rows.indices(h)
            x0, x1, _ = cols.indices(w)
            win = self.window(y0, max(y1, y0), x0, max(x1, x0))
            return win[(slice(None), slice(None)) + key[2:]] if len(key) > 2 else win
        return np.asarray(self)[key]

    def __getattr__(self, name):  # an array's methods (copy, astype, sum, ...) on the whole canvas
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(np.asarray(self), name)


def _as_array_op(name):
    def op(self, *other):
        return getattr(np.asarray(self), name)(*other)
    op.__name__ = name
    return op


for _name in ("add", "sub", "mul", "truediv", "pow", "lt", "le", "gt", "ge", "and", "or"):
    for _dunder in (f"__{_name}__", f"__r{_name}__"):
        setattr(CanvasView, _dunder, _as_array_op(_dunder))
for _dunder in ("__neg__", "__abs__", "__invert__"):
    setattr(CanvasView, _dunder, _as_array_op(_dunder))


def _plain(key) -> bool:
    return isinstance(key, slice) and key.step in (None, 1)


def window_of(pixels, y0: int, y1: int, x0: int, x1: int) -> np.ndarray:
    """Working pixels of a window of a canvas view or of a canvas-sized array."""
    if isinstance(pixels, CanvasView):
        return pixels.window(y0, y1, x0, x1)
    return np.asarray(pixels[y0:y1, x0:x1], np.float32)


class StoredCanvas(CanvasView):
    """A canvas kept as the file stored it (``values`` in ``fmt``: straight alpha, own depth)."""

    def __init__(self, values: np.ndarray, fmt: PixelFormat):
        super().__init__(*values.shape[:2])
        self.values = values
        self.fmt = fmt

    def window(self, y0, y1, x0, x1):
        return to_working(self.values[y0:y1, x0:x1], self.fmt)

    def stored_rows(self, fmt, y0, y1, fresh=False):
        if fmt != self.fmt:
            return None
        rows = self.values[y0:y1]
        clear = rows[..., -1] == 0 if fmt.alpha and fmt.channels > 1 else None
        if clear is not None and clear.any():
            rows = rows.copy()
            rows[..., :-1][clear] = 0  # no colour under a stored alpha of 0 (as from_working)
        elif fresh:
            rows = rows.copy()
        return rows


class TakenCanvas(CanvasView):
    """``base`` with a selection taken off: ``base * (1 - coverage)``."""

    def __init__(self, base, coverage: np.ndarray):
        super().__init__(*coverage.shape[:2])
        self.base, self.coverage = base, coverage

    def window(self, y0, y1, x0, x1):
        cov = self.coverage[y0:y1, x0:x1, None]
        return (window_of(self.base, y0, y1, x0, x1) * (1.0 - cov)).astype(np.float32, copy=False)


class PastedCanvas(CanvasView):
    """``base`` with working ``pixels`` pasted at ``(x, y)`` (the posed window).

    ``pixels`` may be a function that computes them: it is called when they are first read."""

    def __init__(self, base, pixels, x: int, y: int):
        super().__init__(*base.shape[:2])
        self.base, self._pixels, self.x, self.y = base, pixels, int(x), int(y)

    @property
    def pixels(self) -> np.ndarray:
        if callable(self._pixels):
            self._pixels = self._pixels()
        return self._pixels

    def window(self, y0, y1, x0, x1):
        out = np.array(window_of(self.base, y0, y1, x0, x1), np.float32, copy=True)
        ph, pw = self.pixels.shape[:2]
        a0, b0 = max(y0, self.y), max(x0, self.x)
        a1, b1 = min(y1, self.y + ph), min(x1, self.x + pw)
        if a1 > a0 and b1 > b0:
            out[a0 - y0:a1 - y0, b0 - x0:b1 - x0] = self.pixels[a0 - self.y:a1 - self.y, b0 - self.x:b1 - self.x]
        return out

    def stored_rows(self, fmt, y0, y1, fresh=False):
        if not isinstance(self.base, CanvasView):
            return None
        ph, pw = self.pixels.shape[:2]
        a0, a1 = max(y0, self.y), min(y1, self.y + ph)
        rows = self.base.stored_rows(fmt, y0, y1, fresh=fresh or a1 > a0)
        if rows is not None and a1 > a0:
            target = rows[a0 - y0:a1 - y0, self.x:self.x + pw]
            target[...] = from_working(self.pixels[a0 - self.y:a1 - self.y], fmt).reshape(target.shape)
        return rows


def stored_strips(pixels, fmt: PixelFormat, strip: int = STRIP):
    """``(y0, y1, values)``: the stored pixels in ``fmt`` of working ``pixels`` (an array or a
    :class:`CanvasView`), ``strip`` rows at a time, top to bottom (:func:`from_working` of each:
    the same values); a view's untouched rows are its stored ones, possibly not copied (read them,
    do not change them)."""
    h, w = pixels.shape[:2]
    for y0 in range(0, h, strip):
        y1 = min(y0 + strip, h)
        rows = pixels.stored_rows(fmt, y0, y1) if isinstance(pixels, CanvasView) else None
        yield y0, y1, from_working(window_of(pixels, y0, y1, 0, w), fmt) if rows is None else rows

