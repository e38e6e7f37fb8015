"""Blend modes and compositing (posecore.blend, Document.composite): W3C closed forms,
an independent implementation (psd-tools' blend functions), groups, clipping, masks."""
from __future__ import annotations

import numpy as np
import pytest

from posecore.blend import BLENDS, PORTER_DUFF, composite_op, lum
from posecore.document import Document, Group, Layer, Mask

RNG = np.random.default_rng(7)


def px(rgb, a=1.0):
    """One premultiplied pixel (1, 1, 4) from a straight colour."""
    return np.array([[[*(np.asarray(rgb, np.float32) * a), a]]], np.float32)


# (op, Cb, Cs, B(Cb, Cs)) straight from the W3C formulas, worked by hand
CLOSED = [
    ("svg:multiply", 0.5, 0.4, 0.2), ("svg:screen", 0.5, 0.4, 0.7), ("svg:overlay", 0.25, 0.5, 0.25),
    ("svg:overlay", 0.75, 0.5, 0.75), ("svg:overlay", 0.8, 0.1, 1 - 2 * (1 - 0.8) * (1 - 0.1)),
    ("svg:darken", 0.3, 0.6, 0.3), ("svg:lighten", 0.3, 0.6, 0.6),
    ("svg:color-dodge", 0.2, 0.6, 0.5), ("svg:color-dodge", 0.8, 0.5, 1.0), ("svg:color-dodge", 0.0, 1.0, 0.0),
    ("svg:color-burn", 0.8, 0.5, 0.6), ("svg:color-burn", 0.2, 0.5, 0.0), ("svg:color-burn", 1.0, 0.0, 1.0),
    ("svg:hard-light", 0.6, 0.25, 0.3), ("svg:hard-light", 0.6, 0.75, 0.8),
    ("svg:soft-light", 0.5, 0.25, 0.5 - 0.5 * 0.5 * 0.5), ("svg:soft-light", 0.64, 0.75, 0.64 + 0.5 * (0.8 - 0.64)),
    ("svg:soft-light", 0.2, 0.75, 0.2 + 0.5 * (((16 * 0.2 - 12) * 0.2 + 4) * 0.2 - 0.2)),
    ("svg:difference", 0.3, 0.8, 0.5), ("svg:exclusion", 0.5, 0.5, 0.5), ("svg:plus", 0.7, 0.6, 1.0),
    ("svg:plus", 0.2, 0.3, 0.5),
]


@pytest.mark.parametrize("op,cb,cs,want", CLOSED, ids=[f"{c[0][4:]}-{c[1]}-{c[2]}" for c in CLOSED])
def test_separable_closed_forms_on_opaque_pixels(op, cb, cs, want):
    out = composite_op(px([cs] * 3), px([cb] * 3), op)
    np.testing.assert_allclose(out[0, 0], [want, want, want, 1.0], atol=1e-6)


def test_partial_alpha_follows_the_w3c_formula():
    a_s, a_b = 0.6, 0.5
    src, dst = px([0.2, 0.4, 0.9], a_s), px([0.8, 0.5, 0.1], a_b)
    out = composite_op(src, dst, "svg:multiply")[0, 0]
    cs, cb = np.array([0.2, 0.4, 0.9]), np.array([0.8, 0.5, 0.1])
    want = cs * a_s * (1 - a_b) + cb * a_b * (1 - a_s) + a_s * a_b * cs * cb
    np.testing.assert_allclose(out, [*want, a_s + a_b - a_s * a_b], atol=1e-6)


@pytest.mark.parametrize("op", sorted(BLENDS))
def test_every_blend_is_the_source_on_nothing_and_nothing_on_the_backdrop(op):
    src = RNG.random((6, 6, 4)).astype(np.float32)
    src[..., :3] *= src[..., 3:4]
    clear = np.zeros_like(src)
    np.testing.assert_allclose(composite_op(src, clear, op), src, atol=1e-6)
    np.testing.assert_allclose(composite_op(clear, src, op), src, atol=1e-6)


PSD_TOOLS = {"svg:multiply": "multiply", "svg:screen": "screen", "svg:overlay": "overlay",
             "svg:darken": "darken", "svg:lighten": "lighten", "svg:color-dodge": "color_dodge",
             "svg:color-burn": "color_burn", "svg:hard-light": "hard_light", "svg:soft-light": "soft_light",
             "svg:difference": "difference", "svg:exclusion": "exclusion", "svg:plus": "linear_dodge",
             "svg:hue": "hue", "svg:saturation": "saturation", "svg:color": "color",
             "svg:luminosity": "luminosity", "krita:linear_burn": "linear_burn",
             "krita:vivid_light": "vivid_light", "krita:linear light": "linear_light",
             "krita:pin_light": "pin_light", "krita:hard_mix": "hard_mix", "krita:subtract": "subtract",
             "krita:divide": "divide", "krita:darker color": "darker_color",
             "krita:lighter color": "lighter_color"}


@pytest.mark.needs_module("psd_tools")
@pytest.mark.parametrize("op", sorted(PSD_TOOLS))
def test_blends_agree_with_psd_tools_on_opaque_pixels(op):
    from psd_tools.composite import blend
    cb = RNG.random((40, 40, 3)).astype(np.float32)
    cs = RNG.random((40, 40, 3)).astype(np.float32)
    cs[:4], cb[4:8] = 0.0, 1.0   # the formulas' edge cases
    theirs = getattr(blend, PSD_TOOLS[op])(cb, cs)
    ones = np.ones((40, 40, 1), np.float32)
    ours = composite_op(np.concatenate([cs, ones], -1), np.concatenate([cb, ones], -1), op)[..., :3]
    np.testing.assert_allclose(ours, np.clip(theirs, 0, 1), atol=2e-5)


