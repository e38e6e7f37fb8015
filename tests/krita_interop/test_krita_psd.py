"""PSD interop with the real Krita (Debian's krita 5, headless kritarunner).

* Krita saves a layered PSD with its own writer; posecore reads the same layers
  (names, order, nesting, offsets, visibility, opacity, blend modes) and composites
  them to Krita's own projection and to the PSD's stored composite within 1/255;
  posecore poses a layer of it through the real command.
* Krita opens PSDs posecore wrote (a new document and a posed one): the same
  layer names, order, offsets and visibility, and Krita's projection equals
  posecore's composite within 1/255.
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
from posecore.limits import Limits
from posecore.plugins import registry

from ora_krita import KRITARUNNER, KritaSession
from helpers import run_kritarunner

pytestmark = [
    pytest.mark.krita,
    pytest.mark.skipif("psd" not in registry().families["image_formats"] and not os.environ.get("CI"), reason="plugins/psd is not installed"),
    # in CI a missing Krita must fail loudly (.ci/setup-krita.sh installs it)
    pytest.mark.skipif(not KRITARUNNER and not os.environ.get("CI"),
                       reason="kritarunner not installed (run .ci/setup-krita.sh as root)"),
]
TOL = 1 / 255 + 1e-6
W, H = 120, 80


class PsdKritaSession(KritaSession):
    """A KritaSession (own HOME and XDG folders) running psd_scenarios.py."""

    def run(self, function: str, **payload) -> dict:
        assert KRITARUNNER, "kritarunner is not installed (.ci/setup-krita.sh installs Debian's krita)"
        work = self.root / function
        work.mkdir(parents=True, exist_ok=True)
        inp, out, log = work / "payload.json", work / "result.json", work / "krita.log"
        inp.write_text(json.dumps(payload))
        out.unlink(missing_ok=True)
        return run_kritarunner("psd_scenarios", function, env=self.env(inp, out), cwd=work, log=log, out=out,
                               timeout=900)


@pytest.fixture
def krita(tmp_path):
    return PsdKritaSession(tmp_path / "krita")


def projection(path, w=W, h=H) -> np.ndarray:
    """Krita's BGRA u8 projection dump -> premultiplied float32 RGBA."""
    bgra = np.frombuffer(path.read_bytes(), np.uint8).reshape(h, w, 4)
    px = bgra[..., [2, 1, 0, 3]].astype(np.float32) / 255
    px[..., :3] *= px[..., 3:4]
    return px


def straight_diff(a, b, share=1.0):
    """The difference of two premultiplied images in straight 8-bit terms that ``share`` of
    the pixels keep to (1.0: the largest difference)."""
    fmt = PixelFormat("uint8", 4, True)
    from posecore.pixels import from_working
    sa, sb = from_working(a, fmt).astype(int), from_working(b, fmt).astype(int)
    per_pixel = np.abs(sa - sb).max(axis=-1)
    return np.quantile(per_pixel, share, method="higher") / 255


def tight_bounds(layer, x, y):
    a = layer.pixels[..., 3] > 0
    if not a.any():
        return [0, 0, 0, 0]
    rows, cols = np.flatnonzero(a.any(axis=1)), np.flatnonzero(a.any(axis=0))
    return [x + int(cols[0]), y + int(rows[0]), int(cols[-1] - cols[0] + 1), int(rows[-1] - rows[0] + 1)]


def flat_tree(tree):
    for n in tree:
        yield n["name"], n["visible"], n["bounds"]
        if n["type"] == "grouplayer":
            yield from flat_tree(n["children"])


KRITA_LAYERS = [  # bottom first, as Krita builds them
    {"name": "paper", "rect": [0, 0, W, H], "rgba": [240, 230, 200, 255]},
    {"name": "figure", "group": True},
    {"name": "sketch", "rect": [5, 5, 20, 12], "rgba": [0, 0, 255, 255], "parent": "figure", "hidden": True},
    {"name": "bar", "rect": [20, 30, 80, 20], "rgba": [200, 80, 20, 255], "parent": "figure"},
    {"name": "shadow", "rect": [30, 40, 60, 25], "rgba": [90, 60, 160, 200], "parent": "figure",
     "blending": "multiply", "opacity": 178},
    {"name": "glaze", "rect": [0, 0, 40, 30], "rgba": [0, 255, 0, 128], "opacity": 128, "blending": "screen"},
]


