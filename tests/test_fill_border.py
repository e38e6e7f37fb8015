"""Every hole-filler fills a hole that touches the image's edge (found by the strategy fuzzer:
OpenCV's FSR left the pixels within a block of the edge clear)."""
from __future__ import annotations

import numpy as np
import pytest

from posecore.plugins import registry

FILLERS = [n for n in registry().names("hole_fillers") if n != "none"]


@pytest.mark.parametrize("name", FILLERS)
@pytest.mark.parametrize("corner", ["right", "bottom-left"])
def test_hole_at_the_edge_is_filled(name, corner):
    h, w = 48, 64
    yy, xx = np.mgrid[0:h, 0:w]
    layer = np.ones((h, w, 4), np.float32)
    layer[..., 0] = 0.5 + 0.4 * ((xx // 6 + yy // 6) % 2)
    hole = (xx >= 52) & (yy >= 18) & (yy < 39) if corner == "right" else (xx < 10) & (yy >= 36)
    layer[hole] = 0.0
    out = registry().get("hole_fillers", name).fill(layer, hole, hole)
    assert out.shape == layer.shape
    assert out[hole][:, 3].min() > 0.99, f"{int((out[hole][:, 3] <= 0.99).sum())} hole pixels left clear"
    np.testing.assert_array_equal(out[~hole], layer[~hole])
