"""The repo's copies of the shared samples, end to end: hole-free, identity, forward vs mesh."""
import dataclasses

import numpy as np
import pytest
from scipy import ndimage

import posecore
from posecore.document import Document
from posecore.selection import select

from helpers import SAMPLES

NAMES = ["kid_01", "man_01"]


def load(name):
    return (posecore.read_document(SAMPLES / f"{name}.png"),
            posecore.load_spec(SAMPLES / f"{name}.pose.json"))


def enclosed_transparent(pixels, threshold=0.5):
    """Transparent pixels in regions that do not reach the image border (holes)."""
    clear = pixels[..., 3] < threshold
    labels, n = ndimage.label(clear)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    enclosed = clear & ~np.isin(labels, border)
    return int(enclosed.sum())


def parts_only(doc, spec):
    """The sample reduced to its parts: every pixel outside the selections transparent."""
    layer = doc.composite()
    keep = np.zeros(layer.shape[:2], bool)
    for part in spec.parts:
        keep |= select(layer, part.selection).coverage > 0
    return Document.single(layer * keep[..., None], doc.pixel_format)


@pytest.mark.parametrize("name", NAMES)
def test_runs_end_to_end_and_moves_the_part(name):
    doc, spec = load(name)
    result = posecore.apply_spec(doc, spec)
    assert result.composite.shape == (doc.height, doc.width, 4)
    assert np.isfinite(result.composite).all()
    changed = np.abs(result.composite - doc.composite()).max(axis=2) > 0.1
    assert changed.sum() > 2000  # the arm really moved
    assert [l.name for l in result.parts] == [p.name for p in spec.parts]


@pytest.mark.parametrize("name", NAMES)
def test_pose_equal_to_bones_reproduces_the_input(name):
    doc, spec = load(name)
    identity = spec.with_poses([p.bones for p in spec.parts])
    result = posecore.apply_spec(doc, identity)
    err = np.abs(result.composite - doc.composite()).max()
    assert err <= 1 / 255, err * 255
    # the layered result flattens to the same picture
    assert np.abs(result.document.composite() - doc.composite()).max() <= 1 / 255


@pytest.mark.parametrize("name", NAMES)
def test_mesh_warper_is_hole_free_and_forward_is_not(name, capsys):
    doc, spec = load(name)
    parts = parts_only(doc, spec)
    before = enclosed_transparent(parts.composite())
    none = dataclasses.replace(spec, fill="none")
    mesh = posecore.apply_spec(parts, none).composite
    forward = posecore.apply_spec(parts, dataclasses.replace(none, warper="forward")).composite
    holes_mesh = enclosed_transparent(mesh)
    holes_forward = enclosed_transparent(forward)
    with capsys.disabled():
        print(f"\n{name}: enclosed transparent pixels: input {before}, mesh {holes_mesh}, forward {holes_forward}")
    assert holes_mesh <= before
    assert holes_forward > before + 20


def test_rigs_are_reused_for_cheap_re_posing():
    doc, spec = load("man_01")
    first = posecore.apply_spec(doc, spec)
    again = posecore.apply_spec(doc, spec, rigs=first.rigs)
    assert np.array_equal(first.composite, again.composite)
    # pose_part on the rig gives the part layer of apply_spec
    rig = first.rigs[0]
    posed = posecore.pose_part(rig, spec.parts[0].pose, spec.parts[0].mode,
                               canvas=(doc.height, doc.width))
    assert np.array_equal(posed.patch.pixels, first.parts[0].pixels)
