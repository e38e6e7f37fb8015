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
        assert np.array_equal(gen.deform(cage, BONES, BONES.copy(), mode), cage.vertices)


def test_translate_moves_vertices_with_their_joint_keeping_orientation(cage):
    gen = plugins.get("cage_generators", "bones")
    pose = BONES.copy()
    pose[2] += [10, -30]
    out = gen.deform(cage, BONES, pose, "translate")
    moved = cage.owners == 2
    assert np.allclose(out[moved] - cage.vertices[moved], [10, -30])
    assert np.array_equal(out[~moved], cage.vertices[~moved])


def test_natural_rebuilds_moved_joints_by_the_rule(cage):
    gen = plugins.get("cage_generators", "bones")
    # turn the forearm 60 degrees about the elbow: the hand's vertices turn with it
    pose = BONES.copy()
    pose[2] = rotate(BONES[2:3], BONES[1], 60)[0]
    out = gen.deform(cage, BONES, pose, "natural")
    tip = cage.owners == 2
    assert np.allclose(out[tip], rotate(cage.vertices[tip], BONES[1], 60), atol=1e-9)
    # the root did not move: its vertices stay put (the paper's rule)
    root = cage.owners == 0
    assert np.array_equal(out[root], cage.vertices[root])


def test_whole_chain_rotation_turns_every_moved_joint(cage):
    gen = plugins.get("cage_generators", "bones")
    pose = rotate(BONES, BONES[0], 30)
    out = gen.deform(cage, BONES, pose, "natural")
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
