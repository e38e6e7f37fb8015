"""The ``bones-rigid`` cage generator: tight, simple, and rigid along each bone."""
import numpy as np
import pytest

from posecore_bench import pose as bp
from posecore import plugins
from posecore.cages import bones as paper
from posecore.cages import frames as fr
from posecore.cages.bones_rigid import BonesRigidCage, miter_scale, pair_positions
from posecore.data import Selection
from posecore.errors import PosecoreError
from posecore.geometry import distance_to_segments, is_simple_polygon, points_in_polygon, polygon_area

ELBOW_60 = bp.fk(bp.ARM, [0, 60, 0])


@pytest.fixture(scope="module")
def arm():
    return {g: bp.posecore_rig("arm", g, "neighbours") for g in ("bones", "bones-rigid")}


def test_registered():
    assert "bones-rigid" in plugins.registry().names("cage_generators")
    assert "bones" in plugins.registry().names("cage_generators")


def test_keeps_the_papers_vertices(arm):
    cage = arm["bones-rigid"].cage
    n = len(bp.ARM)
    paper_owners, _, _ = paper.paper_layout(n)
    assert (~cage.extra).sum() == 3 + 3 + 2 * (n - 2)
    assert np.array_equal(cage.owners[~cage.extra], paper_owners)
    assert np.all(cage.frames[~cage.extra] == fr.JOINT)
    # and adds pairs in bone frames on every bone, one each side
    pairs = cage.extra & (cage.frames == fr.BONE)
    for k in range(n - 1):
        on = pairs & (cage.owners == k)
        assert (cage.local[on, 1] > 0).sum() >= 1 and (cage.local[on, 1] < 0).sum() >= 1


def test_contains_the_selection_with_margin(arm):
    for rig in arm.values():
        cage = rig.cage.vertices
        pts = paper.selected_points(rig.selection)
        assert is_simple_polygon(cage)
        assert points_in_polygon(pts, cage).all()
        dist, _, _ = distance_to_segments(pts, cage, np.roll(cage, -1, axis=0))
        assert dist.min() >= paper.MARGIN


def test_tight_not_inflated(arm):
    rig = arm["bones-rigid"]
    cage = rig.cage
    outline = paper.selected_points(rig.selection)
    dist, _, _ = distance_to_segments(cage.vertices, outline, outline)
    pairs = cage.extra & (cage.frames == fr.BONE)
    # a pair sits its margin outside the limb, nothing more (the pairs next to the end caps
    # may be pushed a little further where the cap's antialiased fringe joins the part)
    assert np.median(dist[pairs]) <= paper.TARGET + 1.5
    assert dist[pairs].max() <= paper.TARGET + 3.5
    # every vertex stays near the selection (end caps need a little push-out)
    assert dist.max() <= 16.0
    area = (rig.selection.coverage > 0).sum()
    assert abs(polygon_area(cage.vertices)) <= 1.5 * area


def test_pairs_ride_their_bone_in_natural_mode(arm):
    rig = arm["bones-rigid"]
    posed = rig.pose_cage(ELBOW_60, "natural")
    pairs = rig.cage.extra & (rig.cage.frames == fr.BONE)
    fore = pairs & (rig.cage.owners >= 1)
    upper = pairs & (rig.cage.owners == 0)
    want = bp.rotate_about(rig.cage.vertices[fore], bp.ARM[1], 60)
    assert np.abs(posed[fore] - want).max() < 1e-9
    assert np.abs(posed[upper] - rig.cage.vertices[upper]).max() < 1e-9


def test_bones_stay_straight_away_from_the_joint(arm):
    """Mesh points of the forearm's middle move rigidly with it; the paper's cage bends them."""
    dev = {}
    e = bp.ARM[1]
    for name, rig in arm.items():
        pts = rig.weights.points
        posed = rig.weights.deform(rig.pose_cage(ELBOW_60, "natural"))
        s = pts[:, 0] - e[0]
        mid = (s > 1.5 * 11) & (s < 75 - 1.5 * 11) & (np.abs(pts[:, 1] - e[1]) < 11)
        dev[name] = np.linalg.norm(posed[mid] - bp.rotate_about(pts[mid], e, 60), axis=1).max()
    assert dev["bones-rigid"] < 2.0
    assert dev["bones"] > 3.0


def test_rigid_motion_of_the_chain_moves_the_cage_rigidly(arm):
    rig = arm["bones-rigid"]
    c = np.array([150.0, 180.0])
    pose = bp.rotate_about(bp.ARM, c, 25.0) + [7.0, -3.0]
    for rule in ("moved", "neighbours"):
        posed = rig.generator.deform(rig.cage, rig.bones, pose, "natural", joint_rule=rule)
        want = bp.rotate_about(rig.cage.vertices, c, 25.0) + [7.0, -3.0]
        assert np.abs(posed - want).max() < 1e-9


def test_translate_mode(arm):
    rig = arm["bones-rigid"]
    d = np.array([5.0, -4.0])
    posed = rig.pose_cage(bp.ARM + d, "translate")
    assert np.abs(posed - (rig.cage.vertices + d)).max() < 1e-9
    # moving the hand only: forearm pairs move by the blend of elbow (still) and wrist
    pose = bp.ARM.copy()
    pose[2:] += d
    posed = rig.pose_cage(pose, "translate")
    fore = rig.cage.extra & (rig.cage.frames == fr.BONE) & (rig.cage.owners == 1)
    frac = rig.cage.local[fore, 0]
    assert np.allclose(posed[fore] - rig.cage.vertices[fore], frac[:, None] * d, atol=1e-9)
    assert 0 < frac.min() and frac.max() < 1


def test_miter_keeps_joint_thickness():
    rest = bp.ARM
    assert np.allclose(miter_scale(rest, rest), 1.0)
    s = miter_scale(rest, bp.fk(rest, [0, 90, 0]))
    assert s[0] == s[-1] == 1.0
    assert 1.3 < s[1] <= 1.5   # ~1 / cos(45 deg) for a right-angle elbow
    assert s[2] == pytest.approx(1.0)  # the wrist did not bend


def test_pair_positions():
    s = pair_positions(100.0, 15.0, 20.0, 12.0)
    assert s[0] == pytest.approx(15.0) and s[-1] == pytest.approx(80.0)
    assert np.all(np.diff(s) > 0) and np.diff(s).max() <= 12.0 + 1e-9
    assert pair_positions(30.0, 15.0, 15.0, 10.0).tolist() == [15.0]
    assert pair_positions(34.0, 15.0, 15.0, 10.0).tolist() == [17.0]
    assert pair_positions(20.0, 15.0, 15.0, 10.0).size == 0


def test_empty_selection_is_refused():
    # checked once, before any cage generator runs (posecore.pipeline.build_rig)
    from posecore import build_rig, load_spec
    chain = [list(map(float, j)) for j in bp.ARM]
    spec = load_spec({"version": 1, "cage_generator": "bones-rigid", "parts": [
        {"selection": [{"op": "add", "alpha": 0.5}], "bones": chain, "pose": chain}]})
    with pytest.raises(PosecoreError, match="empty"):
        build_rig(np.zeros((*bp.CANVAS, 4), np.float32), spec.parts[0], spec,
                  selection=Selection(np.zeros(bp.CANVAS, np.float32)))
