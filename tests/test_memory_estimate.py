"""The memory budget's estimate against the measured peak of real CLI poses.

:func:`posecore.limits.estimate_peak_bytes` counts what a job adds beyond what posecore needs
to run at all; the test measures that as the peak RSS of a child ``posecore pose`` minus the
peak of posing a tiny image, for the sample on its own canvas (0.9 MP) and on a 4096 x 4096
canvas (16.8 MP): the estimate must bound it, and not by much (the budget would refuse jobs
that fit).
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from posecore_bench.canvas import _kid, make_case
from test_reliability import GOOD, bar_pixels, peak_of_cli, write_png, write_spec

import posecore
from posecore.limits import MB, Limits, estimate_peak_bytes

#: the estimate may exceed the measured job by this factor, plus SLACK_MB (RSS noise)
AT_MOST = 1.6
SLACK_MB = 24


def job_estimate_mb(src, spec_path) -> float:
    doc = posecore.read_document(src)
    w, h = doc.width, doc.height
    limits = Limits().for_spec(posecore.load_spec(spec_path))
    fmt = doc.pixel_format
    return estimate_peak_bytes(w, h, [(w, h, fmt.channels, fmt.dtype)], limits.parts,
                               work=limits.work, flat=True) / MB


@pytest.fixture(scope="module")
def base_peak_mb(tmp_path_factory):
    """Peak RSS (MB) of posing a tiny (120 x 80) image: what any pose costs."""
    d = tmp_path_factory.mktemp("tiny")
    write_png(d / "in.png", bar_pixels())
    write_spec(d, GOOD)
    rc, err, peak = peak_of_cli(["pose", "in.png", "-s", "spec.json", "-o", "out.png"], d, {})
    assert rc == 0, err
    return peak


@pytest.mark.parametrize("canvas", [None, (4096, 4096)], ids=["sample-0.9MP", "canvas-16.8MP"])
def test_the_estimate_bounds_the_measured_peak(tmp_path, base_peak_mb, canvas):
    picture, spec = _kid()
    size = canvas or picture.shape[1::-1]
    src, spec_path = make_case(tmp_path, "in", picture, spec, size, seed=5)
    rc, err, peak = peak_of_cli(["pose", src.name, "-s", spec_path.name, "-o", "out.png"], tmp_path, {})
    assert rc == 0, err
    job = peak - base_peak_mb
    estimate = job_estimate_mb(src, spec_path)
    print(f"\n{size[0]}x{size[1]}: peak {peak} MB, tiny pose {base_peak_mb} MB, job {job} MB, "
          f"estimate {estimate:.0f} MB")
    assert job <= estimate <= AT_MOST * job + SLACK_MB, (peak, base_peak_mb, estimate)


def test_the_spec_bounds_the_work_window(tmp_path):
    """The work box from the spec's JSON (read before anything heavy loads) is the validated
    spec's, holds every lasso and posed joint, and is unknown (the canvas) for a mask."""
    from posecore.limits import work_box
    picture, spec = _kid()
    src, spec_path = make_case(tmp_path, "in", picture, spec, (3000, 3000), seed=1)
    raw = json.loads(spec_path.read_text())
    box = work_box(raw)
    assert box == work_box(posecore.load_spec(spec_path))
    for part in raw["parts"]:
        pts = np.array([p for s in part["selection"] for p in s["polygon"]] + part["pose"])
        assert (pts.min(axis=0) >= box[:2]).all() and (pts.max(axis=0) <= box[2:]).all()
    raw["parts"][0]["selection"] = [{"op": "add", "mask": "mask.png"}]
    assert work_box(raw) is None
    assert work_box({"parts": "nonsense"}) is None
