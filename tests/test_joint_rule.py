"""Joint rules: the paper's ``moved`` and the ``neighbours`` alternative, measured and tested."""
import numpy as np
import pytest

from posecore_bench import pose as bp
from posecore import load_spec
from posecore.cages import frames as fr
from posecore.spec import DEFAULTS, JOINT_RULES

SHOULDER_40 = bp.fk(bp.ARM, [40, 0, 0])
ELBOW_60 = bp.fk(bp.ARM, [0, 60, 0])
GENERATORS = ("bones", "bones-rigid")


def joint_vertices(cage, k):
    return (cage.frames == fr.JOINT) & (cage.owners == k)


@pytest.mark.parametrize("generator", GENERATORS)
def test_moved_keeps_a_fixed_root_and_shears(generator):
    rig = bp.posecore_rig("arm", generator, "moved")
    posed = rig.pose_cage(SHOULDER_40)
    root = joint_vertices(rig.cage, 0)
    assert np.abs(posed[root] - rig.cage.vertices[root]).max() < 1e-9
    # ... while the elbow's vertices turned: the shoulder region is sheared, not turned
    turned = bp.rotate_about(rig.cage.vertices, bp.ARM[0], 40)
    assert np.abs(posed[root] - turned[root]).max() > 5.0


@pytest.mark.parametrize("generator", GENERATORS)
def test_neighbours_turns_the_root_with_the_first_bone(generator):
    rig = bp.posecore_rig("arm", generator, "neighbours")
    posed = rig.pose_cage(SHOULDER_40)
    # a rotation of the whole chain about the fixed shoulder turns the whole cage
    turned = bp.rotate_about(rig.cage.vertices, bp.ARM[0], 40)
    assert np.abs(posed - turned).max() < 1e-9


def test_rebuild_masks_of_an_elbow_bend():
    cage = bp.posecore_rig("arm", "bones", "moved").cage
    moved, flags = fr.rebuild_mask(bp.ARM, ELBOW_60, cage.owners, cage.frames, "moved")
    near, _ = fr.rebuild_mask(bp.ARM, ELBOW_60, cage.owners, cage.frames, "neighbours")
    assert flags.tolist() == [False, False, True, True]
    elbow, root = joint_vertices(cage, 1), joint_vertices(cage, 0)
    assert not moved[elbow].any() and near[elbow].all()   # the elbow's frame depends on the wrist
    assert not moved[root].any() and not near[root].any()  # the shoulder's on the elbow: still
    assert np.all(moved <= near)                           # neighbours rebuilds a superset


def test_unmoved_pose_rebuilds_nothing():
    cage = bp.posecore_rig("arm", "bones-rigid", "neighbours").cage
    for rule in JOINT_RULES:
        mask, _ = fr.rebuild_mask(bp.ARM, bp.ARM, cage.owners, cage.frames, rule)
        assert not mask.any()


@pytest.fixture(scope="module")
def measured():
    cases = {"pose-shoulder-40", "pose-elbow-60"}
    recs = [r for r in bp.pose_records(quick=True, arap=False) if r["case"] in cases]
    return {(r["case"], r["config"]): r for r in recs}


@pytest.mark.parametrize("generator", GENERATORS)
def test_neighbours_measures_better(measured, generator):
    for case in ("pose-shoulder-40", "pose-elbow-60"):
        m = measured[(case, f"{generator}/moved")]
        n = measured[(case, f"{generator}/neighbours")]
        assert n["iou"] > m["iou"] + 0.01
        assert n["band_width_pct"] < m["band_width_pct"]


def test_default_rule_is_the_better_one(measured):
    gen = DEFAULTS["cage_generator"]
    best = max(JOINT_RULES, key=lambda rule: measured[("pose-shoulder-40", f"{gen}/{rule}")]["iou"])
    assert DEFAULTS["joint_rule"] == best


@pytest.mark.parametrize("rule", JOINT_RULES)
def test_spec_carries_the_rule_to_the_rig(rule):
    spec = load_spec({"version": 1, "joint_rule": rule, "cage_generator": "bones-rigid",
                      "parts": [{"selection": [{"polygon": [[0, 0], [9, 0], [9, 9]]}],
                                 "bones": [[1, 1], [5, 2]], "pose": [[1, 1], [5, 3]]}]})
    assert spec.joint_rule == rule
    assert spec.cage_generator == "bones-rigid"
