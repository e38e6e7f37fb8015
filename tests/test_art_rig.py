"""The art inside a selection, not the lasso, shapes the rig; cut-off pieces and the root seam (issue 11)."""
import numpy as np
import pytest

from posecore.data import Patch, Selection
from posecore.document import place
from posecore.pipeline import build_rig, pose_part
from posecore.selection import capture_severed, leave_root_seam
from posecore.selection.lasso import rasterize_polygon
from posecore.spec import PartSpec, Spec
from posecore_bench import pose_family as pf

BONES = np.array([[40.0, 60.0], [110.0, 60.0], [175.0, 60.0], [200.0, 60.0]])


def arm_layer(shape=(120, 240)):
    """A banded capsule arm on a transparent layer (premultiplied)."""
    fig = pf.Figure(name="t", limb="arm", joints=BONES, radii=np.array([12.0, 10.0, 6.0]), outline=2.0,
                    fill="striped", colours=np.array([[0.8, 0.3, 0.2], [0.2, 0.4, 0.8], [0.9, 0.8, 0.7]]),
                    cuff=True, phase=np.zeros(4))
    return pf.draw_limb(fig, BONES, shape).astype(np.float32)


def box_lasso(margin, root_margin):
    (x0, y), (x1, _) = BONES[0], BONES[-1]
    return np.array([[x0 - root_margin, y - margin], [x1 + margin, y - margin],
                     [x1 + margin, y + margin], [x0 - root_margin, y + margin]])


def posed(layer, polygon, pose, generator="bones-rigid", rule="neighbours"):
    bones = tuple(map(tuple, BONES))
    part = PartSpec(name="arm", selection=(), bones=bones, pose=bones)
    spec = Spec(parts=(part,), cage_generator=generator, joint_rule=rule)
    rig = build_rig(layer, part, spec, selection=Selection(rasterize_polygon(polygon, *layer.shape[:2])))
    p = pose_part(rig, pose, canvas=layer.shape[:2]).patch
    return rig, place(p.pixels, p.x, p.y, layer.shape[1], layer.shape[0])


@pytest.mark.parametrize("generator,rule", [("bones-rigid", "neighbours"), ("bones", "moved")])
def test_empty_background_inside_a_lasso_changes_nothing(generator, rule):
    layer = arm_layer()
    pose = pf.fk(BONES, [0, 60, 0])
    tight, out_tight = posed(layer, box_lasso(18, 18), pose, generator, rule)
    loose, out_loose = posed(layer, box_lasso(45, 30), pose, generator, rule)
    assert np.allclose(tight.cage.vertices, loose.cage.vertices)
    assert np.allclose(out_tight, out_loose, atol=1e-6)


def test_a_one_pixel_edge_strip_along_the_lasso_is_not_captured_but_a_cut_fingertip_is():
    layer = np.zeros((100, 220, 4), np.float32)
    layer[20:80, 0:60] = 1.0                  # the body
    layer[45:55, 60:170] = 1.0                # the arm
    layer[47:53, 170:180] = 1.0               # a fingertip the lasso misses
    cov = rasterize_polygon(np.array([[30.0, 30.0], [168.0, 30.0], [168.0, 70.0], [30.0, 70.0]]), 100, 220)
    cov[20:80, 29] = 0.0                      # the lasso ran along inside the body's left edge ...
    layer[20:80, 29] = 0.4                    # ... and left a 1 px antialiased strip of it outside
    layer[20:80, 28] = 0.0                    # (cut off from the rest of the body)
    out = capture_severed(layer, cov)
    assert out[50, 175] == 1.0                # the fingertip joins the part
    assert not out[20:80, 29].any()           # the strip of the body's edge stays
    assert out[50, 10] == 0.0


def test_a_strip_two_pixels_deep_and_long_stays_too():
    layer = np.zeros((100, 220, 4), np.float32)
    layer[45:55, 60:170] = 1.0
    layer[30:70, 166:168] = 0.8               # another part's edge beside the lasso's end
    cov = rasterize_polygon(np.array([[50.0, 30.0], [166.0, 30.0], [166.0, 70.0], [50.0, 70.0]]), 100, 220)
    out = capture_severed(layer, cov)
    assert not out[30:70, 166:168].any()


