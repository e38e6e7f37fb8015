"""Clean edges on the repo's samples: the soft edge travels, nothing stays behind, no seam.

Each sample is posed by its own spec (default cage generator and joint rule).
"""
import json
from pathlib import Path

import numpy as np
import pytest
from scipy import ndimage

import posecore
from posecore.document import place
from posecore.pipeline import VACATED, apply_spec

SAMPLES = Path(__file__).resolve().parents[1] / "posecore" / "samples"

NAMES = ("kid_01", "man_01")


def pose_sample(name, fill):
    doc = posecore.read_document(SAMPLES / f"{name}.png")
    raw = json.loads((SAMPLES / f"{name}.pose.json").read_text())
    raw["fill"] = fill
    comp = apply_spec(doc, posecore.load_spec(raw))
    layer = doc.canvas_pixels(doc.top_visible_layer())
    h, w = layer.shape[:2]
    parts = []
    remaining = layer.copy()
    for rig, lay in zip(comp.rigs, comp.parts):
        cov = rig.selection.coverage
        parts.append({"rig": rig, "cov": cov, "rest_alpha": remaining[..., 3] * cov,
                      "rest": remaining * cov[..., None],
                      "posed": place(lay.pixels, lay.x, lay.y, w, h)})
        remaining = remaining * (1.0 - cov[..., None])
    return {"layer": layer, "remaining": remaining, "composite": comp.composite, "parts": parts}


@pytest.fixture(scope="module", params=NAMES)
def posed(request):
    return {fill: pose_sample(request.param, fill) for fill in ("none", "auto")}


def left_behind(res, part):
    """Rest footprint of the part (rest alpha above the vacated threshold) away from every posed part."""
    covered = np.zeros(res["layer"].shape[:2], bool)
    for p in res["parts"]:
        covered |= p["posed"][..., 3] > 0
    return (part["rest_alpha"] > VACATED) & ~ndimage.binary_dilation(covered, iterations=1)


def test_vacated_footprint_is_cleared(posed):
    """With fill 'none' nothing of the part stays where it was: the footprint left behind is transparent."""
    res = posed["none"]
    for part in res["parts"]:
        behind = left_behind(res, part)
        assert behind.sum() > 100   # the pose really moved the part away
        assert res["composite"][behind].max() == 0.0


def test_no_partial_copy_left_with_the_default_fill(posed):
    """The filler replaces the footprint left behind: no pixel keeps the part's partial remnant."""
    res = posed["auto"]
    for part in res["parts"]:
        behind = left_behind(res, part) & (part["cov"] < 1.0) & (res["remaining"][..., 3] > 1 / 255)
        if not behind.any():
            continue
        diff = np.abs(res["composite"][behind] - res["remaining"][behind]).max(axis=1)
        kept = (diff < 1e-4) & (res["remaining"][behind][:, 3] < 0.99)
        assert kept.sum() == 0


def test_soft_edge_travels_with_the_part(posed):
    for part in posed["auto"]["parts"]:
        rest_a, posed_a = part["rest_alpha"], part["posed"][..., 3]
        soft_rest = ((rest_a > 0.05) & (rest_a < 0.95)).sum()
        soft_posed = ((posed_a > 0.05) & (posed_a < 0.95)).sum()
        assert soft_posed >= 0.6 * soft_rest          # still antialiased, not thresholded
        assert 0.85 <= posed_a.sum() / rest_a.sum() <= 1.2   # and the part's whole coverage came along


def test_no_seam_where_the_part_meets_the_body(posed):
    """Inside the opaque body around the root joint the composite stays opaque (default fill)."""
    res = posed["auto"]
    a = res["layer"][..., 3]
    h, w = a.shape
    ys, xs = np.mgrid[0:h, 0:w]
    interior = ndimage.distance_transform_edt(a >= 0.99) > 3
    for part in res["parts"]:
        cov = part["cov"]
        body = (cov == 0) & (a >= 0.99)
        root = part["rig"].bones[0]
        seam = (cov > 0) & interior & ndimage.binary_dilation(body, iterations=2) & \
            (np.hypot(xs + 0.5 - root[0], ys + 0.5 - root[1]) < 40)
        assert seam.sum() > 20     # the selection does cut across the body there
        assert res["composite"][..., 3][seam].min() >= 0.98


def test_no_outline_left_just_outside_the_selection(posed):
    """Within 2 px outside the rest footprint, away from the posed part and the body, no faint outline remains."""
    res = posed["none"]
    c = res["composite"]
    covered = np.zeros(c.shape[:2], bool)
    for p in res["parts"]:
        covered |= p["posed"][..., 3] > 0
    body = ndimage.binary_dilation(c[..., 3] >= 0.99, iterations=2)
    for part in res["parts"]:
        ring = ndimage.binary_dilation(part["rest_alpha"] > 0, iterations=2) & \
            ~ndimage.binary_dilation(covered, iterations=2)
        ghost = ring & (c[..., 3] > 1 / 255) & (c[..., 3] < 0.99) & ~body
        assert ghost.sum() == 0
