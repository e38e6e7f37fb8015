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


def test_fold_check_agrees_with_signed_areas_on_random_meshes():
    """Each random displacement of a Delaunay mesh is folded exactly when some triangle's signed
    area changes sign (computed here with numpy), however large or small the displacement."""
    from scipy.spatial import Delaunay
    rng = np.random.default_rng(5)
    pts = rng.random((400, 2)) * 100
    tris = Delaunay(pts).simplices
    a, b, c = (tris[:, i] for i in range(3))

    def areas(p):
        return (p[b, 0] - p[a, 0]) * (p[c, 1] - p[a, 1]) - (p[b, 1] - p[a, 1]) * (p[c, 0] - p[a, 0])
    seen = set()
    for scale in np.geomspace(1e-3, 10, 60):
        posed = pts + rng.normal(size=pts.shape) * scale
        expected = bool(np.any(np.sign(areas(pts)) * areas(posed) < -1e-9))
        seen.add(expected)
        assert is_folded(pts, posed, tris) == expected
    assert seen == {True, False}
    # the last triangle alone turned over (its third vertex mirrored across the opposite edge)
    posed = pts.copy()
    i, j, k = tris[-1]
    d = pts[j] - pts[i]
    n = np.array([-d[1], d[0]]) / np.hypot(*d)
    posed[k] = pts[k] - 2 * np.dot(pts[k] - pts[i], n) * n
    assert is_folded(pts, posed, tris) == bool(np.any(np.sign(areas(pts)) * areas(posed) < -1e-9))
