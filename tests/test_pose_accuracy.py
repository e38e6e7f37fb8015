"""The ground-truth pose benchmark: the default configuration meets issue 8's targets.

These are accuracy properties of the geometry (no timings): posed limbs against
the same limbs drawn in the target pose (see :mod:`posecore_bench.pose`).
"""
import numpy as np
import pytest

from posecore_bench import pose as bp
from posecore.spec import DEFAULTS

DEFAULT = f"{DEFAULTS['cage_generator']}/{DEFAULTS['joint_rule']}"
CONFIGS = tuple({(DEFAULTS["cage_generator"], DEFAULTS["joint_rule"]), ("bones", "moved")})


@pytest.fixture(scope="module")
def records():
    return bp.pose_records(quick=True, configs=CONFIGS, arap=bp.have_arap())


def rows(records, config):
    return {r["case"]: r for r in records if r["config"] == config}


def test_quick_subset_covers_every_kind(records):
    names = set(rows(records, DEFAULT))
    for kind in ("elbow", "shoulder", "translate"):
        assert any(kind in n for n in names)


def test_default_limb_iou(records):
    """IoU >= 0.95 on every quick case (elbow 30/60, shoulder -40, shoulder+elbow, translate)."""
    mine = rows(records, DEFAULT)
    assert {"pose-elbow-30", "pose-elbow-60", "pose-shoulder-40"} <= set(mine)
    for case, r in mine.items():
        assert r["iou"] >= 0.95, case


def test_default_no_tears_and_straight_bands(records):
    for case, r in rows(records, DEFAULT).items():
        assert r["tear_px"] == 0, case
        assert r["band_length_pct"] <= 5.0, case
        assert r["band_width_pct"] <= 5.0, case


def test_default_beats_the_paper_configuration(records):
    mine, paper = rows(records, DEFAULT), rows(records, bp.PAPER)
    if DEFAULT == bp.PAPER:
        pytest.fail("the default is still the paper's configuration")
    for case in ("pose-elbow-60", "pose-shoulder-40"):
        assert mine[case]["iou"] > paper[case]["iou"] + 0.02, case


@pytest.mark.needs_module("igl")
def test_default_ahead_of_arap_on_every_bend(records):
    mine, arap = rows(records, DEFAULT), rows(records, "arap")
    bends = [c.name for c in bp.cases(quick=True) if c.bend]
    assert bends
    for case in bends:
        assert mine[case]["iou"] > arap[case]["iou"], case


def test_metrics_see_a_wrong_pose():
    """The unposed drawing scored against a bent target is far off (the metrics can fail)."""
    case = next(c for c in bp.cases() if c.name == "pose-elbow-60")
    image, _ = bp.draw_figure()
    m = bp.measure(case, image[..., 3] * (bp.draw_figure()[1]["arm"] >= 0.5), lambda q: np.asarray(q, float))
    assert m["iou"] < 0.8
    assert m["band_err_px"] > 20


def test_identity_pose_is_exact():
    rig = bp.posecore_rig("arm", DEFAULTS["cage_generator"], DEFAULTS["joint_rule"])
    case = bp.Case("identity", "arm", bp.ARM.copy())
    alpha, mapper = bp.posecore_result(rig, case)
    m = bp.measure(case, alpha, mapper)
    assert m["iou"] > 0.995 and m["tear_px"] == 0
    assert m["band_length_pct"] < 1e-6 and m["band_err_px"] < 1e-6
