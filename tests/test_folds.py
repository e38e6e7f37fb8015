"""The fold check: a pose that turns part of the mesh over is reported, an ordinary one is not."""
from __future__ import annotations

import numpy as np

from posecore.pipeline import is_folded


def square_mesh():
    pts = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [5, 5]], np.float64)
    tris = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    return pts, tris


def test_unmoved_rotated_and_stretched_meshes_are_not_folded():
    pts, tris = square_mesh()
    a = 0.7
    rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    for posed in (pts, pts @ rot.T + 3, pts * [2.0, 0.5]):
        assert not is_folded(pts, posed, tris)


def test_a_vertex_pulled_across_its_edge_folds():
    pts, tris = square_mesh()
    posed = pts.copy()
    posed[4] = [5, -4]  # the centre pulled below the bottom edge: triangle 0 turns over
    assert is_folded(pts, posed, tris)
    assert is_folded(pts, pts * [-1.0, 1.0], tris)  # a mirror image turns every triangle over
