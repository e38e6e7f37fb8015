"""The posed map is as accurate as a much finer mesh's (the mesh is fine enough).

Harmonic coordinates are solved on a triangle mesh of the cage (``TARGET_TRIANGLES``); a
coarser mesh still gives a hole-free, identity-exact result, so IoU and identity tests do not
see it.  What it changes is where each pixel goes: here the forward map of a bent arm (rest
pixel centre -> posed position) is compared with the same rig solved on a mesh 16 times finer,
inside the selection, where the user sees the pixels.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import posecore
from posecore.solvers import harmonic
from posecore.warpers.raster import rasterize

H, W = 120, 200
BONES = [[30.0, 60.0], [100.0, 60.0], [170.0, 60.0]]
ARM = [[25, 48], [175, 48], [175, 72], [25, 72]]


def bent(angle_deg: float) -> list[list[float]]:
    """The forearm turned about the elbow."""
    a = math.radians(angle_deg)
    ex, ey = BONES[1]
    dx, dy = BONES[2][0] - ex, BONES[2][1] - ey
    return [BONES[0], BONES[1], [ex + dx * math.cos(a) - dy * math.sin(a), ey + dx * math.sin(a) + dy * math.cos(a)]]


def forward_map(target_triangles: int, min_area: float, pose, cage_generator: str, mode: str):
    """(H, W, 2) posed position of every rest pixel centre the rest mesh covers, and the coverage."""
    layer = np.zeros((H, W, 4), np.float32)
    layer[48:72, 25:175] = (0.8, 0.3, 0.2, 1.0)
    spec = posecore.load_spec({"version": 1, "cage_generator": cage_generator, "parts": [
        {"name": "arm", "bones": BONES, "pose": pose, "mode": mode,
         "selection": [{"op": "add", "polygon": ARM}]}]})
    mp = pytest.MonkeyPatch()
    mp.setattr(harmonic, "TARGET_TRIANGLES", target_triangles)
    mp.setattr(harmonic, "MIN_AREA", min_area)
    try:
        rig = posecore.build_rig(layer, spec.parts[0], spec)
    finally:
        mp.undo()
    posed = posecore.pose_part(rig, np.asarray(pose), mode=mode)
    w = rig.weights
    where, hit = rasterize(w.points, w.triangles, np.arange(len(w.triangles)), posed.points, (0, 0, W, H))
    return where, hit, rig.selection.coverage, len(w.triangles)


@pytest.mark.parametrize("cage_generator", ["bones-rigid", "bones"])
@pytest.mark.parametrize("angle", [45, 90])
def test_posed_map_matches_a_16x_finer_mesh(angle, cage_generator):
    pose = bent(angle)
    got, hit, coverage, n = forward_map(harmonic.TARGET_TRIANGLES, harmonic.MIN_AREA, pose, cage_generator,
                                        "natural")
    fine, fine_hit, _, n_fine = forward_map(16 * harmonic.TARGET_TRIANGLES, harmonic.MIN_AREA / 16, pose,
                                            cage_generator, "natural")
    assert n_fine > 8 * n
    inside = hit & fine_hit & (coverage > 0.5)
    assert inside.sum() > 0.9 * (coverage > 0.5).sum()
    err = np.hypot(*(got[inside] - fine[inside]).T)
    # the forearm tip moves ~100 px.  Measured (max px): 4000 target triangles 0.04-0.09;
    # 1000: 0.15-0.49; 150 (~240 triangles): 0.67-2.1
    assert err.max() < 0.25, f"max {err.max():.3f} px, p99 {np.percentile(err, 99):.3f} px ({n} triangles)"
