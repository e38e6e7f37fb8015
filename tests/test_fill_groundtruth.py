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
def test_flat_torso_comes_back_up_to_its_covered_side(pose):
    """The arm hid the torso's whole right side: its top and bottom outlines are joined across
    the hole and the legs' outline meets the bottom one (a junction), so the torso is restored.

    Posed by the pipeline with the default fill: the root-seam rule keeps torso pixels along the
    cut with the body (``Rig.seam``) and compose does not let the filler read them as context
    (cut art: read, the torso's outline ended in a stub there and was continued the wrong way,
    body share 0.61 instead of 0.87)."""
    import posecore
    from posecore.document import Document
    case = fill_art.family(fill.TUNE_SEED, styles=("flat",), poses=(pose,))[0]
    spec = posecore.load_spec({"version": 1, "parts": [{
        "name": "arm", "selection": [{"op": "add", "polygon": case.lasso.tolist()}],
        "bones": case.bones.tolist(), "pose": case.target.tolist()}]})
    composition = posecore.apply_spec(Document.single(case.image, "float32"), spec)
    assert composition.rigs[0].seam is not None and composition.rigs[0].seam.any()  # the interplay
    _, hole, _, arm = fill.engine_hole(case)
    area = hole & (arm[..., 3] <= 1.0 / 255)
    auto = fill.quality(composition.composite, case.truth, area)
    assert auto["body"] >= 0.8 and auto["lines"] >= 0.8, auto


@pytest.mark.parametrize("style", ["textured", "pattern", "cel", "painted"])
def test_drawn_line_recall_counts_only_the_lines_the_generator_drew(style):
    """The truth scores 1 against itself on both line metrics; the drawn-line one counts a
    subset of the Canny edges (none of the textured grain's), and painted truth has none."""
    import numpy as np
    from scipy import ndimage
    case = fill_art.family(fill.TUNE_SEED, styles=(style,), poses=("lower",))[0]
    _, hole, _, arm = fill.engine_hole(case)
    area = hole & (arm[..., 3] <= 1.0 / 255)
    q = fill.quality(case.truth, case.truth, area, case.lines)
    assert q["lines"] == 1.0
    if style == "painted":
        assert case.lines is None and np.isnan(q["lines_drawn"])
        return
    assert q["lines_drawn"] == 1.0
    edges = fill.edges(case.truth) & area
    drawn = edges & (ndimage.distance_transform_edt(~case.lines) <= 2.0)
    assert 10 <= drawn.sum() <= edges.sum()
    if style == "textured":  # most of the grain's edges are not lines
        assert drawn.sum() < 0.7 * edges.sum()
