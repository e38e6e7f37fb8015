"""A rig built on a window of the canvas is the full-canvas rig, shifted.

The adapters (and the windowed pipeline) send only a window around a part; the
mesh, the weights and the posed pixels must not depend on where that window starts.
"""
from __future__ import annotations

import numpy as np

import posecore
from posecore.data import Selection
from posecore.spec import PartSpec, Spec


def _figure(h=220, w=260):
    yy, xx = np.mgrid[0:h, 0:w] + 0.5
    arm = (np.abs(yy - 110) < 14) & (xx > 40) & (xx < 220)
    layer = np.zeros((h, w, 4), np.float32)
    layer[arm] = (0.8, 0.3, 0.2, 1.0)
    layer[arm & ((xx // 9) % 2 == 0)] = (0.2, 0.3, 0.8, 1.0)
    cov = ((np.abs(yy - 110) < 20) & (xx > 34) & (xx < 226)).astype(np.float32)
    return layer, cov


def test_rig_on_a_window_is_the_full_rig_shifted():
    layer, cov = _figure()
    bones = np.array([[48.0, 110.0], [130.0, 110.0], [212.0, 110.0]])
    pose = np.array([[48.0, 110.0], [130.0, 110.0], [180.0, 58.0]])
    spec = Spec(parts=(PartSpec("arm", (), tuple(map(tuple, bones)), tuple(map(tuple, pose))),))
    full = posecore.build_rig(layer, spec.parts[0], spec, selection=Selection(cov))
    posed_full = posecore.pose_part(full, pose)
    for ox, oy in ((5, 3), (1, 17)):  # windows that still hold the whole posed part
        win = np.ascontiguousarray(layer[oy:, ox:])
        off = np.array([ox, oy], float)
        part = PartSpec("arm", (), tuple(map(tuple, bones - off)), tuple(map(tuple, pose - off)))
        rig = posecore.build_rig(win, part, Spec(parts=(part,)),
                                 selection=Selection(np.ascontiguousarray(cov[oy:, ox:])))
        assert rig.weights.points.shape == full.weights.points.shape
        assert np.abs(rig.weights.points + off - full.weights.points).max() < 1e-6
        assert np.array_equal(rig.weights.triangles, full.weights.triangles)
        posed = posecore.pose_part(rig, pose - off)
        assert (posed.patch.x + ox, posed.patch.y + oy) == (posed_full.patch.x, posed_full.patch.y)
        assert np.abs(posed.patch.pixels - posed_full.patch.pixels).max() <= 1 / 255