def test_the_root_seam_stays_with_the_body_only_at_the_root():
    layer = np.zeros((100, 240, 4), np.float32)
    layer[10:90, 0:60] = 1.0                  # the body
    layer[50:70, 40:230] = 1.0                # an arm from the body's edge, then lying on a second body part
    layer[40:80, 150:200] = 1.0
    bones = np.array([[55.0, 60.0], [120.0, 60.0], [190.0, 60.0], [225.0, 60.0]])
    cov = rasterize_polygon(np.array([[30.0, 45.0], [232.0, 45.0], [232.0, 75.0], [30.0, 75.0]]), 100, 240)
    out = leave_root_seam(layer, cov, bones)
    assert out[60, 31] == 0.0 and out[60, 33] == 0.0     # within the band of the body at the root
    assert out[60, 37] == 1.0                            # beyond it
    assert out[47, 170] == 1.0                           # the arm over the second part keeps its edge
    assert np.array_equal(out[cov == 0], cov[cov == 0])


def test_quick_family_defaults_hold_every_lasso_without_tears_or_seams():
    records = pf.family_records(pf.TUNE_SEED, quick=True, arap=False)
    mine = [r for r in records if r["config"] == "default"]
    assert len(mine) == 9
    assert all(r["tear_px"] == 0 and r["seam_px"] == 0 for r in mine), [(r["case"], r["seam_px"]) for r in mine]
    row = next(r for r in pf.summary(records) if r["config"] == "default")
    assert row["lasso_spread_max"] <= 0.02
    assert row["iou_min"] >= 0.92


def test_identity_pose_is_exact_with_a_lasso_cutting_into_the_torso():
    import posecore
    from posecore.document import Document
    fig, lassos, _ = pf.family(pf.TUNE_SEED, quick=True)[0]
    image, _, _ = pf.draw(fig, fig.joints)
    bones = [list(map(float, j)) for j in fig.joints]
    spec = posecore.load_spec({"version": 1, "fill": "none", "parts": [
        {"name": "arm", "selection": [{"op": "add", "polygon": lassos[2][1].tolist()}], "bones": bones,
         "pose": bones}]})
    doc = Document.single(image, "float32")
    out = posecore.apply_spec(doc, spec).composite
    assert np.abs(out - np.clip(image, 0, 1)).max() <= 1e-6   # float rounding of the blend only


def test_the_antialiased_blend_of_the_bodys_outline_and_fill_stays_with_the_body_at_the_root():
    # a body with a 3 px dark outline whose inner edge is a 1 px blend of outline and fill; where
    # the lasso's side crosses the outline the blend turns (as round a corner): below the cut no
    # pixel the lasso left has its colour
    layer = np.zeros((100, 240, 4), np.float32)
    fill, ink = np.array([0.72, 0.70, 0.60]), np.array([0.12, 0.10, 0.10])
    layer[10:90, 0:60, :3], layer[10:90, 0:60, 3] = fill, 1.0
    layer[10:90, 57:60, :3] = ink
    layer[10:30, 56, :3] = 0.8 * fill + 0.2 * ink
    layer[30:90, 56, :3] = 0.5 * fill + 0.5 * ink
    layer[50:70, 60:230, :3], layer[50:70, 60:230, 3] = [0.2, 0.4, 0.8], 1.0
    bones = np.array([[62.0, 60.0], [120.0, 60.0], [190.0, 60.0], [225.0, 60.0]])
    cov = rasterize_polygon(np.array([[40.0, 30.0], [232.0, 30.0], [232.0, 85.0], [40.0, 85.0]]), 100, 240)
    out = leave_root_seam(layer, cov, bones)
    assert (out[30:35, 52:60] == 0).all()        # fill, blend and outline by the cut: the body's
    assert (out[50:70, 61:80] == 1).all()        # the arm travels


def test_the_lasso_lines_own_pixels_are_the_bodys_where_it_leaves_the_body_at_a_corner():
    """Seed 2's ``arm6`` (a report-seed case): the wide lasso leaves the torso through its rounded
    top corner; the outline pixels there lay more than the band from any pixel the lasso missed
    wholly, but within 3 px of its line."""
    from scipy import ndimage
    from posecore.spec import DEFAULTS
    fig, lassos, cases = pf.family(pf.REPORT_SEED)[6]
    assert fig.name == "arm6"
    image, limb, torso = pf.draw(fig, fig.joints)
    polygon = dict(lassos)["wide"]
    inside = rasterize_polygon(polygon, *pf.CANVAS) >= 0.5
    line = ~inside & (ndimage.distance_transform_edt(~inside) <= 1.0) & (torso[..., 3] >= 0.5)
    near = ndimage.distance_transform_edt(~line) <= pf.SEAM_REACH
    body = (torso[..., 3] >= 0.5) & (limb[..., 3] < 0.5)
    run, cov = pf.posecore_method(image, limb, fig, polygon, DEFAULTS["cage_generator"], DEFAULTS["joint_rule"])
    for case in cases:
        _, part_a = run(case)
        assert pf.seam_pixels(body, near, part_a, image[..., 3] * (1 - cov)) == 0, case.name