def test_non_separable_modes_keep_what_they_promise():
    cb = RNG.random((30, 30, 3)).astype(np.float32)
    cs = RNG.random((30, 30, 3)).astype(np.float32)
    ones = np.ones((30, 30, 1), np.float32)
    run = {op: composite_op(np.concatenate([cs, ones], -1), np.concatenate([cb, ones], -1), op)[..., :3]
           for op in ("svg:luminosity", "svg:color", "svg:hue", "svg:saturation")}
    for out in run.values():
        assert out.min() >= -1e-6 and out.max() <= 1 + 1e-6
    # luminosity: the source's luminance on the backdrop's colour (in gamut: exact)
    inside = (np.abs(run["svg:luminosity"] - np.clip(run["svg:luminosity"], 0, 1)) == 0).all(-1)
    np.testing.assert_allclose(lum(run["svg:luminosity"])[inside], lum(cs)[inside], atol=2e-3)
    np.testing.assert_allclose(lum(run["svg:color"]), lum(cb), atol=2e-3)
    np.testing.assert_allclose(lum(run["svg:hue"]), lum(cb), atol=2e-3)
    grey = np.full_like(cs, 0.5)   # no saturation on a grey source: the backdrop's luminance, grey
    out = composite_op(np.concatenate([grey, ones], -1), np.concatenate([cb, ones], -1), "svg:saturation")
    np.testing.assert_allclose(out[..., 0], out[..., 1], atol=1e-6)


def test_porter_duff_operators():
    src, dst = px([1, 0, 0], 0.5), px([0, 0, 1], 0.8)
    atop = composite_op(src, dst, "svg:src-atop")[0, 0]
    np.testing.assert_allclose(atop, [0.5 * 0.8, 0, 0.8 * 0.5, 0.8], atol=1e-6)
    out = composite_op(src, dst, "svg:dst-out")[0, 0]
    np.testing.assert_allclose(out, [0, 0, 0.8 * 0.5, 0.8 * 0.5], atol=1e-6)
    assert set(PORTER_DUFF) >= {"svg:src-over", "svg:dst-in", "svg:xor", "svg:clear"}


def test_float_values_are_not_clipped_by_src_over():
    hdr = np.full((2, 2, 4), 1.0, np.float32)
    hdr[..., :3] = 4.0
    doc = Document(2, 2, Group(children=(Layer("hdr", hdr, opacity=0.5),)))
    np.testing.assert_allclose(doc.composite()[0, 0], [2, 2, 2, 0.5])


# ----------------------------------------------------------------------------- the document

def canvas(rgb, a=1.0, h=4, w=4):
    return np.tile(px(rgb, a), (h, w, 1))


def test_isolated_group_hides_its_children_modes_from_the_backdrop_pass_through_does_not():
    paper = Layer("paper", canvas([0.8, 0.6, 0.4]))
    ink = Layer("ink", canvas([0.5, 0.5, 0.5]), composite_op="svg:multiply")
    iso = Document(4, 4, Group(children=(Group("g", (ink,)), paper)))
    thru = Document(4, 4, Group(children=(Group("g", (ink,), isolation="auto"), paper)))
    np.testing.assert_allclose(iso.composite()[0, 0], [0.5, 0.5, 0.5, 1], atol=1e-6)   # multiply on nothing
    np.testing.assert_allclose(thru.composite()[0, 0], [0.4, 0.3, 0.2, 1], atol=1e-6)  # on the paper
    faded = Document(4, 4, Group(children=(Group("g", (ink,), isolation="auto", opacity=0.5), paper)))
    np.testing.assert_allclose(faded.composite()[0, 0], [0.6, 0.45, 0.3, 1], atol=1e-6)


def test_clipped_layers_paint_only_on_their_base():
    base = np.zeros((4, 4, 4), np.float32)
    base[:, :2] = px([0, 0, 1], 1.0)
    base[:, 2] = px([0, 0, 1], 0.5)
    paint = Layer("paint", canvas([1, 0, 0]), clipping=True)
    doc = Document(4, 4, Group(children=(paint, Layer("base", base))))
    out = doc.composite()
    np.testing.assert_allclose(out[0, 0], [1, 0, 0, 1], atol=1e-6)
    np.testing.assert_allclose(out[0, 2], [0.5, 0, 0, 0.5], atol=1e-6)   # the base's alpha
    np.testing.assert_allclose(out[0, 3], [0, 0, 0, 0], atol=1e-6)       # no base: nothing
    hidden = Document(4, 4, Group(children=(paint, Layer("base", base, visible=False))))
    assert hidden.composite().max() == 0   # a hidden base hides what is clipped to it


def test_masks_fade_and_disabled_masks_do_nothing():
    m = np.array([[0.0, 0.25], [0.5, 1.0]], np.float32)
    layer = Layer("ink", canvas([1, 1, 1]), mask=Mask(m, 1, 1, outside=0.0))
    out = Document(4, 4, Group(children=(layer,))).composite()[..., 3]
    np.testing.assert_allclose(out, [[0, 0, 0, 0], [0, 0, 0.25, 0], [0, 0.5, 1, 0], [0, 0, 0, 0]])
    off = Layer("ink", canvas([1, 1, 1]), mask=Mask(m, 1, 1, outside=0.0, enabled=False))
    assert Document(4, 4, Group(children=(off,))).composite()[..., 3].min() == 1.0
