"""The OpenRaster plugin (plugins/ora): spec 0.0.5 layout, lossless round trips, posing by layer."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import OpenImageIO as oiio
import pytest

from posecore.data import PixelFormat
from posecore.document import Document, Group, Layer
from posecore.formats import read_document, write_document
from posecore.limits import Limits
from posecore.plugins import registry

from test_formats import png_decode, png_encode

pytestmark = pytest.mark.needs_format("ora")

RNG = np.random.default_rng(7)


def premultiplied(h, w, alpha_floor=1 / 255):
    px = RNG.random((h, w, 4)).astype(np.float32)
    px[..., 3] = np.maximum(px[..., 3], alpha_floor)
    px[..., :3] *= px[..., 3:4]
    return px


def sample_document(dtype="uint8") -> Document:
    ink = Layer("ink", premultiplied(12, 10), x=3, y=4, opacity=0.5, composite_op="svg:multiply",
                attrs={"selected": "true", "{http://example.org/ns}tag": "kept"})
    hidden = Layer("sketch", premultiplied(5, 6), x=-2, y=1, visible=False)
    group = Group(name="figure", children=(ink, hidden), opacity=0.75, composite_op="svg:screen",
                  isolation="auto", attrs={"collapsed": "true"})
    paper = Layer("paper", premultiplied(30, 40, alpha_floor=1.0))
    return Document(40, 30, Group(name="root", children=(group, paper)), PixelFormat(dtype, 4, True),
                    {"rig.json": b'{"parts": []}', "notes/readme.txt": b"private"})


def flatten(doc: Document):
    out = []

    def walk(node, depth):
        if isinstance(node, Group):
            out.append(("stack", depth, node.name, node.x, node.y, node.opacity, node.visible,
                        node.composite_op, node.isolation, node.attrs))
            for child in node.children:
                walk(child, depth + 1)
        else:
            out.append(("layer", depth, node.name, node.x, node.y, node.opacity, node.visible,
                        node.composite_op, node.attrs, node.pixels.shape))
    walk(doc.root, 0)
    return out


def test_plugin_comes_through_the_entry_point():
    entry = registry().entry("image_formats", "ora")
    assert entry.plugin == "ora"  # the entry-point name of plugins/ora, not a built-in
    assert entry.strategy.extensions == ("ora",) and entry.strategy.can_read and entry.strategy.can_write


def test_archive_layout_follows_the_spec(tmp_path):
    path = tmp_path / "doc.ora"
    write_document(path, sample_document())
    with zipfile.ZipFile(path) as zf:
        infos = zf.infolist()
        assert infos[0].filename == "mimetype"
        assert infos[0].compress_type == zipfile.ZIP_STORED
        assert zf.read("mimetype") == b"image/openraster"
        # a zip local header is 30 bytes + name: the mimetype text sits at offset 38 (for sniffers)
        assert path.read_bytes()[30:38] == b"mimetype" and path.read_bytes()[38:54] == b"image/openraster"
        names = zf.namelist()
        assert {"stack.xml", "mergedimage.png", "Thumbnails/thumbnail.png"} <= set(names)
        assert {"posecore/rig.json", "posecore/notes/readme.txt"} <= set(names)
        image = ET.fromstring(zf.read("stack.xml"))
        assert image.tag == "image" and (image.get("w"), image.get("h")) == ("40", "30")
        root = image.find("stack")
        group, paper = list(root)
        assert group.tag == "stack" and group.get("name") == "figure"
        assert group.get("opacity") == "0.75" and group.get("composite-op") == "svg:screen"
        assert group.get("isolation") == "auto" and group.get("collapsed") == "true"
        ink, sketch = list(group)
        assert (ink.get("name"), ink.get("x"), ink.get("y"), ink.get("opacity")) == ("ink", "3", "4", "0.5")
        assert ink.get("composite-op") == "svg:multiply" and ink.get("visibility") == "visible"
        assert sketch.get("visibility") == "hidden" and sketch.get("x") == "-2"
        for layer in (ink, sketch, paper):
            assert layer.get("src") in names and layer.get("src").endswith(".png")
        merged = png_decode(zf.read("mergedimage.png"))
        assert merged.shape == (30, 40, 4)
        thumb = png_decode(zf.read("Thumbnails/thumbnail.png"))
        assert max(thumb.shape[:2]) <= 256


def test_thumbnail_is_at_most_256_px_and_keeps_the_aspect(tmp_path):
    doc = Document.single(premultiplied(300, 600), PixelFormat("uint16", 4, True))
    path = tmp_path / "wide.ora"
    write_document(path, doc)
    with zipfile.ZipFile(path) as zf:
        thumb = png_decode(zf.read("Thumbnails/thumbnail.png"))
        merged = png_decode(zf.read("mergedimage.png"))
    assert thumb.shape == (128, 256, 4) and thumb.dtype == np.uint8
    assert merged.shape == (300, 600, 4) and merged.dtype == np.uint16


@pytest.mark.parametrize("dtype", ["uint8", "uint16"])
def test_round_trip_keeps_every_attribute(tmp_path, dtype):
    doc = sample_document(dtype)
    path = tmp_path / "doc.ora"
    write_document(path, doc)
    back = read_document(path)
    assert (back.width, back.height) == (40, 30)
    assert back.pixel_format == PixelFormat(dtype, 4, True)
    assert flatten(back) == flatten(doc)
    assert back.attachments == doc.attachments
    step = 1 / (255 if dtype == "uint8" else 65535)
    for (a, *_), (b, *_) in zip(doc.layers(), back.layers()):
        np.testing.assert_allclose(b.pixels, a.pixels, atol=step)
    # and a second trip changes nothing at all
    again = tmp_path / "again.ora"
    write_document(again, back)
    twice = read_document(again)
    assert flatten(twice) == flatten(back)
    for (a, *_), (b, *_) in zip(back.layers(), twice.layers()):
        np.testing.assert_array_equal(a.pixels, b.pixels)


def test_sixteen_bit_layer_png_values_survive_exactly(tmp_path):
    """A 16-bit layer written by another program keeps its exact stored values."""
    values = RNG.integers(0, 65536, (7, 9, 4)).astype(np.uint16)
    values[..., 3] = np.maximum(values[..., 3], 1)
    values[0, 0, 3] = 32768
    path = tmp_path / "in.ora"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("mimetype", "image/openraster", compress_type=zipfile.ZIP_STORED)
        zf.writestr("stack.xml", '<?xml version="1.0"?><image version="0.0.5" w="9" h="7" xres="300" '
                                 'yres="300" xmlns:my="http://example.org/my"><stack><layer name="deep" '
                                 'src="data/deep.png" my:tag="kept" /></stack></image>')
        zf.writestr("data/deep.png", png_encode(values))
    doc = read_document(path)
    assert doc.pixel_format.dtype == "uint16"
    assert doc.find_layer("deep").attrs == {"{http://example.org/my}tag": "kept"}
    out = tmp_path / "out.ora"
    write_document(out, doc)
    with zipfile.ZipFile(out) as zf:
        image = ET.fromstring(zf.read("stack.xml"))
        layer = image.find("stack/layer")
        got = png_decode(zf.read(layer.get("src")))
    assert (image.get("xres"), image.get("yres")) == ("300", "300")  # <image> attributes kept
    assert layer.get("{http://example.org/my}tag") == "kept"  # same namespace, any prefix
    np.testing.assert_array_equal(got, values)


def test_reads_krita_style_stack_without_optional_attributes(tmp_path):
    """Defaults per the spec: x=y=0, opacity 1, visible, src-over; a name-less layer gets its file name."""
    px = np.zeros((2, 3, 4), np.uint8)
    px[...] = (10, 20, 30, 255)
    path = tmp_path / "min.ora"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("mimetype", "image/openraster", compress_type=zipfile.ZIP_STORED)
        zf.writestr("stack.xml", '<image w="3" h="2"><stack><!-- a comment -->'
                                 '<stack name="g"><layer src="./data/a.png"/></stack></stack></image>')
        zf.writestr("data/a.png", png_encode(px))
    doc = read_document(path)
    (layer, x, y, visible), = doc.layers()
    assert (layer.name, x, y, visible, layer.opacity, layer.composite_op) == ("a", 0, 0, True, 1.0, "svg:src-over")
    assert doc.pixel_format == PixelFormat("uint8", 4, True)
    np.testing.assert_allclose(layer.pixels[0, 0], [10 / 255, 20 / 255, 30 / 255, 1.0], atol=1e-6)


def test_group_offsets_place_layers(tmp_path):
    px = premultiplied(4, 4, alpha_floor=1.0)
    doc = Document(20, 20, Group(children=(Group(name="g", x=5, y=6, children=(Layer("l", px, x=1, y=2),)),)))
    path = tmp_path / "off.ora"
    write_document(path, doc)
    back = read_document(path)
    (layer, x, y, _), = back.layers()
    assert (x, y) == (6, 8)
    assert back.composite()[8, 6, 3] == pytest.approx(1.0)


def test_write_is_exactly_to_the_given_path_and_input_untouched(tmp_path):
    path = tmp_path / "a.ora"
    write_document(path, sample_document())
    before = path.read_bytes()
    doc = read_document(path)
    assert path.read_bytes() == before
    out = tmp_path / "b.ora"
    write_document(out, doc)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.ora", "b.ora"]


# ----------------------------------------------------------------------------- posing by layer

def posecore(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "posecore", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env={**os.environ, "POSECORE_DEBUG": ""})


def bar_layer(h, w, row, colour):
    px = np.zeros((h, w, 4), np.float32)
    px[row - 6:row + 6, 20:100, :3] = colour
    px[row - 6:row + 6, 20:100, 3] = 1.0
    return px


def two_bar_document() -> Document:
    """Two layers, each an opaque bar; a hidden layer on top to show that hidden ones are skipped."""
    h, w = 80, 120
    top = Layer("top bar", bar_layer(h, w, 20, (1.0, 0.0, 0.0)))
    low = Layer("low bar", bar_layer(h, w, 60, (0.0, 0.0, 1.0)))
    hidden = Layer("hidden", bar_layer(h, w, 40, (0.0, 1.0, 0.0)), visible=False)
    return Document(w, h, Group(children=(hidden, Group(name="g", children=(top,)), low)),
                    PixelFormat("uint8", 4, True))


def down(row) -> int:
    """Bend the bar at row 20 downwards and the one at row 60 upwards (into the free middle)."""
    return 1 if row < 40 else -1


def bend_spec(row, layer=None) -> dict:
    part = {"name": "right half",
            "selection": [{"op": "add", "polygon": [[58, row - 10], [110, row - 10], [110, row + 10], [58, row + 10]]}],
            "bones": [[60, row], [80, row], [98, row]],
            "pose": [[60, row], [76, row + 12 * down(row)], [86, row + 28 * down(row)]]}
    if layer is not None:
        part["layer"] = layer
    return {"version": 1, "parts": [part]}


def alpha_of(doc: Document, name: str) -> np.ndarray:
    layer = doc.find_layer(name)
    assert layer is not None, [l.name for l, *_ in doc.layers()]
    return doc.canvas_pixels(layer)[..., 3]


@pytest.mark.parametrize("named", [False, True])
def test_pose_uses_the_named_layer_or_the_topmost_visible(tmp_path, named):
    src = tmp_path / "in.ora"
    write_document(src, two_bar_document())
    spec = tmp_path / "spec.json"
    if named:
        spec.write_text(json.dumps(bend_spec(60, layer="low bar")))
    else:
        spec.write_text(json.dumps(bend_spec(20)))
    out = tmp_path / "out.ora"
    run = posecore("pose", src, "-s", spec, "-o", out)
    assert run.returncode == 0, run.stderr
    result = read_document(out)
    posed_row, still_row = (60, 20) if named else (20, 60)
    composite = result.composite()
    # the posed bar's right end left its place; the other bar did not move
    assert composite[posed_row, 95, 3] < 0.1
    assert composite[still_row, 95, 3] > 0.99
    # the bent end now hangs off its old row, towards the middle
    rows = sorted((posed_row + 20 * down(posed_row), posed_row + 30 * down(posed_row)))
    assert composite[rows[0]:rows[1], 78:92, 3].max() > 0.9
    still = "top bar" if named else "low bar"
    assert alpha_of(result, still)[still_row, 95] > 0.99
    hidden = result.find_layer("hidden")
    assert hidden is not None and not hidden.visible       # kept, still hidden, not posed
    assert composite[40, 50, 3] == 0.0                       # and not in the composite
    assert any(name.startswith("posecore/") for name in zipfile.ZipFile(out).namelist())  # the rig


def test_unknown_layer_name_is_a_clear_error(tmp_path):
    src = tmp_path / "in.ora"
    write_document(src, two_bar_document())
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(bend_spec(20, layer="nope")))
    run = posecore("pose", src, "-s", spec, "-o", tmp_path / "out.ora")
    assert run.returncode == 2
    assert run.stderr.strip().startswith("posecore: error: spec parts[0].layer: no layer named 'nope'")
    assert len(run.stderr.strip().splitlines()) == 1


def test_sixteen_bit_ora_poses_to_sixteen_bit_ora_and_png(tmp_path):
    doc = two_bar_document()
    doc = Document(doc.width, doc.height, doc.root, PixelFormat("uint16", 4, True))
    src = tmp_path / "in.ora"
    write_document(src, doc)
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps(bend_spec(20)))
    for out in (tmp_path / "out.ora", tmp_path / "out.png"):
        run = posecore("pose", src, "-s", spec, "-o", out)
        assert run.returncode == 0, run.stderr
    assert read_document(tmp_path / "out.ora").pixel_format.dtype == "uint16"
    inp = oiio.ImageInput.open(str(tmp_path / "out.png"))
    assert str(inp.spec().format) == "uint16" and inp.spec().nchannels == 4
    inp.close()
