"""Layered output keeps the pose re-editable: posing A->B->C equals posing A->C."""
import json

import numpy as np

import posecore

from helpers import SAMPLES


def spec_with_pose(pose_scale):
    spec = json.loads((SAMPLES / "man_01.pose.json").read_text())
    part = spec["parts"][0]
    rest = np.array(part["bones"])
    target = np.array(part["pose"])
    part["pose"] = (rest + pose_scale * (target - rest)).tolist()
    return spec


def test_layered_output_has_the_documented_stack(tmp_path):
    out = tmp_path / "b.ora"
    doc = posecore.read_document(SAMPLES / "man_01.png")
    result = posecore.apply_spec(doc, posecore.load_spec(spec_with_pose(1.0)))
    posecore.write_document(out, result.document)
    back = posecore.read_document(out)
    layers = [(l.name, visible) for l, _, _, visible in back.layers()]
    assert layers == [("left arm", True), ("man_01 (filled)", True), ("man_01", False)]
    # the untouched original is kept bit for bit (8-bit round trip)
    original = back.find_layer("man_01")
    assert np.abs(back.canvas_pixels(original) - doc.composite()).max() < 1e-6
    # the stack flattens to the flat result
    assert np.abs(back.composite() - result.composite).max() <= 1.5 / 255
    record = json.loads(back.attachments[posecore.pipeline.RIG_ATTACHMENT])
    assert record["posecore"] == posecore.__version__
    assert record["spec"]["parts"][0]["name"] == "left arm"
    assert len(record["rest_cages"][0]) == len(result.rigs[0].cage.vertices)


def test_posing_a_then_b_then_c_equals_posing_a_then_c(tmp_path):
    doc = posecore.read_document(SAMPLES / "man_01.png")
    b, c = posecore.load_spec(spec_with_pose(0.5)), posecore.load_spec(spec_with_pose(1.0))
    posecore.write_document(tmp_path / "b.ora", posecore.apply_spec(doc, b).document)
    from_b = posecore.apply_spec(posecore.read_document(tmp_path / "b.ora"), c)
    direct = posecore.apply_spec(doc, c)
    assert np.abs(from_b.composite - direct.composite).max() <= 1 / 255
    names = [l.name for l, *_ in from_b.document.layers()]
    assert names == ["left arm", "man_01 (filled)", "man_01"]  # no layers pile up
