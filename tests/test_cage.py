"""The ``bones`` cage generator: the guarantees of the paper's step 3."""
import numpy as np
import pytest

from posecore import plugins
from posecore.data import Selection
from posecore.errors import PosecoreError
from posecore.geometry import distance_to_segments, is_simple_polygon, points_in_polygon
from posecore.selection.lasso import rasterize_polygon

H, W = 240, 400


def lasso(poly):
    return Selection(rasterize_polygon(np.asarray(poly, float), H, W))


def selected_centres(sel):
    ys, xs = np.nonzero(sel.coverage > 0)
    return np.column_stack([xs + 0.5, ys + 0.5])


def margin(cage, sel):
    pts = selected_centres(sel)
    d, _, _ = distance_to_segments(pts, cage.vertices, np.roll(cage.vertices, -1, axis=0))
    inside = points_in_polygon(pts, cage.vertices)
    return np.where(inside, d, -d).min()


ARM = [[40, 100], [120, 90], [200, 100], [300, 120], [350, 130], [350, 160], [300, 150],
       [200, 140], [120, 130], [40, 140]]
CHAINS = {
    2: [[50, 120], [340, 145]],
    3: [[50, 120], [200, 120], [340, 145]],
    4: [[50, 120], [120, 110], [200, 120], [340, 145]],
    5: [[50, 120], [120, 110], [200, 120], [280, 135], [340, 145]],
}


@pytest.mark.parametrize("n", sorted(CHAINS))
def test_paper_vertex_count_simple_and_margin(n):
    sel = lasso(ARM)
    cage = plugins.get("cage_generators", "bones").build(np.array(CHAINS[n], float), sel)
    assert len(cage.vertices) == 3 + 3 + 2 * (n - 2) + cage.extra.sum()
    assert cage.extra.sum() == 0
    assert is_simple_polygon(cage.vertices)
    assert margin(cage, sel) >= 2.0


def test_each_vertex_records_its_joint_and_offset():
    bones = np.array(CHAINS[4], float)
    cage = plugins.get("cage_generators", "bones").build(bones, lasso(ARM))
    from posecore.cages import frames
    # rebuilding from the records gives the vertices back
    assert np.abs(frames.place(bones, cage.owners, cage.frames, cage.local) - cage.vertices).max() < 1e-9
    # the paper's layout: each chain end owns 3 vertices, each inner joint 2
    counts = np.bincount(cage.owners[cage.frames == 0], minlength=4)
    assert counts.tolist() == [3, 2, 2, 3]
    # inner-joint vertices lie on the line through the joint perpendicular to B(k-1)-B(k+1)
    for k in (1, 2):
        t = bones[k + 1] - bones[k - 1]
        for v in cage.vertices[(cage.owners == k) & (cage.frames == 0)]:
            assert abs((v - bones[k]) @ t) < 1e-6 * np.linalg.norm(t) * np.linalg.norm(v - bones[k])
    # end vertices: one on the extension of the end bone beyond the end point
    tip = cage.vertices[(cage.owners == 3) & (cage.local[:, 0] > 0)]
    d = bones[3] - bones[2]
    e = tip[0] - bones[3]
    assert abs(d[0] * e[1] - d[1] * e[0]) < 1e-6 * np.linalg.norm(d) * np.linalg.norm(e) and d @ e > 0


def test_offsets_are_tight_not_inflated():
    sel = lasso(ARM)
    cage = plugins.get("cage_generators", "bones").build(np.array(CHAINS[3], float), sel)
    # the cage hugs the limb: little more area than the selection's own convex hull
    from scipy.spatial import ConvexHull
    from posecore.geometry import polygon_area
    hull = ConvexHull(selected_centres(sel)).volume
    ratio = abs(polygon_area(cage.vertices)) / hull
    assert 1.0 < ratio < 1.5, ratio


def test_wide_sleeve_between_joints_is_pushed_out():
    # a bulge between two joints that the joint vertices alone would cut
    sleeve = [[40, 100], [150, 100], [190, 40], [230, 100], [350, 110], [350, 150], [40, 140]]
    sel = lasso(sleeve)
    cage = plugins.get("cage_generators", "bones").build(np.array([[50, 120], [340, 130]], float), sel)
    assert is_simple_polygon(cage.vertices)
    assert margin(cage, sel) >= 2.0


def test_selection_touching_the_border_is_fine():
    sel = lasso([[-20, 100], [200, 100], [200, 140], [-20, 140]])
    cage = plugins.get("cage_generators", "bones").build(np.array([[5, 120], [190, 120]], float), sel)
    assert margin(cage, sel) >= 2.0


def test_empty_selection_is_a_clear_error():
    # checked once, before any cage generator runs (posecore.pipeline.build_rig)
    from posecore import build_rig, load_spec
    spec = load_spec({"version": 1, "cage_generator": "bones", "parts": [
        {"selection": [{"op": "add", "alpha": 0.5}], "bones": CHAINS[2], "pose": CHAINS[2]}]})
    with pytest.raises(PosecoreError, match="empty"):
        build_rig(np.zeros((H, W, 4), np.float32), spec.parts[0], spec,
                  selection=Selection(np.zeros((H, W), np.float32)))


def test_no_valid_cage_says_why():
    # the chain doubles back through itself: no simple polygon follows it
    sel = lasso(ARM)
    bones = np.array([[50, 120], [340, 145], [60, 125]], float)
    with pytest.raises(PosecoreError, match="cage"):
        plugins.get("cage_generators", "bones").build(bones, sel)
