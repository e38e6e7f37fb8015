"""An ORA's ``mergedimage.png`` shows what its layer stack shows.

Viewers and file managers display ``mergedimage.png`` (and the thumbnail made from it); a
writer that fills it from the wrong pixels (the top layer, the unposed original, opacity
or blend modes left out) passes every layer round trip.  Here its pixels are compared with
a composite of the stack computed independently (premultiplied W3C compositing written out
below), with the stack read back from the same file, and, for a posed document, with the
flat output of the same pose.
"""
from __future__ import annotations

import json
import zipfile

import numpy as np
import pytest

import posecore
from posecore.cli import main
from posecore.data import PixelFormat
from posecore.document import Document, Group, Layer

from test_bad_input import GOOD, W as BW, H as BH, bar_pixels, write_png
from test_formats import png_decode

pytestmark = pytest.mark.needs_format("ora")

H, W = 30, 40
RNG = np.random.default_rng(5)


def premultiplied(h, w, alpha_lo=0.2):
    px = RNG.random((h, w, 4)).astype(np.float32)
    px[..., 3] = alpha_lo + (1 - alpha_lo) * px[..., 3]
    px[..., :3] *= px[..., 3:4]
    return px


def canvas(layer: Layer) -> np.ndarray:
    out = np.zeros((H, W, 4), np.float64)
    h, w = layer.pixels.shape[:2]
    ys, xs = slice(max(layer.y, 0), min(layer.y + h, H)), slice(max(layer.x, 0), min(layer.x + w, W))
    out[ys, xs] = layer.pixels[ys.start - layer.y:ys.stop - layer.y, xs.start - layer.x:xs.stop - layer.x]
    return out


def blend(src: np.ndarray, dst: np.ndarray, op: str, opacity: float) -> np.ndarray:
    """W3C compositing, premultiplied: ``src`` (faded by ``opacity``) on ``dst``."""
    s = src * opacity
    sa, da = s[..., 3:4], dst[..., 3:4]
    if op == "svg:src-over":
        colour = s[..., :3] + dst[..., :3] * (1 - sa)
    elif op == "svg:multiply":
        colour = s[..., :3] * (1 - da) + dst[..., :3] * (1 - sa) + s[..., :3] * dst[..., :3]
    elif op == "svg:screen":
        colour = s[..., :3] + dst[..., :3] - s[..., :3] * dst[..., :3]
    else:
        raise AssertionError(op)
    return np.concatenate([colour, sa + da - sa * da], axis=-1)


def stack_document(dtype: str) -> tuple[Document, np.ndarray]:
    """Offsets (one partly off the canvas), opacity, multiply and screen, an isolated group
    with its own opacity, a hidden layer; and its composite, computed here."""
    paper = Layer("paper", premultiplied(H, W, alpha_lo=1.0))
    ink = Layer("ink", premultiplied(20, 25), x=3, y=4, opacity=0.5, composite_op="svg:multiply")
    line = Layer("line", premultiplied(12, 30), x=-6, y=20)
    sketch = Layer("sketch", premultiplied(H, W), visible=False)
    glow = Layer("glow", premultiplied(10, 10), x=28, y=2, opacity=0.7, composite_op="svg:screen")
    figure = Group(name="figure", children=(sketch, line, ink), opacity=0.8, isolation="isolate")
    doc = Document(W, H, Group(name="root", children=(glow, figure, paper)), PixelFormat(dtype, 4, True))
    inner = blend(canvas(ink), np.zeros((H, W, 4)), "svg:multiply", 0.5)
    inner = blend(canvas(line), inner, "svg:src-over", 1.0)
    want = blend(canvas(paper), np.zeros((H, W, 4)), "svg:src-over", 1.0)
    want = blend(inner, want, "svg:src-over", 0.8)
    want = blend(canvas(glow), want, "svg:screen", 0.7)
    return doc, want


def merged_premultiplied(path) -> np.ndarray:
    with zipfile.ZipFile(path) as zf:
        raw = png_decode(zf.read("mergedimage.png"))
    straight = raw.astype(np.float64) / (65535 if raw.dtype.itemsize == 2 else 255)
    return np.concatenate([straight[..., :3] * straight[..., 3:4], straight[..., 3:4]], axis=-1)


@pytest.mark.parametrize("dtype, step", [("uint8", 1 / 255), ("uint16", 1 / 65535)])
def test_mergedimage_is_the_composite_of_the_stack(tmp_path, dtype, step):
    doc, want = stack_document(dtype)
    path = tmp_path / "stack.ora"
    posecore.write_document(path, doc)
    merged = merged_premultiplied(path)
    assert merged.shape == (H, W, 4)
    np.testing.assert_allclose(merged, want, atol=1.5 * step)
    # the stack as stored in the same file composites to the same picture
    back = posecore.read_document(path).composite()
    np.testing.assert_allclose(merged, back, atol=3 * step)


def test_the_independent_composite_sees_each_layer():
    """The reference is not trivially the paper: each visible layer changes it, the hidden one not."""
    doc, want = stack_document("uint16")
    assert not np.allclose(want, canvas(doc.root.children[2]), atol=0.05)
    for name in ("ink", "line", "glow"):
        def drop(group):
            return Group(name=group.name, children=tuple(
                drop(c) if isinstance(c, Group) else c for c in group.children if c.name != name),
                opacity=group.opacity, isolation=group.isolation)
        assert np.abs(Document(W, H, drop(doc.root)).composite() - want).max() > 0.05, name


def test_posed_ora_mergedimage_equals_the_flat_output(tmp_path, capfd):
    """After a pose (parts, filled layer, hidden original in the stack): what a viewer shows
    is the posed picture the flat output holds, not the original."""
    write_png(tmp_path / "in.png", bar_pixels(BW, BH))
    (tmp_path / "spec.json").write_text(json.dumps(GOOD))
    for out in ("out.ora", "out.png"):
        code = main(["pose", str(tmp_path / "in.png"), "-s", str(tmp_path / "spec.json"),
                     "-o", str(tmp_path / out)])
        assert code == 0, capfd.readouterr().err
    merged = merged_premultiplied(tmp_path / "out.ora")
    flat = posecore.read_document(tmp_path / "out.png").composite()
    np.testing.assert_allclose(merged, flat, atol=1.5 / 255)
    original = bar_pixels(BW, BH).astype(np.float64) / 255
    original[..., :3] *= original[..., 3:4]
    assert np.abs(merged - original).max() > 0.5  # the bar really moved
