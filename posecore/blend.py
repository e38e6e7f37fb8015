"""Compositing and blending of premultiplied layers (W3C Compositing and Blending Level 1).

One function, :func:`composite_op`, puts a source layer on a backdrop with a named
operation.  Names are OpenRaster's (``svg:multiply``, ``svg:src-over``, ...); the
PSD plugin maps Photoshop's blend modes onto the same names, so a PSD and an ORA
holding the same stack composite the same way.

* **Blend modes** (separable: ``svg:multiply``, ``svg:screen``, ``svg:overlay``,
  ``svg:darken``, ``svg:lighten``, ``svg:color-dodge``, ``svg:color-burn``,
  ``svg:hard-light``, ``svg:soft-light``, ``svg:difference``, ``svg:exclusion``,
  ``svg:plus`` (addition / linear dodge), and Photoshop's linear burn, vivid,
  linear and pin light, hard mix, subtract, divide; non-separable: ``svg:hue``,
  ``svg:saturation``, ``svg:color``, ``svg:luminosity``, darker and lighter
  colour) mix the straight colours ``Cb``, ``Cs`` with ``B(Cb, Cs)`` and are
  composited source-over, on premultiplied pixels::

      co = cs * (1 - ab) + cb * (1 - as) + as * ab * B(Cb, Cs)
      ao = as + ab * (1 - as)

* **Porter-Duff operators** (``svg:src-over``, ``svg:src-atop``, ``svg:dst-out``,
  ...) are ``co = cs * Fa + cb * Fb``, ``ao = as * Fa + ab * Fb``.

``svg:plus`` is blended (``B = min(1, Cb + Cs)``, as Photoshop's linear dodge and
the applications that write ``svg:plus`` for their addition mode do) rather than
the unbounded Porter-Duff sum.  Values are not clipped beyond what a formula needs
(e.g. color-dodge's ``min(1, ...)``), so float (HDR) layers keep their range under
``src-over`` and the other linear operators.  An unknown name composites as
``svg:src-over``.
"""
from __future__ import annotations

import numpy as np

SRC_OVER = "svg:src-over"


# --------------------------------------------------------------------------- separable blends

def _multiply(b, s):
    return b * s


def _screen(b, s):
    return b + s - b * s


def _hard_light(b, s):
    return np.where(s <= 0.5, b * 2 * s, _screen(b, 2 * s - 1))


def _overlay(b, s):
    return _hard_light(s, b)


def _darken(b, s):
    return np.minimum(b, s)


def _lighten(b, s):
    return np.maximum(b, s)


def _color_dodge(b, s):
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.minimum(1.0, b / np.where(s < 1, 1 - s, 1))
    return np.where(b <= 0, 0.0, np.where(s >= 1, 1.0, q))


def _color_burn(b, s):
    with np.errstate(divide="ignore", invalid="ignore"):
        q = 1 - np.minimum(1.0, (1 - b) / np.where(s > 0, s, 1))
    return np.where(b >= 1, 1.0, np.where(s <= 0, 0.0, q))


def _soft_light(b, s):
    d = np.where(b <= 0.25, ((16 * b - 12) * b + 4) * b, np.sqrt(np.maximum(b, 0)))
    return np.where(s <= 0.5, b - (1 - 2 * s) * b * (1 - b), b + (2 * s - 1) * (d - b))


def _difference(b, s):
    return np.abs(b - s)


def _exclusion(b, s):
    return b + s - 2 * b * s


def _plus(b, s):
    return np.minimum(1.0, b + s)


def _linear_burn(b, s):
    return np.maximum(0.0, b + s - 1)


def _subtract(b, s):
    return np.maximum(0.0, b - s)


def _divide(b, s):
    with np.errstate(divide="ignore", invalid="ignore"):
        q = np.minimum(1.0, b / np.where(s > 0, s, 1))
    return np.where(s <= 0, np.where(b > 0, 1.0, 0.0), q)


def _vivid_light(b, s):
    return np.where(s <= 0.5, _color_burn(b, 2 * s), _color_dodge(b, 2 * s - 1))


def _linear_light(b, s):
    return np.clip(b + 2 * s - 1, 0.0, 1.0)


def _pin_light(b, s):
    return np.where(s <= 0.5, np.minimum(b, 2 * s), np.maximum(b, 2 * s - 1))


def _hard_mix(b, s):
    return np.where(b + s >= 1, 1.0, 0.0)


# --------------------------------------------------------------------------- non-separable blends

def lum(c):
    return c[..., 0:1] * 0.3 + c[..., 1:2] * 0.59 + c[..., 2:3] * 0.11


