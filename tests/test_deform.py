"""Moving bones moves the cage: natural, translate and cage modes (the paper's step 5)."""
import numpy as np
import pytest

from posecore import plugins
from posecore.data import Selection
from posecore.selection.lasso import rasterize_polygon

ARM = [[40, 100], [120, 90], [200, 100], [300, 120], [350, 130], [350, 160], [300, 150],
       [200, 140], [120, 130], [40, 140]]
BONES = np.array([[50, 120], [200, 120], [340, 145]], float)


@pytest.fixture(scope="module")
def cage():
    sel = Selection(rasterize_polygon(np.asarray(ARM, float), 300, 400))
    return plugins.get("cage_generators", "bones").build(BONES, sel)


def rotate(points, centre, deg):
    a = np.radians(deg)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    return (points - centre) @ R.T + centre


def test_unmoved_pose_keeps_the_cage(cage):
    gen = plugins.get("cage_generators", "bones")
    for mode in ("natural", "translate"):
        assert np.array_equal(gen.deform(cage, BONES, BONES.copy(), mode, "moved"), cage.vertices)


def test_translate_moves_vertices_with_their_joint_keeping_orientation(cage):
    gen = plugins.get("cage_generators", "bones")
    pose = BONES.copy()
    pose[2] += [10, -30]
    out = gen.deform(cage, BONES, pose, "translate", "moved")
    moved = cage.owners == 2
    assert np.allclose(out[moved] - cage.vertices[moved], [10, -30])
    assert np.array_equal(out[~moved], cage.vertices[~moved])


def test_natural_rebuilds_moved_joints_by_the_rule(cage):
    gen = plugins.get("cage_generators", "bones")
    # turn the forearm 60 degrees about the elbow: the hand's vertices turn with it
    pose = BONES.copy()
    pose[2] = rotate(BONES[2:3], BONES[1], 60)[0]
    out = gen.deform(cage, BONES, pose, "natural", "moved")
    tip = cage.owners == 2
    assert np.allclose(out[tip], rotate(cage.vertices[tip], BONES[1], 60), atol=1e-9)
    # the root did not move: its vertices stay put (the paper's rule)
    root = cage.owners == 0
    assert np.array_equal(out[root], cage.vertices[root])


def test_whole_chain_rotation_turns_every_moved_joint(cage):
    gen = plugins.get("cage_generators", "bones")
    pose = rotate(BONES, BONES[0], 30)
    out = gen.deform(cage, BONES, pose, "natural", "moved")
    tip = cage.owners == 2
    assert np.allclose(out[tip], rotate(cage.vertices[tip], BONES[0], 30), atol=1e-9)


def test_cage_mode_takes_the_explicit_cage(tmp_path):
    import posecore
    from posecore.spec import load_spec
    layer = np.zeros((300, 400, 4), np.float32)
    layer[110:130, 50:340] = 1.0
    spec = load_spec({"version": 1, "parts": [{"selection": [{"op": "add", "polygon": ARM}],
                                                "bones": BONES.tolist(), "pose": BONES.tolist()}]})
    rig = posecore.build_rig(layer, spec.parts[0], spec)
    target = rig.cage.vertices + [15.0, 5.0]
    posed = posecore.pose_part(rig, BONES, mode="cage", cage=target)
    assert np.array_equal(posed.cage, target)
    # a translated cage translates every point (linear precision)
    assert np.abs(posed.points - (rig.weights.points + [15.0, 5.0])).max() < 1e-9


def test_a_folding_pose_warns_and_draws_the_tip_on_top():
    import warnings
    import posecore
    from posecore.selection.lasso import rasterize_polygon
    from posecore.spec import load_spec
    cov = rasterize_polygon(np.asarray(ARM, float), 300, 400)
    layer = np.zeros((300, 400, 4), np.float32)
    layer[..., 0] = cov * (np.arange(400) < 200)       # upper arm red
    layer[..., 2] = cov * (np.arange(400) >= 200)      # forearm blue
    layer[..., 3] = cov
    fold = BONES.copy()
    fold[2] = rotate(BONES[2:3], BONES[1], 150)[0]     # forearm folded back over the upper arm
    spec = load_spec({"version": 1, "fill": "none", "parts": [{
        "selection": [{"op": "add", "polygon": ARM}], "bones": BONES.tolist(), "pose": fold.tolist()}]})
    doc = posecore.Document.single(layer)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        first = posecore.apply_spec(doc, spec)
    assert any("folds the cage over itself" in str(w.message) for w in caught)
    assert first.warnings
    again = posecore.apply_spec(doc, spec)
    assert np.array_equal(first.composite, again.composite)  # deterministic
    # the documented rule: triangles are drawn root to tip, so the tip's lie on top
    rig = first.rigs[0]
    centroids = rig.weights.points[rig.weights.triangles[rig.draw_order]].mean(axis=1)
    along = centroids @ (BONES[2] - BONES[0])
    assert along[-len(along) // 10:].mean() > along[:len(along) // 10].mean() + 100
    # where the folded part overlaps itself, the forearm's blue shows, not the red below it
    from posecore.warpers.raster import rasterize
    w = rig.weights
    posed = w.deform(first.rigs[0].pose_cage(fold, "natural"))
    counts = np.zeros((300, 400), int)
    for t in range(len(w.triangles)):
        _, hit = rasterize(posed, w.triangles, np.array([t]), np.zeros((len(posed), 1)), (0, 0, 400, 300))
        counts += hit
    overlap = (counts >= 2) & (first.composite[..., 3] > 0.9)
    assert overlap.sum() > 50
    px = first.composite[overlap]
    assert (px[:, 2] > px[:, 0]).mean() > 0.8
