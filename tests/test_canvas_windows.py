"""The pipeline works in windows: same pixels as the whole-canvas path, untouched pixels unread.

``apply_spec(windows=False)`` is the whole-canvas path as it was before windows (every stage on
float32 canvases); the windowed default must give the same pixels (within 1/255, in fact equal)
while converting only the window the parts need.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

import posecore
from posecore import root_seal
from posecore.data import PixelFormat
from posecore.document import place
from posecore.pixels import disjoint_over, over
from posecore.formats.oiio import write_flat
from posecore.pixels import CanvasView, StoredCanvas, from_working, to_working

U8 = PixelFormat("uint8", 4, True)


def old_compose(layer: np.ndarray, remaining: np.ndarray, posed: Sequence[PosedPart], fill: str,
                unread: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """pipeline.compose as it was before windows (whole float canvases), kept as the reference
    (with the root seams' cut art, ``unread``, hidden from the filler as compose does)."""
    h, w = layer.shape[:2]
    parts_all = np.zeros((h, w, 4), np.float32)
    for p in posed:
        parts_all = over(place(p.patch.pixels, p.patch.x, p.patch.y, w, h), parts_all)
    footprint = (layer[..., 3] - remaining[..., 3]) > 0
    rest_parts_alpha = layer[..., 3] - remaining[..., 3]
    hole = footprint & (rest_parts_alpha - parts_all[..., 3] > posecore.pipeline.VACATED)
    filled = remaining
    if hole.any():
        avoid = footprint if unread is None else footprint | unread
        result = posecore.plugins.get("hole_fillers", fill).fill(remaining.copy(), hole.copy(), avoid)
        filled = remaining.copy()
        filled[hole] = np.asarray(result, np.float32)[hole]
        if fill != "none":  # the root's notch sealed as compose does, here on the whole canvas
            kept = (remaining[..., 3] >= root_seal.OPAQUE) & ~hole
            root_seal.seal_root(filled, parts_all[..., 3], hole, kept)
    composite = filled
    for p in posed:
        composite = disjoint_over(place(p.patch.pixels, p.patch.x, p.patch.y, w, h), composite)
    composite = np.clip(composite, 0.0, 1.0)
    # the layer under the parts, so that src-over of the part layers reproduces the composite
    a = parts_all[..., 3:4]
    open_ = a[..., 0] < 1.0 - 1e-4
    under = filled.copy()
    with np.errstate(divide="ignore", invalid="ignore"):
        solved = (composite - parts_all) / (1.0 - a)
    solved = np.clip(solved, 0.0, 1.0)
    solved[..., :3] = np.minimum(solved[..., :3], solved[..., 3:4])
    under[open_] = solved[open_]
    return composite.astype(np.float32), under.astype(np.float32), hole


def whole_canvas(doc, spec, monkeypatch):
    """The path before windows: whole float canvases, the compose of then."""
    with monkeypatch.context() as m:
        m.setattr(posecore.pipeline, "compose", old_compose)
        return posecore.apply_spec(doc, spec, windows=False)


def _on_canvas(samples, tmp_path, size=(1000, 1300), at=(150, 120), fill=None):
    """kid_01 on a larger transparent-then-white canvas (stored uint8) and its moved spec."""
    from PIL import Image
    kid = np.asarray(Image.open(samples / "kid_01.png").convert("RGBA"))
    w, h = size
    canvas = np.zeros((h, w, 4), np.uint8)
    canvas[:40] = (255, 255, 255, 255)  # some paper the parts never reach
    x, y = at
    canvas[y:y + kid.shape[0], x:x + kid.shape[1]] = kid
    spec = json.loads((samples / "kid_01.pose.json").read_text())
    for part in spec["parts"]:
        for key in ("bones", "pose"):
            part[key] = [[p[0] + x, p[1] + y] for p in part[key]]
        for step in part["selection"]:
            step["polygon"] = [[p[0] + x, p[1] + y] for p in step["polygon"]]
    if fill:
        spec["fill"] = fill
    src = tmp_path / "big.png"
    write_flat(src, to_working(canvas, U8), U8)
    return src, posecore.load_spec(spec), canvas


@pytest.mark.parametrize("fill", [None, "diffusion"])
def test_windowed_pixels_equal_the_whole_canvas_path(samples, tmp_path, fill, monkeypatch):
    src, spec, _ = _on_canvas(samples, tmp_path, fill=fill)
    doc = posecore.read_document(src)
    assert isinstance(doc.root.children[0].pixels, StoredCanvas)  # kept as stored
    new = posecore.apply_spec(doc, spec)
    old = whole_canvas(doc, spec, monkeypatch)
    assert np.abs(np.asarray(new.composite) - old.composite).max() <= 1 / 255
    assert np.abs(np.asarray(new.filled[0].pixels) - old.filled[0].pixels).max() <= 1 / 255
    for a, b in zip(new.parts, old.parts):
        assert (a.x, a.y) == (b.x, b.y) and np.abs(a.pixels - b.pixels).max() <= 1 / 255
    # and stored: the file the CLI writes
    diff = np.abs(from_working(new.composite, U8).astype(int) - from_working(old.composite, U8).astype(int))
    assert diff.max() <= 1
    assert not np.array_equal(np.asarray(new.composite), np.asarray(doc.composite()))  # it did pose


class Counting(CanvasView):
    """A canvas view that counts the pixels converted."""

    def __init__(self, base):
        super().__init__(*base.shape[:2])
        self.base, self.converted = base, 0

    def window(self, y0, y1, x0, x1):
        self.converted += (y1 - y0) * (x1 - x0)
        return self.base.window(y0, y1, x0, x1)


def test_untouched_pixels_are_never_converted(samples, tmp_path):
    src, spec, stored = _on_canvas(samples, tmp_path, size=(2400, 3000), at=(1300, 1700))
    doc = posecore.read_document(src)
    view = Counting(doc.root.children[0].pixels)
    layer = doc.root.children[0]
    from dataclasses import replace
    doc = replace(doc, root=replace(doc.root, children=(replace(layer, pixels=view),)))
    result = posecore.apply_spec(doc, spec)
    h, w = stored.shape[:2]
    assert 0 < view.converted < 0.2 * h * w  # windows only: the parts, their poses, the fill's context
    out = tmp_path / "out.png"
    posecore.write_document(out, result.flat_document())
    written = posecore.formats.oiio.read_stored(out, posecore.limits.Limits())[0]
    changed = np.any(written != stored, axis=2)
    rows, cols = np.nonzero(changed)
    assert rows.size > 0
    # every changed byte lies in the pasted window; outside it the file's bytes are the input's
    outside = changed.copy()
    box = posecore.pipeline.work_window(result.rigs, [
        posecore.pipeline.PosedPart(None, None, posecore.data.Patch(p.pixels, p.x, p.y)) for p in result.parts],
        w, h)
    outside[box[1]:box[3], box[0]:box[2]] = False
    assert not outside.any()


def test_stored_canvas_windows_are_the_converted_file():
    rng = np.random.default_rng(3)
    values = rng.integers(0, 256, (70, 50, 4), dtype=np.uint8)
    values[3, 4, 3] = 0
    view = StoredCanvas(values, U8)
    full = to_working(values, U8)
    assert np.array_equal(np.asarray(view), full)
    assert np.array_equal(view[10:30, 5:9], full[10:30, 5:9])
    assert np.array_equal(view[..., 3], full[..., 3])
    assert np.array_equal(view[2:5, 1:3, 0], full[2:5, 1:3, 0])
    assert np.array_equal(from_working(view, U8), from_working(full, U8))  # untouched: as stored
    assert np.array_equal((view * 2), full * 2)


def test_layered_document_windowed_equals_whole_canvas(samples, tmp_path, monkeypatch):
    """A part on a layer placed off the origin over a paper layer: the same layer stack."""
    from posecore.document import Document, Group, Layer
    src, spec, stored = _on_canvas(samples, tmp_path)
    h, w = stored.shape[:2]
    art = to_working(stored, U8)
    paper = np.ones((h, w, 4), np.float32)
    doc = Document(w + 30, h + 20, Group(children=(Layer("art", art[10:], 0, 10), Layer("paper", paper))))
    new = posecore.apply_spec(doc, spec)
    old = whole_canvas(doc, spec, monkeypatch)
    assert np.abs(np.asarray(new.composite) - old.composite).max() <= 1 / 255
    for a, b in zip(new.document.layers(), old.document.layers()):
        assert a[0].name == b[0].name and a[1:] == b[1:]
        assert np.abs(np.asarray(a[0].pixels) - np.asarray(b[0].pixels)).max() <= 1 / 255
    assert new.document.find_layer("paper").pixels is paper  # untouched layers are the same arrays


def _whole_canvas_select(layer, steps):
    """The selection steps combined on canvas-sized coverages (as before windows)."""
    cov = np.zeros(layer.shape[:2], np.float32)
    for step in steps:
        c = np.clip(np.asarray(posecore.plugins.get("selection_sources", step.source).coverage(
            step.params, layer, "test"), np.float32), 0, 1)
        cov = np.maximum(cov, c) if step.op == "add" else cov * (1 - c) if step.op == "subtract" \
            else np.minimum(cov, c)
    cov[cov < 1.0 / 1024] = 0.0
    return cov


def test_selection_sources_in_their_window_equal_the_whole_canvas(tmp_path, monkeypatch):
    """Every built-in source, combined every way, selects in its own window (a lasso's box, a
    mask's nonzero box, the wand's growing window) exactly what it selects on the whole canvas."""
    from posecore.selection import select
    from posecore.selection import wand
    from posecore.spec import SelectionStep
    rng = np.random.default_rng(7)
    h, w = 300, 420
    layer = np.zeros((h, w, 4), np.float32)
    layer[40:260, 60:380] = (0.8, 0.3, 0.2, 1.0)
    layer[100:200, 150:300, 3] = rng.uniform(0.0, 1.0, (100, 150)).astype(np.float32)
    layer[..., :3] *= layer[..., 3:4]
    # a snake-shaped flat region for the wand: it leaves a small first window and comes back
    layer[20:24, 10:400] = layer[20:280, 396:400] = layer[276:280, 10:400] = (0.1, 0.9, 0.1, 1.0)
    mask = np.zeros((h, w), np.uint8)
    mask[150:230, 90:170] = 255
    write_flat(tmp_path / "mask.png", to_working(mask[..., None], PixelFormat("uint8", 1, False)),
               PixelFormat("uint8", 1, False))
    from posecore.selection.mask import MaskSource
    lasso = ("polygon", [(50.3, 30.7), (250.2, 60.1), (230.9, 250.5), (70.4, 210.8)])
    sources = {"lasso": lasso, "alpha": ("alpha", 0.5), "mask": ("mask", MaskSource().parse("mask.png", "m", tmp_path)),
               "wand": ("wand", {"seed": [12.5, 21.5], "tolerance": 0.05})}
    monkeypatch.setattr(wand, "FIRST_REACH", 8)
    combos = [[("add", "lasso")], [("add", "alpha"), ("intersect", "lasso")], [("add", "mask")],
              [("add", "lasso"), ("subtract", "mask")], [("add", "wand")], [("add", "lasso"), ("add", "wand")],
              [("add", "alpha"), ("intersect", "mask")], [("intersect", "lasso"), ("add", "mask")]]
    for combo in combos:
        steps = [SelectionStep(op, sources[name][0], sources[name][1]) for op, name in combo]
        sel = select(layer, steps)
        expect = _whole_canvas_select(layer, steps)
        assert np.array_equal(sel.coverage, expect), combo
        assert sel.bbox() == posecore.Selection(expect).bbox(), combo  # its box is the selection's
    assert select(layer, [SelectionStep("add", "wand", sources["wand"][1])]).coverage[278, 200] == 1


def _reference_working(values, fmt):
    """to_working as numpy formulas (the compiled path must give these float32 bits)."""
    v = values.astype(np.float32) / np.float32(255.0 if fmt.dtype == "uint8" else 65535.0)
    out = np.empty(values.shape[:2] + (4,), np.float32)
    out[..., :3] = v[..., :3]
    out[..., 3] = v[..., 3] if fmt.alpha else 1.0
    out[..., :3] *= out[..., 3:4]
    return out


@pytest.mark.parametrize("dtype,channels", [("uint8", 4), ("uint8", 3), ("uint16", 4), ("uint16", 3)])
def test_compiled_to_working_gives_the_numpy_bits(dtype, channels):
    rng = np.random.default_rng(5)
    top = np.iinfo(dtype).max
    values = rng.integers(0, top + 1, (300, 270, channels)).astype(dtype)
    if channels == 4:  # every colour against every alpha for 8 bits, the extremes for 16
        c, a = np.meshgrid(np.arange(256), np.arange(256), indexing="ij")
        values[:256, :256, 3] = a if dtype == "uint8" else a * 257
        values[:256, :256, :3] = (c if dtype == "uint8" else c * 257)[..., None]
    fmt = PixelFormat(dtype, channels, channels == 4)
    for window in (values, values[7:250, 13:200]):  # a strided window too
        got, want = to_working(window, fmt), _reference_working(window, fmt)
        assert got.dtype == np.float32 and np.array_equal(got.view(np.uint32), want.view(np.uint32))


def test_in_place_over_gives_the_bits_of_over():
    from posecore.pixels import disjoint_over_into, over_into
    rng = np.random.default_rng(8)
    top, bottom = (rng.random((120, 90, 4), dtype=np.float32) for _ in range(2))
    for px in (top, bottom):  # clear, opaque and soft pixels, premultiplied
        px[..., 3] = rng.choice(np.array([0.0, 1.0, 0.5], np.float32), (120, 90))
        px[..., 3] = np.where(px[..., 3] == 0.5, rng.random((120, 90), dtype=np.float32), px[..., 3])
        px[..., :3] *= px[..., 3:4]
    for into, formula in ((over_into, over), (disjoint_over_into, disjoint_over)):
        canvas = np.zeros((140, 100, 4), np.float32)
        canvas[10:130, 5:95] = bottom
        into(top, canvas[10:130, 5:95])
        assert np.array_equal(canvas[10:130, 5:95].view(np.uint32), formula(top, bottom).view(np.uint32))
        assert not canvas[:10].any() and not canvas[:, :5].any()  # nothing outside the box


def test_stored_strips_are_the_stored_pixels_and_leave_the_file_as_read():
    from posecore.pixels import PastedCanvas, stored_strips
    rng = np.random.default_rng(4)
    values = rng.integers(0, 256, (600, 70, 4), dtype=np.uint8)
    values[::7, ::3, 3] = 0  # colour under a clear pixel: stored as 0
    kept = values.copy()
    base = StoredCanvas(values, U8)
    pasted = PastedCanvas(base, rng.random((300, 40, 4), dtype=np.float32) * 0.5, 20, 250)
    for view in (base, pasted):
        strips = list(stored_strips(view, U8, strip=64))
        assert [(a, b) for a, b, _ in strips] == [(y, min(y + 64, 600)) for y in range(0, 600, 64)]
        assert np.array_equal(np.concatenate([s for *_, s in strips]), from_working(np.asarray(view), U8))
    assert np.array_equal(values, kept)
    assert not np.array_equal(from_working(pasted, U8), from_working(base, U8))  # it pasted
