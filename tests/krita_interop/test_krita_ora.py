"""OpenRaster interop with the real Krita (Debian's krita 5, headless kritarunner).

* Krita opens an ORA that posecore wrote: layer count, names, nesting,
  visibility, opacity, offsets and a few straight-alpha pixels must match.
* Krita saves an ORA with its own writer; posecore reads it, poses one named
  layer through the real command, and Krita opens the posed result.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from posecore.data import PixelFormat
from posecore.document import Document, Group, Layer
from posecore.formats import read_document, write_document

from ora_krita import KRITARUNNER, KritaSession

# No conftest.py here on purpose: tests/ already has one imported as ``conftest``.
pytestmark = [
    pytest.mark.krita,
    pytest.mark.needs_format("ora"),  # skipped without plugins/ora, a failure under CI (tests/conftest.py)
    # in CI a missing Krita must fail loudly (.ci/setup-krita.sh installs it)
    pytest.mark.skipif(not KRITARUNNER and not os.environ.get("CI"),
                       reason="kritarunner not installed (run .ci/setup-krita.sh as root)"),
]


@pytest.fixture
def krita_session(tmp_path):
    return KritaSession(tmp_path / "krita")


def block(h, w, rgba):
    """A (h, w) block of one straight RGBA colour (0-255), as premultiplied working pixels."""
    px = np.empty((h, w, 4), np.float32)
    a = rgba[3] / 255
    px[...] = [rgba[0] / 255 * a, rgba[1] / 255 * a, rgba[2] / 255 * a, a]
    return px


def names(tree):
    return [(n["name"], n["type"], n["visible"], [c["name"] for c in n.get("children", [])]) for n in tree]


def test_krita_opens_posecores_ora(tmp_path, krita_session):
    doc = Document(64, 48, Group(name="root", children=(
        Layer("glaze", block(5, 6, (0, 255, 0, 128)), x=2, y=3, opacity=0.5),
        Group(name="figure", children=(
            Layer("ink", block(8, 10, (255, 0, 0, 255)), x=20, y=10),
            Layer("sketch", block(4, 4, (0, 0, 255, 255)), x=40, y=30, visible=False),
        )),
        Layer("paper", block(48, 64, (255, 255, 255, 255))),
    )), PixelFormat("uint8", 4, True))
    path = tmp_path / "posecore.ora"
    write_document(path, doc)
    seen = krita_session.run("open_ora", path=str(path), samples={
        "glaze": [[3, 4]], "ink": [[21, 11], [29, 17]], "sketch": [[41, 31]], "paper": [[0, 0], [63, 47]]})
    assert (seen["width"], seen["height"], seen["depth"]) == (64, 48, "U8")
    tree = seen["tree"]
    assert names(tree) == [("glaze", "paintlayer", True, []), ("figure", "grouplayer", True, ["ink", "sketch"]),
                           ("paper", "paintlayer", True, [])]
    glaze, figure, paper = tree
    ink, sketch = figure["children"]
    assert sketch["visible"] is False and ink["visible"] is True
    assert abs(glaze["opacity"] - 128) <= 1 and ink["opacity"] == 255  # Krita: 0-255
    assert ink["bounds"] == [20, 10, 10, 8] and glaze["bounds"] == [2, 3, 6, 5]
    assert glaze["pixels"]["3,4"] == [0, 255, 0, 128]  # straight alpha, not premultiplied
    assert ink["pixels"]["21,11"] == [255, 0, 0, 255] and ink["pixels"]["29,17"] == [255, 0, 0, 255]
    assert sketch["pixels"]["41,31"] == [0, 0, 255, 255]
    assert paper["pixels"]["0,0"] == [255, 255, 255, 255] == paper["pixels"]["63,47"]


BAR = (20, 30, 80, 20)          # x, y, w, h on a 120 x 80 canvas
BAR_COLOUR = (200, 80, 20, 255)


def test_posecore_reads_and_poses_kritas_ora(tmp_path, krita_session):
    src = tmp_path / "krita.ora"
    krita_session.run("save_ora", path=str(src), width=120, height=80, bar_colour=BAR_COLOUR, bar_rect=BAR)
    before = src.read_bytes()

    doc = read_document(src)
    assert (doc.width, doc.height) == (120, 80)
    layers = [(layer.name, x, y, visible) for layer, x, y, visible in doc.layers()]
    assert [(n, v) for n, _, _, v in layers] == [("glaze", True), ("bar", True), ("sketch", False), ("paper", True)]
    assert [c.name for c in doc.root.children] == ["glaze", "figure", "paper"]
    bar = doc.find_layer("bar")
    canvas = doc.canvas_pixels(bar)
    np.testing.assert_allclose(canvas[40, 60], np.array([200, 80, 20, 255]) / 255, atol=1 / 255)
    assert canvas[20, 60, 3] == 0.0 and canvas[40, 10, 3] == 0.0
    glaze = doc.find_layer("glaze")
    assert glaze.opacity == pytest.approx(128 / 255, abs=1 / 255)
    np.testing.assert_allclose(doc.canvas_pixels(glaze)[2, 2], [0, 1.0 * 128 / 255, 0, 128 / 255],
                               atol=2 / 255)  # straight (0,255,0,128) read as premultiplied once

    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"version": 1, "parts": [{
        "name": "bar end", "layer": "bar",
        "selection": [{"op": "add", "polygon": [[58, 25], [110, 25], [110, 55], [58, 55]]}],
        "bones": [[60, 40], [80, 40], [98, 40]],
        "pose": [[60, 40], [74, 52], [82, 70]]}]}))
    out = tmp_path / "posed.ora"
    run = subprocess.run([sys.executable, "-m", "posecore", "pose", str(src), "-s", str(spec), "-o", str(out)],
                         capture_output=True, text=True, timeout=600, env={**os.environ, "POSECORE_DEBUG": ""})
    assert run.returncode == 0, run.stderr
    assert src.read_bytes() == before

    posed = read_document(out)
    comp = posed.composite()
    white, orange = np.ones(4), np.array(BAR_COLOUR) / 255
    np.testing.assert_allclose(comp[40, 96], white, atol=0.02)     # the bar's end left its place
    np.testing.assert_allclose(comp[40, 40], orange, atol=0.02)    # the rest of the bar stayed
    assert np.abs(comp[58:72, 72:90] - orange).max(axis=-1).min() < 0.02  # the end hangs down now

    # Krita opens the posed result and sees the same stack posecore wrote
    seen = krita_session.run("open_ora", path=str(out), samples={})

    def krita_flat(tree):
        for n in tree:
            if n["type"] == "grouplayer":
                yield from krita_flat(n["children"])
            else:
                yield n["name"], n["visible"]

    def posecore_flat(group, visible=True):
        for child in group.children:
            if isinstance(child, Group):
                yield from posecore_flat(child, visible)
            else:
                yield child.name, child.visible

    assert list(krita_flat(seen["tree"])) == list(posecore_flat(posed.root))
    assert len(list(posed.layers())) > len(layers)  # posed part and filled layer were added