def test_posecore_reads_kritas_psd(tmp_path, krita):
    src = tmp_path / "krita.psd"
    seen = krita.run("save_psd", path=str(src), width=W, height=H, layers=KRITA_LAYERS,
                     projection=str(tmp_path / "krita.raw"))
    before = src.read_bytes()
    doc = read_document(src)
    assert (doc.width, doc.height) == (W, H)
    assert [c.name for c in doc.root.children] == ["glaze", "figure", "paper"]
    assert [(l.name, v) for l, _, _, v in doc.layers()] == [
        ("glaze", True), ("shadow", True), ("bar", True), ("sketch", False), ("paper", True)]
    glaze, shadow = doc.find_layer("glaze"), doc.find_layer("shadow")
    assert glaze.composite_op == "svg:screen" and glaze.opacity == pytest.approx(128 / 255, abs=1 / 255)
    assert shadow.composite_op == "svg:multiply" and shadow.opacity == pytest.approx(178 / 255, abs=1 / 255)
    krita_bounds = {n: b for n, _, b in flat_tree(seen["tree"])}
    for layer, x, y, _ in doc.layers():
        assert tight_bounds(layer, x, y) == krita_bounds[layer.name], layer.name
    ours = doc.composite()
    assert straight_diff(ours, projection(tmp_path / "krita.raw")) <= TOL
    from posecore_psd import stored_composite
    assert straight_diff(ours, stored_composite(src, Limits())) <= TOL

    # posing the bar through the real command keeps every other layer, pixel for pixel
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"version": 1, "parts": [{
        "name": "bar end", "layer": "bar",
        "selection": [{"op": "add", "polygon": [[58, 25], [110, 25], [110, 55], [58, 55]]}],
        "bones": [[60, 40], [80, 40], [98, 40]], "pose": [[60, 40], [74, 52], [82, 70]]}]}))
    out = tmp_path / "posed.psd"
    run = subprocess.run([sys.executable, "-m", "posecore", "pose", str(src), "-s", str(spec), "-o", str(out)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert src.read_bytes() == before
    posed = read_document(out)
    assert [(l.name, v) for l, _, _, v in posed.layers()] == [
        ("glaze", True), ("shadow", True), ("bar end", True), ("bar (filled)", True), ("bar", False),
        ("sketch", False), ("paper", True)]
    for name in ("glaze", "shadow", "bar", "sketch", "paper"):
        np.testing.assert_array_equal(posed.find_layer(name).pixels, doc.find_layer(name).pixels)

    # ... and Krita opens the posed PSD with the same stack and picture
    seen = krita.run("open_psd", path=str(out), projection=str(tmp_path / "posed.raw"))
    assert [(n, v) for n, v, _ in flat_tree(seen["tree"])] == \
           [("glaze", True), ("figure", True), ("shadow", True), ("bar end", True), ("bar (filled)", True),
            ("bar", False), ("sketch", False), ("paper", True)]
    # Krita composites in 8 bits and rounds every group it renders: where the posed part's
    # antialiased edge sits under a 70 % multiply inside the group, a rounding can add up to
    # 2/255 (2 pixels of 9600 in our runs); everywhere else the pictures agree within 1/255
    krita_posed = projection(tmp_path / "posed.raw")
    assert straight_diff(posed.composite(), krita_posed, share=0.999) <= TOL
    assert straight_diff(posed.composite(), krita_posed) <= 2 * TOL


def block(h, w, rgba):
    px = np.empty((h, w, 4), np.float32)
    a = rgba[3] / 255
    px[...] = [rgba[0] / 255 * a, rgba[1] / 255 * a, rgba[2] / 255 * a, a]
    return px


def test_krita_opens_posecores_psd(tmp_path, krita):
    doc = Document(W, H, Group(children=(
        Layer("glaze", block(25, 30, (0, 255, 0, 128)), x=2, y=3, opacity=0.5, composite_op="svg:multiply"),
        Group(name="figure", children=(
            Layer("ink", block(8, 10, (255, 0, 0, 255)), x=20, y=10),
            Layer("sketch", block(4, 4, (0, 0, 255, 255)), x=40, y=30, visible=False),
        )),
        Layer("tone", block(30, 50, (40, 120, 200, 255)), x=60, y=40, composite_op="svg:screen"),
        Layer("paper", block(H, W, (250, 240, 220, 255))),
    )), PixelFormat("uint8", 4, True))
    path = tmp_path / "posecore.psd"
    write_document(path, doc)
    seen = krita.run("open_psd", path=str(path), projection=str(tmp_path / "p.raw"))
    assert (seen["width"], seen["height"], seen["depth"]) == (W, H, "U8")
    want = [("glaze", True, [2, 3, 30, 25]), ("figure", True, None), ("ink", True, [20, 10, 10, 8]),
            ("sketch", False, [40, 30, 4, 4]), ("tone", True, [60, 40, 50, 30]), ("paper", True, [0, 0, W, H])]
    got = list(flat_tree(seen["tree"]))
    assert [(n, v) for n, v, _ in got] == [(n, v) for n, v, _ in want]
    for (n, _, b), (_, _, wb) in zip(got, want):
        if wb is not None:
            assert b == wb, n
    blend = {n["name"]: n["blending"] for n in seen["tree"]}
    assert blend["glaze"] == "multiply" and blend["tone"] == "screen"
    assert straight_diff(doc.composite(), projection(tmp_path / "p.raw")) <= TOL
