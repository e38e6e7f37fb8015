"""The OpenCV plugin (plugins/opencv): OpenCV's inpainting as third-party hole-fillers.

It is installed by ``./dev`` like every plugins/*/pyproject.toml and registers through the
``posecore`` entry-point group; a missing plugin fails here (never a silent skip).
"""
from __future__ import annotations

from importlib.metadata import entry_points

import numpy as np
import pytest

import posecore
from posecore import plugins
from posecore.document import Document

NAMES = ["opencv-telea", "opencv-ns", "opencv-fsr", "opencv-fsr-best", "opencv-shiftmap"]


def premul(rgb, a):
    out = np.zeros(rgb.shape[:2] + (4,), np.float32)
    out[..., :3] = rgb * a[..., None]
    out[..., 3] = a
    return out


def disc(h, w, cy, cx, r):
    yy, xx = np.mgrid[:h, :w]
    return (yy - cy) ** 2 + (xx - cx) ** 2 < r * r


def test_the_plugin_registers_through_the_entry_point_group():
    eps = {ep.name: ep.value for ep in entry_points(group="posecore")}
    assert eps.get("opencv") == "posecore_opencv", "plugins/opencv is not installed (./dev installs it)"
    names = plugins.registry().names("hole_fillers")
    for name in NAMES:
        assert name in names
        assert plugins.get("hole_fillers", name).name == name


@pytest.mark.parametrize("name", NAMES)
def test_only_the_hole_changes_and_avoid_is_never_read(name):
    h, w = 48, 56
    yy, xx = np.mgrid[:h, :w] / 64.0
    rgb = np.stack([0.1 + 0.8 * xx, 0.3 + 0.5 * yy, 0.9 - 0.8 * xx], axis=-1)
    layer = premul(rgb, np.ones((h, w)))
    avoid = disc(h, w, 24, 28, 12)
    hole = avoid & disc(h, w, 24, 30, 9)
    a, b = layer.copy(), layer.copy()
    a[avoid] = (1.0, 0.0, 1.0, 1.0)
    b[avoid] = 0.0
    out_a = plugins.get("hole_fillers", name).fill(a, hole, avoid)
    out_b = plugins.get("hole_fillers", name).fill(b, hole, avoid)
    assert out_a.dtype == np.float32 and out_a.shape == layer.shape
    assert np.array_equal(out_a[hole], out_b[hole]), "a pixel of avoid was read"
    assert np.array_equal(out_a[~hole].view(np.uint32), a[~hole].view(np.uint32))
    assert np.all(out_a[..., :3] <= out_a[..., 3:] + 1e-6)
    # a smooth field is continued, not left black or magenta (ShiftMap copies shifted
    # pixels, which on a ramp is off by the shift times the slope)
    err = np.abs(out_a[hole] - layer[hole]).max(axis=-1)
    assert np.median(err) < (0.3 if name == "opencv-shiftmap" else 0.06), np.median(err)


@pytest.mark.parametrize("name", ["opencv-telea", "opencv-ns"])
def test_a_flat_colour_comes_back_within_8_bit_rounding(name):
    layer = premul(np.broadcast_to([0.3, 0.5, 0.7], (40, 40, 3)).copy(), np.ones((40, 40)))
    hole = disc(40, 40, 20, 20, 8)
    junk = layer.copy()
    junk[hole] = 0.0
    out = plugins.get("hole_fillers", name).fill(junk, hole, hole.copy())
    assert np.abs(out[hole] - layer[hole]).max() <= 3.0 / 255 + 1e-6


def test_a_spec_selects_an_opencv_filler():
    h, w = 64, 64
    rgb = np.broadcast_to([0.2, 0.6, 0.3], (h, w, 3)).copy()
    a = np.zeros((h, w))
    a[8:56, 8:40] = 1.0  # a body
    a[28:36, 36:60] = 1.0  # an arm sticking out to the right
    doc = Document.single(premul(rgb, a))
    spec = posecore.load_spec({"version": 1, "fill": "opencv-telea", "parts": [{
        "selection": [{"op": "add", "polygon": [[34, 25], [62, 25], [62, 39], [34, 39]]}],
        "bones": [[38, 32], [58, 32]], "pose": [[38, 32], [52, 18]]}]})
    result = posecore.apply_spec(doc, spec)
    assert result.composite.shape == (h, w, 4) and np.all(np.isfinite(result.composite))
    # the arm's old tip over empty ground is (nearly) clear again
    assert result.filled[0].pixels[30:34, 56:60, 3].max() < 0.5


def test_unknown_method_is_refused():
    from posecore_opencv import OpenCVFiller
    with pytest.raises(ValueError, match="unknown OpenCV inpainting method"):
        OpenCVFiller("magic")
