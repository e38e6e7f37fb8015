"""PSD in and out (plugins/psd): layers, blending, composites, round trips, refusals.

Files come from two independent writers: ``psd_encode`` (hand-written bytes) and
psd-tools' own API; composites are checked against the PSD's stored merged image
and against psd-tools' compositor (a second, independent implementation).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest
from PIL import Image
from psd_tools import PSDImage
from psd_tools.constants import BlendMode

import posecore
from posecore.data import PixelFormat
from posecore.document import Document, Group, Layer
from posecore.errors import PosecoreError, PosecoreWarning
from posecore.formats import read_document, write_document
from posecore.limits import Limits
from posecore.pixels import from_working
from posecore.plugins import registry

from psd_samples import drop_shadow_block, psd_encode, straight_over, type_and_smart_object_blocks

pytestmark = pytest.mark.skipif("psd" not in registry().families["image_formats"] and not os.environ.get("CI"),
                                reason="plugins/psd is not installed")
RNG = np.random.default_rng(15)
TOL = 1 / 255 + 1e-6


def psd_format():
    return registry().families["image_formats"]["psd"].strategy


def stored(path):
    from posecore_psd import stored_composite
    return stored_composite(path, Limits())


def psd_tools_composite(path):
    """psd-tools' own compositor on the file's layers, as premultiplied float."""
    from psd_tools.composite import composite
    color, _, alpha = composite(PSDImage.open(path), force=True)
    return np.concatenate([color * alpha, alpha], axis=-1).astype(np.float32)


def rgba(h, w, lo=0, hi=256):
    return RNG.integers(lo, hi, (h, w, 4)).astype(np.uint8)


def opaque(h, w, colour):
    px = np.zeros((h, w, 4), np.uint8)
    px[...] = (*colour, 255)
    return px


def rich_psd(path, depth=8):
    """A psd-tools document: groups (isolated and pass-through), blend modes, opacity,
    a hidden layer, a layer mask and a clipped layer."""
    big = 65535 if depth == 16 else 255
    dt = np.uint16 if depth == 16 else np.uint8

    def arr(h, w, lo=0):
        return (RNG.integers(lo, 256, (h, w, 4)).astype(np.float64) / 255 * big).astype(dt)

    psd = PSDImage.new("RGBA", (48, 36), depth=depth)
    paper = np.zeros((36, 48, 4), dt)
    paper[...] = np.array([0.9, 0.85, 0.7, 1.0]) * big
    psd.create_pixel_layer_from_array(paper, name="paper")
    psd.create_pixel_layer_from_array(arr(20, 22, 100), name="ink", top=4, left=6, opacity=200,
                                      blend_mode=BlendMode.MULTIPLY)
    tone = psd.create_pixel_layer_from_array(arr(16, 30), name="tone", top=18, left=10,
                                             blend_mode=BlendMode.SCREEN)
    tone.create_mask(Image.fromarray(np.tile(np.linspace(0, 255, 30).astype(np.uint8), (16, 1)), "L"))
    shade = psd.create_pixel_layer_from_array(arr(30, 40), name="shade", top=2, left=4,
                                              blend_mode=BlendMode.OVERLAY)
    shade.clipping = True
    grp = psd.create_group(name="figure", blend_mode=BlendMode.PASS_THROUGH)
    grp.create_pixel_layer_from_array(arr(12, 12, 60), name="hair", top=8, left=24,
                                      blend_mode=BlendMode.DIFFERENCE)
    grp.create_pixel_layer_from_array(arr(10, 14), name="sketch", top=1, left=1).visible = False
    iso = psd.create_group(name="lights", blend_mode=BlendMode.LINEAR_DODGE, opacity=180)
    iso.create_pixel_layer_from_array(arr(14, 18), name="glow", top=12, left=2,
                                      blend_mode=BlendMode.COLOR_DODGE)
    psd.save(path)
    return path


# ----------------------------------------------------------------------------- read

@pytest.mark.parametrize("depth", [8, 16])
def test_reads_layers_of_a_hand_written_psd(tmp_path, depth):
    top = 65535 if depth == 16 else 255
    dt = np.uint16 if depth == 16 else np.uint8
    paper = np.full((20, 30, 4), top, dt)
    paper[..., 1] = 0
    ink = np.zeros((6, 8, 4), dt)
    ink[...] = (top // 4, top // 2, top, top // 2)
    sketch = np.zeros((4, 4, 4), dt)
    sketch[..., 2:] = top
    composite = paper.copy()
    composite[3:9, 5:13] = (top // 3, top // 3, top // 3, top)
    src = tmp_path / "art.psd"
    src.write_bytes(psd_encode(30, 20, composite, [("paper", 0, 0, paper), ("ink", 5, 3, ink),
                                                   ("sketch", 20, 10, sketch)], depth, hidden=("sketch",)))
    doc = read_document(src)
    assert doc.pixel_format == PixelFormat("uint16" if depth == 16 else "uint8", 4, True)
    assert [(l.name, x, y, v) for l, x, y, v in doc.layers()] == [
        ("sketch", 20, 10, False), ("ink", 5, 3, True), ("paper", 0, 0, True)]
    fmt = PixelFormat(doc.pixel_format.dtype, 4, True)
    np.testing.assert_array_equal(from_working(doc.find_layer("ink").pixels, fmt), ink)
    np.testing.assert_array_equal(from_working(doc.find_layer("paper").pixels, fmt)[..., 3], paper[..., 3])
    # the composite is made from the layers: ink src-over the magenta paper
    want = doc.find_layer("ink").pixels + doc.canvas_pixels(doc.find_layer("paper"))[3:9, 5:13] * (1 - ink[0, 0, 3] / top)
    np.testing.assert_allclose(doc.composite()[3:9, 5:13], want, atol=1e-6)
    assert doc.composite()[12, 22, 3] == 1.0 and doc.composite()[12, 22, 1] == 0.0  # sketch hidden


@pytest.mark.parametrize("depth", [8, 16])
def test_composite_matches_the_stored_and_psd_tools_composite(tmp_path, depth):
    src = rich_psd(tmp_path / "rich.psd", depth)
    doc = read_document(src)
    names = [(l.name, v) for l, _, _, v in doc.layers()]
    assert names == [("glow", True), ("sketch", False), ("hair", True), ("shade", True), ("tone", True),
                     ("ink", True), ("paper", True)]
    lights, figure = doc.root.children[:2]
    assert lights.composite_op == "svg:plus" and not lights.pass_through and lights.opacity == pytest.approx(180 / 255)
    assert figure.pass_through
    shade = doc.find_layer("shade")
    assert shade.clipping and shade.composite_op == "svg:overlay"
    tone = doc.find_layer("tone")
    assert tone.mask is not None and tone.mask.pixels.shape == (16, 30)
    ours = doc.composite()
    assert np.abs(ours - psd_tools_composite(src)).max() <= TOL
    # (psd-tools' own writer leaves this file's merged alpha empty, so the stored composite
    # is checked on files written by Krita, GIMP, by hand and by posecore instead)


def test_header_contract(tmp_path):
    src = rich_psd(tmp_path / "rich.psd")
    rows = psd_format().header(src, Limits())
    assert rows[0] == (48, 36, 4, "uint8")
    psd = PSDImage.open(src)
    sizes = [l.size for l in psd.descendants() if not l.is_group()]   # paint layers, bottom first
    assert [(w, h) for w, h, _, _ in rows[1:]] == sizes
    assert len(rows) - 1 == len(list(read_document(src).layers()))
    assert (22, 20, 4, "uint8") in rows[1:]


def test_photoshops_16_bit_layout_lr16_is_read_and_checked(tmp_path, monkeypatch):
    top = 65535
    paper = np.full((20, 30, 4), top, np.uint16)
    ink = np.zeros((6, 8, 4), np.uint16)
    ink[...] = (top // 4, top // 2, top, top // 2)
    src = tmp_path / "lr16.psd"
    src.write_bytes(psd_encode(30, 20, paper, [("paper", 0, 0, paper), ("ink", 5, 3, ink)], 16, lr16=True))
    doc = read_document(src)
    assert [(l.name, x, y) for l, x, y, _ in doc.layers()] == [("ink", 5, 3), ("paper", 0, 0)]
    np.testing.assert_array_equal(from_working(doc.find_layer("ink").pixels, PixelFormat("uint16", 4, True)), ink)
    assert psd_format().header(src, Limits()) == [(30, 20, 4, "uint16"), (30, 20, 4, "uint16"), (8, 6, 4, "uint16")]
    import re
    import struct
    import psd_tools
    data = bytearray(src.read_bytes())
    sig = [m.start() for m in re.finditer(b"8BIMnorm", bytes(data))][1]   # the ink layer's record
    data[sig - 42:sig - 26] = struct.pack(">iiii", 0, 0, 1000, 1000)
    src.write_bytes(bytes(data))
    monkeypatch.setattr(psd_tools.PSDImage, "open", lambda *a, **k: pytest.fail("psd-tools was reached"))
    with pytest.raises(PosecoreError, match=r"layer 'ink' of .*lr16\.psd is 1000x1000 = 1000000 pixels, over the pixel cap of 100000"):
        read_document(src, Limits(max_pixels=100_000))


def test_psb_is_read_but_not_written(tmp_path):
    doc = Document.single(np.ones((4, 4, 4), np.float32), PixelFormat("uint8", 4, True))
    with pytest.raises(PosecoreError, match=r"cannot write it"):
        write_document(tmp_path / "out.psb", doc)
    assert registry().families["image_formats"]["psb"].strategy.can_read


# ----------------------------------------------------------------------------- write

def test_psd_round_trip_keeps_every_layer_record(tmp_path):
    src = rich_psd(tmp_path / "rich.psd", 16)
    doc = read_document(src)
    out = tmp_path / "again.psd"
    write_document(out, doc)
    a, b = PSDImage.open(src), PSDImage.open(out)
    assert [(l.name, l.kind, l.bbox, l.visible, l.opacity, l.blend_mode, l.clipping) for l in a.descendants()] == \
           [(l.name, l.kind, l.bbox, l.visible, l.opacity, l.blend_mode, l.clipping) for l in b.descendants()]
    for la, lb in zip(a.descendants(), b.descendants()):
        if not la.is_group():
            np.testing.assert_array_equal(la.numpy(), lb.numpy())   # max difference 0
    assert b.depth == 16
    back = read_document(out)
    assert np.abs(stored(out) - doc.composite()).max() <= 1 / 65535 + 1e-6
    assert np.abs(back.composite() - doc.composite()).max() <= 1e-6


def test_a_new_psd_from_a_posecore_document(tmp_path):
    ink = np.zeros((10, 12, 4), np.float32)
    ink[...] = (0.25, 0.0, 0.0, 0.5)   # premultiplied half-transparent red
    paper = np.ones((30, 40, 4), np.float32)
    doc = Document(40, 30, Group(children=(
        Group("figure", (Layer("ink", ink, 5, 6, composite_op="svg:multiply", opacity=0.5),), isolation="auto"),
        Layer("hidden", ink, 0, 0, visible=False),
        Layer("paper", paper))), PixelFormat("uint8", 4, True))
    out = tmp_path / "new.psd"
    write_document(out, doc)
    psd = PSDImage.open(out)
    assert [(l.name, l.bbox, l.visible, l.blend_mode) for l in psd.descendants()] == [
        ("paper", (0, 0, 40, 30), True, BlendMode.NORMAL), ("hidden", (0, 0, 12, 10), False, BlendMode.NORMAL),
        ("figure", (5, 6, 17, 16), True, BlendMode.PASS_THROUGH), ("ink", (5, 6, 17, 16), True, BlendMode.MULTIPLY)]
    assert psd[2][0].opacity == 128
    assert np.abs(stored(out) - doc.composite()).max() <= TOL
    assert np.abs(psd_tools_composite(out) - doc.composite()).max() <= TOL


def test_float_source_is_written_16_bit_with_a_warning(tmp_path):
    px = np.full((4, 5, 4), 0.5, np.float32)
    doc = Document.single(px, PixelFormat("float", 4, True))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        write_document(tmp_path / "f.psd", doc)
    msgs = [str(w.message) for w in caught if issubclass(w.category, PosecoreWarning)]
    assert len(msgs) == 1 and "16 bits" in msgs[0] and "\n" not in msgs[0]
    assert PSDImage.open(tmp_path / "f.psd").depth == 16
    assert read_document(tmp_path / "f.psd").pixel_format.dtype == "uint16"


@pytest.mark.parametrize("mode,depth", [("LA", 8), ("L", 16), ("RGBA", 32), ("RGB", 8)])
def test_greyscale_and_deep_psds_round_trip(tmp_path, mode, depth):
    psd = PSDImage.new(mode, (20, 10), depth=depth)
    channels = {"LA": 2, "L": 2, "RGBA": 4, "RGB": 4}[mode]
    psd.create_pixel_layer_from_array(RNG.random((6, 7, channels)).astype(np.float32), name="x", top=2, left=3)
    psd.save(tmp_path / "in.psd")
    doc = read_document(tmp_path / "in.psd")
    want = {8: "uint8", 16: "uint16", 32: "float"}[depth]
    assert doc.pixel_format == PixelFormat(want, 2 if mode in ("LA", "L") else 4, True)
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        write_document(tmp_path / "out.psd", doc)
    back = read_document(tmp_path / "out.psd")
    assert back.pixel_format.dtype == ("uint16" if depth == 32 else want)
    assert [(l.name, x, y) for l, x, y, _ in back.layers()] == [("x", 3, 2)]
    assert np.abs(back.composite() - doc.composite()).max() <= (1 / 65535 if depth == 32 else 0)
    assert (PSDImage.open(tmp_path / "out.psd").color_mode == psd.color_mode)


def test_an_unknown_operation_is_refused_naming_the_layer(tmp_path):
    doc = Document(4, 4, Group(children=(Layer("eraser", np.ones((4, 4, 4), np.float32), composite_op="svg:dst-out"),)))
    with pytest.raises(PosecoreError, match=r"cannot write layer 'eraser' to PSD: its operation 'svg:dst-out'"):
        write_document(tmp_path / "x.psd", doc)
    assert not (tmp_path / "x.psd").exists()


# ----------------------------------------------------------------------------- posing

BONES = [[20.0, 40.0], [100.0, 40.0]]
POSE = [[20.0, 40.0], [80.0, 80.0]]


def bar_art(tmp_path, blend=None, opacity=None):
    arm = np.zeros((100, 140, 4), np.uint8)
    arm[34:46, 15:105] = (200, 40, 40, 255)
    paper = opaque(100, 140, (240, 230, 200))
    note = np.zeros((20, 30, 4), np.uint8)
    note[...] = (20, 60, 200, 160)
    composite = straight_over(note, straight_over(arm, paper)[70:90, 100:130])
    full = straight_over(arm, paper)
    full[70:90, 100:130] = composite
    src = tmp_path / "art.psd"
    src.write_bytes(psd_encode(140, 100, full, [("Backdrop", 0, 0, paper), ("Figure", 0, 0, arm),
                                                ("note", 100, 70, note)], blend=blend, opacity=opacity))
    (tmp_path / "pose.json").write_text(json.dumps({"version": 1, "fill": "diffusion", "parts": [{
        "name": "arm", "layer": "Figure", "bones": BONES, "pose": POSE,
        "selection": [{"op": "add", "polygon": [[12, 30], [110, 30], [110, 50], [12, 50]]}]}]}))
    return src


def cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "posecore", *args], cwd=cwd, capture_output=True, text=True,
                          timeout=600)


def test_cli_poses_a_psd_layer_into_png_ora_and_psd(tmp_path):
    src = bar_art(tmp_path)
    before = src.read_bytes()
    doc = read_document(src)
    for out in ("posed.png", "posed.ora", "posed.psd"):
        run = cli("pose", "art.psd", "-s", "pose.json", "-o", out, cwd=tmp_path)
        assert run.returncode == 0 and run.stderr == "", run.stderr
    assert src.read_bytes() == before
    flat = read_document(tmp_path / "posed.png").composite()
    paper = doc.find_layer("Backdrop").pixels
    np.testing.assert_allclose(flat[5, 5], paper[5, 5], atol=1e-6)       # the backdrop is kept
    np.testing.assert_allclose(flat[40, 95], paper[40, 95], atol=0.02)   # the arm left, the paper is back
    assert flat[70, 70, 0] > 0.7 and flat[70, 70, 2] < 0.5               # the arm hangs down
    for name in ("posed.ora", "posed.psd"):
        posed = read_document(tmp_path / name)
        assert [(l.name, v) for l, _, _, v in posed.layers()] == [
            ("note", True), ("arm", True), ("Figure (filled)", True), ("Figure", False), ("Backdrop", True)]
        for kept in ("note", "Figure", "Backdrop"):
            a, b = doc.find_layer(kept), posed.find_layer(kept)
            fmt = PixelFormat("uint8", 4, True)
            np.testing.assert_array_equal(from_working(a.pixels, fmt), from_working(b.pixels, fmt))
        assert np.abs(posed.composite() - flat).max() <= TOL
    assert np.abs(stored(tmp_path / "posed.psd") - flat).max() <= TOL
    assert np.abs(psd_tools_composite(tmp_path / "posed.psd") - flat).max() <= TOL


def test_reposing_a_posecore_psd_starts_from_the_original(tmp_path):
    src = bar_art(tmp_path)
    assert cli("pose", "art.psd", "-s", "pose.json", "-o", "posed.psd", cwd=tmp_path).returncode == 0
    again = cli("pose", "posed.psd", "-s", "pose.json", "-o", "again.psd", cwd=tmp_path)
    assert again.returncode == 0, again.stderr
    one, two = read_document(tmp_path / "posed.psd"), read_document(tmp_path / "again.psd")
    assert [l.name for l, *_ in one.layers()] == [l.name for l, *_ in two.layers()]
    assert np.abs(one.composite() - two.composite()).max() <= 1e-6
    assert posecore.pipeline.RIG_ATTACHMENT in two.attachments
    del src


def test_a_multiplied_layer_is_posed_inside_a_group_that_keeps_its_blending(tmp_path):
    src = bar_art(tmp_path, blend={"Figure": b"mul "}, opacity={"Figure": 191})
    doc = read_document(src)
    spec = posecore.load_spec(tmp_path / "pose.json")
    unmoved = posecore.load_spec({**json.loads((tmp_path / "pose.json").read_text()),
                                  "parts": [{**json.loads((tmp_path / "pose.json").read_text())["parts"][0],
                                             "pose": BONES}]})
    still = posecore.apply_spec(doc, unmoved)
    assert np.abs(still.composite - doc.composite()).max() <= 1e-5   # an unmoved part changes nothing
    result = posecore.apply_spec(doc, spec)
    group = result.document.root.children[1]
    assert isinstance(group, Group) and group.name == "Figure (posed)"
    assert group.composite_op == "svg:multiply" and group.opacity == pytest.approx(191 / 255)
    write_document(tmp_path / "posed.psd", result.document)
    assert np.abs(psd_tools_composite(tmp_path / "posed.psd") - result.composite).max() <= TOL
    again = posecore.apply_spec(read_document(tmp_path / "posed.psd"), spec)
    assert np.abs(again.composite - result.composite).max() <= 1e-6


# ----------------------------------------------------------------------------- refusals

def test_a_visible_adjustment_layer_is_refused_naming_it(tmp_path):
    paper = opaque(8, 8, (200, 100, 50))
    empty = np.zeros((0, 0, 4), np.uint8)
    src = tmp_path / "adj.psd"
    src.write_bytes(psd_encode(8, 8, paper, [("paper", 0, 0, paper), ("Invert 1", 0, 0, empty)],
                               tagged={"Invert 1": {b"nvrt": b""}}))
    with pytest.raises(PosecoreError, match=r"^cannot read PSD file .*adj\.psd: layer 'Invert 1' is an adjustment layer"):
        read_document(src)


def test_a_hidden_adjustment_layer_is_kept_through_a_psd_write(tmp_path):
    paper = opaque(8, 8, (200, 100, 50))
    empty = np.zeros((0, 0, 4), np.uint8)
    src = tmp_path / "adj.psd"
    src.write_bytes(psd_encode(8, 8, paper, [("paper", 0, 0, paper), ("Invert 1", 0, 0, empty)],
                               tagged={"Invert 1": {b"nvrt": b""}}, hidden=("Invert 1",)))
    doc = read_document(src)
    write_document(tmp_path / "out.psd", doc)
    kinds = [(l.name, l.kind, l.visible) for l in PSDImage.open(tmp_path / "out.psd").descendants()]
    assert kinds == [("paper", "pixel", True), ("Invert 1", "invert", False)]


def test_type_and_smart_object_layers_are_composited_and_copied_through(tmp_path):
    tysh, sold = type_and_smart_object_blocks()
    paper = opaque(40, 60, (200, 100, 50))
    title = np.zeros((12, 50, 4), np.uint8)
    title[2:10, 3:47] = (10, 20, 30, 255)      # the text as the application rasterized it
    placed = rgba(10, 10)
    src = tmp_path / "art.psd"
    src.write_bytes(psd_encode(60, 40, paper, [("paper", 0, 0, paper), ("title", 5, 14, title),
                                               ("placed", 45, 2, placed)],
                               tagged={"title": {b"TySh": tysh}, "placed": {b"SoLd": sold}}))
    doc = read_document(src)
    assert [l.name for l, *_ in doc.layers()] == ["placed", "title", "paper"]
    assert np.abs(doc.composite() - psd_tools_composite(src)).max() <= TOL
    spec = posecore.load_spec({"version": 1, "fill": "diffusion", "parts": [{
        "name": "tail", "layer": "title", "bones": [[30, 20], [42, 20], [52, 20]],
        "pose": [[30, 20], [41, 24], [49, 30]],
        "selection": [{"op": "add", "polygon": [[28, 14], [55, 14], [55, 26], [28, 26]]}]}]})
    result = posecore.apply_spec(doc, spec)
    write_document(tmp_path / "posed.psd", result.document)
    out = PSDImage.open(tmp_path / "posed.psd")
    kinds = [(l.name, l.kind, l.visible) for l in out.descendants()]
    assert kinds == [("paper", "pixel", True), ("title", "type", False), ("title (filled)", "pixel", True),
                     ("tail", "pixel", True), ("placed", "smartobject", True)]
    original = {l.name: l for l in PSDImage.open(src).descendants()}
    for layer in out.descendants():
        if layer.name in ("title", "placed"):
            key = b"TySh" if layer.name == "title" else b"SoLd"
            assert layer.tagged_blocks.get_data(key).tobytes() == original[layer.name].tagged_blocks.get_data(key).tobytes()
            np.testing.assert_array_equal(layer.numpy(), original[layer.name].numpy())
    assert np.abs(stored(tmp_path / "posed.psd") - result.composite).max() <= TOL


def test_layer_effects_are_refused_when_they_show_and_kept_when_they_do_not(tmp_path):
    paper = opaque(8, 8, (200, 100, 50))
    styled = opaque(4, 4, (10, 20, 30))
    shown = tmp_path / "fx.psd"
    shown.write_bytes(psd_encode(8, 8, paper, [("paper", 0, 0, paper), ("styled", 2, 2, styled)],
                                 tagged={"styled": {b"lfx2": drop_shadow_block()}}))
    with pytest.raises(PosecoreError, match=r"layer 'styled' has layer effects \(styles\), which posecore cannot"):
        read_document(shown)
    for name, kw in (("hidden.psd", {"hidden": ("styled",)}), ("off.psd", {})):
        src = tmp_path / name
        block = drop_shadow_block(master=name != "off.psd")
        src.write_bytes(psd_encode(8, 8, paper, [("paper", 0, 0, paper), ("styled", 2, 2, styled)],
                                   tagged={"styled": {b"lfx2": block}}, **kw))
        doc = read_document(src)
        write_document(tmp_path / f"out-{name}", doc)
        out = PSDImage.open(tmp_path / f"out-{name}")
        layer = [l for l in out.descendants() if l.name == "styled"][0]
        original = [l for l in PSDImage.open(src).descendants() if l.name == "styled"][0]
        assert layer.tagged_blocks.get_data(b"lfx2").tobytes() == original.tagged_blocks.get_data(b"lfx2").tobytes()
        np.testing.assert_array_equal(layer.numpy(), original.numpy())


def test_dissolve_is_refused_naming_the_layer(tmp_path):
    paper = opaque(8, 8, (200, 100, 50))
    src = tmp_path / "d.psd"
    src.write_bytes(psd_encode(8, 8, paper, [("grain", 0, 0, paper)], blend={"grain": b"diss"}))
    with pytest.raises(PosecoreError, match=r"layer 'grain' uses the blend mode 'dissolve'"):
        read_document(src)


def test_cmyk_is_refused(tmp_path):
    data = bytearray(psd_encode(4, 4, opaque(4, 4, (1, 2, 3)), []))
    data[24:26] = (4).to_bytes(2, "big")    # colour mode CMYK
    (tmp_path / "c.psd").write_bytes(bytes(data))
    with pytest.raises(PosecoreError, match=r"its colour mode is CMYK; posecore reads RGB and greyscale PSDs"):
        read_document(tmp_path / "c.psd")


def test_a_layer_claiming_30000_squared_is_refused_before_decoding(tmp_path, monkeypatch):
    import psd_tools
    data = psd_encode(4, 4, opaque(4, 4, (1, 2, 3)), [("huge", 0, 0, opaque(1, 1, (0, 0, 0)))])
    i = data.index(b"8BIMnorm") - 4 * 6 - 2 - 16   # the record's rectangle
    data = data[:i] + np.array([0, 0, 30000, 30000], ">i4").tobytes() + data[i + 16:]
    (tmp_path / "b.psd").write_bytes(data)
    monkeypatch.setattr(psd_tools.PSDImage, "open", lambda *a, **k: pytest.fail("psd-tools was reached"))
    with pytest.raises(PosecoreError, match=r"layer 'huge' of .*b\.psd is 30000x30000 = 900000000 pixels, over the pixel cap"):
        read_document(tmp_path / "b.psd")


def test_masks_and_clipping_are_baked_into_an_ora_with_one_warning(tmp_path):
    src = rich_psd(tmp_path / "rich.psd")
    doc = read_document(src)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        write_document(tmp_path / "rich.ora", doc)
    msgs = [str(w.message) for w in caught if issubclass(w.category, PosecoreWarning)]
    assert msgs == ["OpenRaster has no layer masks or clipping: 'shade' merged into 'tone' (no clipping)"]
    ora = read_document(tmp_path / "rich.ora")
    assert [l.name for l, *_ in ora.layers()] == ["glow", "sketch", "hair", "tone", "ink", "paper"]
    assert np.abs(ora.composite() - doc.composite()).max() <= TOL
    for name in ("glow", "hair", "ink", "paper"):   # untouched layers: identical pixels
        fmt = PixelFormat("uint8", 4, True)
        np.testing.assert_array_equal(from_working(ora.canvas_pixels(ora.find_layer(name)), fmt),
                                      from_working(doc.canvas_pixels(doc.find_layer(name)), fmt))


def test_posing_a_clipping_base_keeps_what_is_clipped_to_it(tmp_path):
    src = bar_art(tmp_path)
    doc = read_document(src)
    shade = Layer("shade", np.tile(np.array([0.0, 0.0, 0.5, 0.5], np.float32), (100, 140, 1)), clipping=True,
                  composite_op="svg:multiply")
    doc = Document(doc.width, doc.height, Group(children=(doc.root.children[0], shade) + doc.root.children[1:]),
                   doc.pixel_format)
    spec = json.loads((tmp_path / "pose.json").read_text())
    still = posecore.apply_spec(doc, posecore.load_spec({**spec, "parts": [{**spec["parts"][0], "pose": BONES}]}))
    assert np.abs(still.composite - doc.composite()).max() <= 1e-5   # unmoved: the same picture
    result = posecore.apply_spec(doc, posecore.load_spec(spec))
    names = [c.name for c in result.document.root.children]
    assert names == ["note", "shade", "Figure (posed)", "Figure", "Backdrop"]
    out = result.composite
    assert out[70, 70, 2] < out[70, 70, 0] * 0.75     # the shade darkens the arm where it went
    np.testing.assert_allclose(out[5, 5], doc.composite()[5, 5], atol=1e-6)   # not the backdrop


def test_a_new_mask_is_written_as_a_layer_mask(tmp_path):
    from posecore.document import Mask
    ramp = np.tile(np.linspace(0, 1, 20, dtype=np.float32), (10, 1))
    ramp = np.rint(ramp * 255) / 255
    ink = np.zeros((12, 24, 4), np.float32)
    ink[...] = (0.8, 0.1, 0.1, 1.0)
    doc = Document(30, 20, Group(children=(
        Layer("ink", ink, 3, 4, mask=Mask(ramp.astype(np.float32), 5, 5, outside=0.0)),
        Layer("paper", np.ones((20, 30, 4), np.float32)))), PixelFormat("uint8", 4, True))
    write_document(tmp_path / "m.psd", doc)
    psd = PSDImage.open(tmp_path / "m.psd")
    layer = psd[1]
    assert layer.has_mask() and layer.mask.bbox == (5, 5, 25, 15) and layer.mask.background_color == 0
    back = read_document(tmp_path / "m.psd")
    np.testing.assert_allclose(back.find_layer("ink").mask.pixels, ramp, atol=1e-6)
    assert np.abs(back.composite() - doc.composite()).max() <= TOL
    assert np.abs(psd_tools_composite(tmp_path / "m.psd") - doc.composite()).max() <= TOL
