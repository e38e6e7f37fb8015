"""PSD interop with the real GIMP 3 (trixie chroot): GIMP's own PSD export and import.

* GIMP builds a layered picture (groups, offsets, opacity, a hidden layer, a layer mask, a legacy
  multiply layer, a figure with antialiased edges on transparency) and exports it as
  PSD; posecore reads the same layers and composites them to GIMP's projection and
  to the PSD's stored composite within 1/255, and poses the figure through the real
  command (the backdrop stays: the flat result keeps it, the layered one every layer).
* GIMP opens PSDs posecore wrote (a new one, and the posed one): same layer names,
  order, offsets, visibility, and GIMP's projection equals posecore's composite.

Needs no posecore plug-in in GIMP: these are GIMP's own PSD procedures.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from posecore.data import PixelFormat
from posecore.document import Document, Group, Layer
from posecore.formats import read_document, write_document
from posecore.limits import Limits
from posecore.pixels import from_working
from posecore.plugins import registry

from gimp_harness import HERE, WORK_IN_CHROOT, chroot_ready, in_chroot

pytestmark = [pytest.mark.gimp,
              pytest.mark.skipif("psd" not in registry().families["image_formats"] and not os.environ.get("CI"),
                                 reason="plugins/psd is not installed")]
W, H = 120, 80
TOL = 1 / 255 + 1e-6
U8 = PixelFormat("uint8", 4, True)


class GimpConsole:
    """gimp-console-3.0 in the chroot, with a private profile in ``work``."""

    def __init__(self, work):
        self.work = work
        (work / "home").mkdir(parents=True, exist_ok=True)

    def batch(self, job: dict) -> dict:
        shutil.copy(HERE / "gimp_psd_batch.py", self.work / "gimp_psd_batch.py")
        (self.work / "psd.job.json").write_text(json.dumps(job))
        result = self.work / "psd.result.json"
        result.unlink(missing_ok=True)
        code = (f"JOB = '{WORK_IN_CHROOT}/psd.job.json'; "
                f"exec(open('{WORK_IN_CHROOT}/gimp_psd_batch.py').read())")
        out = in_chroot(self.work, ["gimp-console-3.0", "-i", "--batch-interpreter=python-fu-eval",
                                    "-b", code, "--quit"], {"GIMP3_DIRECTORY": f"{WORK_IN_CHROOT}/gimp3"})
        (self.work / "psd.gimp.log").write_text(out.stdout + "\n--- stderr ---\n" + out.stderr)
        assert out.returncode == 0, f"GIMP batch failed ({out.returncode}):\n{out.stderr[-4000:]}"
        assert result.exists(), f"the batch wrote no result:\n{out.stderr[-4000:]}"
        results = json.loads(result.read_text())
        for name, rec in results.items():
            assert "exception" not in rec, f"scenario {name} raised in GIMP:\n{rec['exception']}"
        return results


@pytest.fixture(scope="module")
def gimp_console(tmp_path_factory):
    why = chroot_ready()
    if why:
        if os.environ.get("CI"):
            pytest.fail(f"GIMP 3 is required in CI: {why}")
        pytest.skip(why)
    return GimpConsole(tmp_path_factory.mktemp("gimp-psd"))


def projection(path) -> np.ndarray:
    px = np.frombuffer(path.read_bytes(), np.uint8).reshape(H, W, 4).astype(np.float32) / 255
    px[..., :3] *= px[..., 3:4]
    return px


def diff(a, b) -> float:
    """Largest difference in straight 8-bit terms (the colour of a transparent pixel does not count)."""
    return np.abs(from_working(a, U8).astype(int) - from_working(b, U8).astype(int)).max() / 255


def flat(tree):
    for n in tree:
        yield n["name"], n["visible"], (n["x"], n["y"], n["width"], n["height"]), n["opacity"], n["mode"]
        if n["group"]:
            yield from flat(n["children"])


def figure_pixels(w=84, h=24):
    """A bar with soft (antialiased) ends, straight RGBA u8, on transparency."""
    px = np.zeros((h, w, 4), np.uint8)
    px[..., :3] = (200, 80, 30)
    ramp = np.clip(np.minimum(np.arange(w) + 0.5, w - np.arange(w) - 0.5) / 4, 0, 1)
    rows = np.clip(np.minimum(np.arange(h) + 0.5, h - np.arange(h) - 0.5) / 3, 0, 1)
    px[..., 3] = np.rint(np.outer(rows, ramp) * 255).astype(np.uint8)
    return px


GIMP_LAYERS = [  # bottom first
    {"name": "Backdrop", "rect": [0, 0, W, H], "rgba": [240, 228, 200, 255]},
    {"name": "Characters", "group": True},
    {"name": "Figure", "rect": [18, 28, 84, 24], "pixels": figure_pixels().ravel().tolist(), "parent": "Characters"},
    {"name": "Sketch", "rect": [4, 4, 20, 10], "rgba": [0, 0, 255, 255], "parent": "Characters", "hidden": True},
    {"name": "Shade", "rect": [40, 10, 50, 60], "rgba": [60, 80, 160, 255], "mode": "multiply-legacy",
     "opacity": 50.0},
    {"name": "Glow", "rect": [70, 40, 40, 30], "rgba": [250, 220, 60, 255],
     "mask": np.tile(np.linspace(0, 255, 40).astype(np.uint8), (30, 1)).ravel().tolist()},
]


def posecore_doc() -> Document:
    def block(h, w, rgba):
        v = np.zeros((h, w, 4), np.uint8)
        v[...] = rgba
        return v.astype(np.float32)

    def working(v):
        v = v / 255
        v[..., :3] *= v[..., 3:4]
        return v.astype(np.float32)
    return Document(W, H, Group(children=(
        Layer("glaze", working(block(25, 30, (0, 255, 0, 128))), x=2, y=3, opacity=0.5),
        Group(name="figure", children=(
            Layer("ink", working(block(8, 10, (255, 0, 0, 255))), x=20, y=10),
            Layer("sketch", working(block(4, 4, (0, 0, 255, 255))), x=40, y=30, visible=False),
        )),
        Layer("paper", working(block(H, W, (250, 240, 220, 255)))),
    )), U8)


def test_gimp_psd_interop(tmp_path, gimp_console):
    work = gimp_console.work
    write_document(work / "posecore.psd", posecore_doc())
    results = gimp_console.batch({"scenarios": [
        {"name": "export", "kind": "export", "width": W, "height": H, "layers": GIMP_LAYERS,
         "path": "gimp.psd", "projection": "gimp.raw", "perceptual": True},
        {"name": "export-linear", "kind": "export", "width": W, "height": H, "layers": GIMP_LAYERS,
         "path": "gimp-linear.psd", "projection": "gimp-linear.raw"},
        {"name": "reopen-linear", "kind": "open", "path": "gimp-linear.psd", "projection": "gimp-linear-reopened.raw"},
        {"name": "open", "kind": "open", "path": "posecore.psd", "projection": "posecore.raw"}]})

    # GIMP's PSD, read by posecore
    gimp_psd = work / "gimp.psd"
    doc = read_document(gimp_psd)
    exported = list(flat(results["export"]["tree"]))
    assert [(l.name, v) for l, _, _, v in doc.layers()] == [
        ("Glow", True), ("Shade", True), ("Sketch", False), ("Figure", True), ("Backdrop", True)]
    assert [c.name for c in doc.root.children] == ["Glow", "Shade", "Characters", "Backdrop"]
    glow = doc.find_layer("Glow")
    assert glow.mask is not None and (glow.mask.x, glow.mask.y, glow.mask.pixels.shape) == (70, 40, (30, 40))
    np.testing.assert_allclose(glow.mask.pixels[0], np.linspace(0, 255, 40).astype(np.uint8) / 255, atol=TOL)  # GIMP rounds
    offsets = {name: rect[:2] for name, _, rect, _, _ in exported}
    for layer, x, y, _ in doc.layers():
        assert (x, y) == offsets[layer.name], layer.name
    np.testing.assert_array_equal(from_working(doc.find_layer("Figure").pixels, U8)[..., 3], figure_pixels()[..., 3])
    shade = doc.find_layer("Shade")
    assert shade.composite_op == "svg:multiply" and shade.opacity == pytest.approx(0.5, abs=1 / 255)
    ours = doc.composite()
    assert diff(ours, projection(work / "gimp.raw")) <= TOL
    from posecore_psd import stored_composite
    assert diff(ours, stored_composite(gimp_psd, Limits())) <= TOL

    # GIMP's defaults composite Normal layers in linear light; its PSDs hold the same layers,
    # and GIMP itself opens them (as Photoshop does) in perceptual space: posecore's composite
    # is what GIMP shows on opening the file, and differs from GIMP's view before the export
    # only where something is partly transparent: the figure's soft edges, the Glow's mask
    linear = read_document(work / "gimp-linear.psd")
    for (a, *_), (b, *_) in zip(linear.layers(), doc.layers()):
        np.testing.assert_array_equal(a.pixels, b.pixels)
    assert diff(linear.composite(), projection(work / "gimp-linear-reopened.raw")) <= TOL
    before_export = projection(work / "gimp-linear.raw")
    soft = np.zeros((H, W), bool)
    alpha = figure_pixels()[..., 3]
    soft[28:52, 18:102] = (alpha > 0) & (alpha < 255)
    soft[40:70, 71:109] = True   # Glow, under its mask's ramp (0 and 255 at the ends)
    edge = np.abs(from_working(linear.composite(), U8).astype(int)
                  - from_working(before_export, U8).astype(int)).max(axis=-1)
    assert edge[~soft].max() <= 1

    # posecore's new PSD, opened by GIMP
    opened = list(flat(results["open"]["tree"]))
    assert [(n, v, r) for n, v, r, _, _ in opened] == [
        ("glaze", True, (2, 3, 30, 25)), ("figure", True, (20, 10, 24, 24)), ("ink", True, (20, 10, 10, 8)),
        ("sketch", False, (40, 30, 4, 4)), ("paper", True, (0, 0, W, H))]
    assert opened[0][3] == pytest.approx(50.0, abs=0.5)
    assert diff(posecore_doc().composite(), projection(work / "posecore.raw")) <= TOL

    # posing GIMP's figure through the real command: the backdrop and every layer stay
    spec = work / "spec.json"
    spec.write_text(json.dumps({"version": 1, "parts": [{
        "name": "arm", "layer": "Figure",
        "selection": [{"op": "add", "polygon": [[58, 24], [106, 24], [106, 56], [58, 56]]}],
        "bones": [[60, 40], [80, 40], [100, 40]], "pose": [[60, 40], [74, 54], [80, 72]]}]}))
    before = gimp_psd.read_bytes()
    for out in ("posed.png", "posed.psd"):
        run = subprocess.run([sys.executable, "-m", "posecore", "pose", str(gimp_psd), "-s", str(spec),
                              "-o", str(work / out)], capture_output=True, text=True, timeout=600)
        assert run.returncode == 0 and run.stderr == "", run.stderr
    assert gimp_psd.read_bytes() == before
    flat_png = read_document(work / "posed.png").composite()
    np.testing.assert_allclose(flat_png[5, 110], [240 / 255, 228 / 255, 200 / 255, 1], atol=1e-6)  # backdrop kept
    posed = read_document(work / "posed.psd")
    assert [(l.name, v) for l, _, _, v in posed.layers()] == [
        ("Glow", True), ("Shade", True), ("Sketch", False), ("arm", True), ("Figure (filled)", True),
        ("Figure", False), ("Backdrop", True)]
    for name in ("Glow", "Shade", "Sketch", "Figure", "Backdrop"):
        np.testing.assert_array_equal(posed.find_layer(name).pixels, doc.find_layer(name).pixels)
    assert diff(posed.composite(), flat_png) <= TOL

    again = gimp_console.batch({"scenarios": [
        {"name": "posed", "kind": "open", "path": "posed.psd", "projection": "posed.raw"}]})
    assert again["posed"]["tree"][0]["mask"]   # GIMP opens the Glow layer with its mask
    assert [(n, v) for n, v, *_ in flat(again["posed"]["tree"])] == [
        ("Glow", True), ("Shade", True), ("Characters", True), ("Sketch", False), ("arm", True), ("Figure (filled)", True),
        ("Figure", False), ("Backdrop", True)]
    assert diff(posed.composite(), projection(work / "posed.raw")) <= TOL