def _clip_color(c):
    lo = lum(c)
    n = c.min(axis=-1, keepdims=True)
    x = c.max(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        low = lo + (c - lo) * lo / np.where(lo - n != 0, lo - n, 1)
        high = lo + (c - lo) * (1 - lo) / np.where(x - lo != 0, x - lo, 1)
    c = np.where(n < 0, low, c)
    return np.where(x > 1, high, c)


def _set_lum(c, lo):
    return _clip_color(c + (lo - lum(c)))


def _sat(c):
    return c.max(axis=-1, keepdims=True) - c.min(axis=-1, keepdims=True)


def _set_sat(c, s):
    """W3C SetSat: the max channel becomes ``s``, the min 0, the middle scaled between."""
    cmin = c.min(axis=-1, keepdims=True)
    span = c.max(axis=-1, keepdims=True) - cmin
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(span > 0, (c - cmin) * s / np.where(span > 0, span, 1), 0.0)


def _hue(b, s):
    return _set_lum(_set_sat(s, _sat(b)), lum(b))


def _saturation(b, s):
    return _set_lum(_set_sat(b, _sat(s)), lum(b))


def _color(b, s):
    return _set_lum(s, lum(b))


def _luminosity(b, s):
    return _set_lum(b, lum(s))


def _darker_color(b, s):
    return np.where(lum(s) < lum(b), s, b)


def _lighter_color(b, s):
    return np.where(lum(s) > lum(b), s, b)


BLENDS = {
    "svg:multiply": _multiply, "svg:screen": _screen, "svg:overlay": _overlay,
    "svg:darken": _darken, "svg:lighten": _lighten, "svg:color-dodge": _color_dodge,
    "svg:color-burn": _color_burn, "svg:hard-light": _hard_light, "svg:soft-light": _soft_light,
    "svg:difference": _difference, "svg:exclusion": _exclusion, "svg:plus": _plus,
    "svg:hue": _hue, "svg:saturation": _saturation, "svg:color": _color,
    "svg:luminosity": _luminosity,
    # Photoshop's modes that OpenRaster has no svg: name for (Krita writes these names)
    "krita:linear_burn": _linear_burn, "krita:subtract": _subtract, "krita:divide": _divide,
    "krita:vivid_light": _vivid_light, "krita:linear light": _linear_light,
    "krita:pin_light": _pin_light, "krita:hard_mix": _hard_mix,
    "krita:darker color": _darker_color, "krita:lighter color": _lighter_color,
}

#: Porter-Duff operators: name -> (Fa, Fb) as functions of (as, ab)
PORTER_DUFF = {
    "svg:src-over": (lambda a, b: 1.0, lambda a, b: 1 - a),
    "svg:dst-over": (lambda a, b: 1 - b, lambda a, b: 1.0),
    "svg:src-in": (lambda a, b: b, lambda a, b: 0.0),
    "svg:dst-in": (lambda a, b: 0.0, lambda a, b: a),
    "svg:src-out": (lambda a, b: 1 - b, lambda a, b: 0.0),
    "svg:dst-out": (lambda a, b: 0.0, lambda a, b: 1 - a),
    "svg:src-atop": (lambda a, b: b, lambda a, b: 1 - a),
    "svg:dst-atop": (lambda a, b: 1 - b, lambda a, b: a),
    "svg:xor": (lambda a, b: 1 - b, lambda a, b: 1 - a),
    "svg:clear": (lambda a, b: 0.0, lambda a, b: 0.0),
    "svg:src": (lambda a, b: 1.0, lambda a, b: 0.0),
    "svg:dst": (lambda a, b: 0.0, lambda a, b: 1.0),
}

KNOWN_OPS = frozenset(BLENDS) | frozenset(PORTER_DUFF)


def straight(pixels: np.ndarray) -> np.ndarray:
    """The straight colour (..., 3) of premultiplied pixels (0 where alpha is 0)."""
    a = pixels[..., 3:4]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(a > 0, pixels[..., :3] / np.where(a > 0, a, 1), 0.0)


def composite_op(src: np.ndarray, dst: np.ndarray, op: str = SRC_OVER) -> np.ndarray:
    """``src`` composited on ``dst`` with operation ``op`` (premultiplied (..., 4) arrays)."""
    blend = BLENDS.get(op)
    a_s, a_b = src[..., 3:4], dst[..., 3:4]
    if blend is None:
        fa, fb = PORTER_DUFF.get(op, PORTER_DUFF[SRC_OVER])
        return (src * fa(a_s, a_b) + dst * fb(a_s, a_b)).astype(np.float32)
    mixed = blend(straight(dst), straight(src))
    out = np.empty(np.broadcast_shapes(src.shape, dst.shape), np.float32)
    out[..., :3] = src[..., :3] * (1 - a_b) + dst[..., :3] * (1 - a_s) + a_s * a_b * mixed
    out[..., 3:4] = a_s + a_b * (1 - a_s)
    return out
