"""Posing a named layer of a layered file (PSD, ORA): the rest of the document stays."""

import numpy as np

import posecore
from posecore.document import Document, Group, Layer

from psd_samples import psd_encode

BONES = [[20.0, 40.0], [100.0, 40.0]]
POSE = [[20.0, 40.0], [80.0, 80.0]]  # the bar turns down about its root


def bar(h=100, w=140):
    px = np.zeros((h, w, 4), np.uint8)
    px[34:46, 15:105] = (200, 40, 40, 255)
    return px


def spec(layer):
    return posecore.load_spec({"version": 1, "fill": "none", "parts": [{
        "name": "bar", "layer": layer, "bones": BONES, "pose": POSE,
        "selection": [{"op": "add", "polygon": [[12, 30], [110, 30], [110, 50], [12, 50]]}]}]})


def test_a_named_psd_layer_is_posed_and_the_rest_recomposited(tmp_path):
    arm = bar()
    paper = np.full((100, 140, 4), 255, np.uint8)
    paper[..., 2] = 200                                   # a beige-ish opaque paper
    composite = paper.copy()
    composite[34:46, 15:105] = arm[34:46, 15:105]
    src = tmp_path / "art.psd"
    src.write_bytes(psd_encode(140, 100, composite, [("paper", 0, 0, paper), ("arm", 0, 0, arm)]))
    doc = posecore.read_document(src)
    result = posecore.apply_spec(doc, spec("arm"))
    assert not result.warnings
    names = [(l.name, v) for l, _, _, v in result.document.layers()]
    assert names == [("bar", True), ("arm (filled)", True), ("arm", False), ("paper", True)]
    out = result.composite
    beige = np.array([1, 1, 200 / 255, 1], np.float32)
    np.testing.assert_allclose(out[40, 95], beige, atol=1e-6)   # the paper shows where the bar was
    np.testing.assert_allclose(out[5, 5], beige, atol=1e-6)     # the backdrop is kept
    assert out[70, 70, 0] > 0.7 and out[70, 70, 2] < 0.5        # the bar turned over the paper
    np.testing.assert_array_equal(result.document.find_layer("paper").pixels, doc.find_layer("paper").pixels)


def test_a_named_visible_ora_layer_poses_only_that_layer(tmp_path):
    ink = bar().astype(np.float32) / 255
    ink[..., :3] *= ink[..., 3:]
    paper = np.zeros((100, 140, 4), np.float32)
    paper[..., 1:] = 1.0  # cyan paper under it
    doc = Document(140, 100, Group(children=(Layer("ink", ink), Layer("paper", paper))))
    posecore.write_document(tmp_path / "in.ora", doc)
    result = posecore.apply_spec(posecore.read_document(tmp_path / "in.ora"), spec("ink"))
    names = [(l.name, v) for l, _, _, v in result.document.layers()]
    assert names == [("bar", True), ("ink (filled)", True), ("ink", False), ("paper", True)]
    out = result.composite
    assert np.allclose(out[40, 95], [0, 1, 1, 1], atol=1e-6)    # the paper shows where the bar was
    assert out[70, 70, 0] > 0.7 and out[70, 70, 1] < 0.3       # the bar turned over the paper
