"""The default fill against ground truth: figures drawn with and without the arm
(``posecore_bench.fill_art``, tuning seed), holes from the engine's own pose.

The full family, every baseline and the reported seed are in benchmarks/fill/README.md;
these are a few of the tuning seed's cases, to catch regressions.
"""
from __future__ import annotations

import pytest

from posecore import plugins
from posecore_bench import fill, fill_art

CASES = [("cel", "elbow"), ("flat", "shoulder+elbow"), ("pattern", "shoulder+elbow"), ("cel", "lower")]


def scores(style, pose, methods):
    case = fill_art.family(fill.TUNE_SEED, styles=(style,), poses=(pose,))[0]
    remaining, hole, avoid, arm = fill.engine_hole(case)
    area = hole & (arm[..., 3] <= 1.0 / 255)
    assert area.sum() > 500
    out = {}
    for name in methods:
        fn = fill.biharmonic_fill if name == "inpaint-biharmonic" else plugins.get("hole_fillers", name).fill
        out[name] = fill.quality(fn(remaining.copy(), hole.copy(), avoid.copy()), case.truth, area)
    return out


@pytest.mark.parametrize("style,pose", CASES)
def test_default_fill_restores_more_than_the_baselines(style, pose):
    s = scores(style, pose, ["auto", "diffusion", "inpaint-biharmonic", "opencv-telea"])
    auto = s.pop("auto")
    assert auto["restored"] >= 0.65, auto
    for name, other in s.items():
        assert auto["restored"] > other["restored"] + 0.05, (name, auto, other)
        assert auto["lines"] > other["lines"], (name, auto, other)


def test_cel_shading_and_outline_come_back_where_the_forearm_was():
    auto = scores("cel", "elbow", ["auto"])["auto"]
    assert auto["restored"] >= 0.9 and auto["lines"] >= 0.9 and auto["ssim"] >= 0.9, auto


@pytest.mark.parametrize("pose", ["raise", "lower"])
def test_flat_torso_comes_back_up_to_its_covered_side(pose, monkeypatch):
    """The arm hid the torso's whole right side: its top and bottom outlines are joined across
    the hole and the legs' outline meets the bottom one (a junction), so the torso is restored.

    The filler's own property, on the hole the lasso leaves: the root-seam rule of the selection
    stage (which keeps torso-coloured pixels along the cut with the body) makes this hole end in
    a strip the filler does not pair yet (body share 0.61 instead of 0.87 here: an open point of
    the fill and pose-quality issues, measured in the fill benchmark)."""
    import posecore.pipeline
    monkeypatch.setattr(posecore.pipeline, "leave_root_seam", lambda layer, coverage, bones, **_: coverage)
    auto = scores("flat", pose, ["auto"])["auto"]
    assert auto["body"] >= 0.8 and auto["lines"] >= 0.8, auto
