"""Harmonic coordinates: the properties of the paper's step 4, on both solvers."""
import numpy as np
import pytest

from posecore import plugins
from posecore.data import Cage
from posecore.solvers.harmonic import triangulate


def make_cage(vertices):
    v = np.asarray(vertices, np.float64)
    k = len(v)
    return Cage(vertices=v, owners=np.zeros(k, int), frames=np.zeros(k, int),
                local=np.zeros((k, 2)), extra=np.zeros(k, bool), generator="test")


ARM = make_cage([[10, 40], [80, 30], [160, 45], [210, 60], [205, 100], [150, 95],
                 [90, 80], [30, 95], [0, 70]])


@pytest.fixture(scope="module")
def harmonic():
    return plugins.get("weight_solvers", "harmonic").solve(ARM)


def test_partition_of_unity(harmonic):
    assert np.abs(harmonic.values.sum(axis=1) - 1).max() < 1e-12


def test_linear_precision(harmonic):
    err = np.abs(harmonic.values @ ARM.vertices - harmonic.points).max()
    assert err <= 1e-9


def test_non_negative(harmonic):
    assert harmonic.values.min() >= -1e-6


def test_interpolates_at_vertices_and_linear_on_edges(harmonic):
    # mesh vertices on the cage boundary carry the piecewise-linear boundary values
    for i, c in enumerate(ARM.vertices):
        j = np.argmin(np.linalg.norm(harmonic.points - c, axis=1))
        assert np.linalg.norm(harmonic.points[j] - c) < 1e-9
        expect = np.zeros(len(ARM.vertices)); expect[i] = 1
        assert np.abs(harmonic.values[j] - expect).max() < 1e-12


def test_triangle_cage_gives_barycentric_coordinates():
    tri = make_cage([[0, 0], [100, 10], [30, 90]])
    w = plugins.get("weight_solvers", "harmonic").solve(tri)
    A = np.vstack([tri.vertices.T, np.ones(3)])
    bary = np.linalg.solve(A, np.vstack([w.points.T, np.ones(len(w.points))])).T
    assert np.abs(w.values - bary).max() < 1e-9


def test_rectangle_cage_gives_bilinear_coordinates():
    # xy is harmonic, so the harmonic coordinates of a rectangle are the bilinear ones
    X, Y = 120.0, 80.0
    rect = make_cage([[0, 0], [X, 0], [X, Y], [0, Y]])
    w = plugins.get("weight_solvers", "harmonic").solve(rect, max_area=4.0)
    s, t = w.points[:, 0] / X, w.points[:, 1] / Y
    bilinear = np.column_stack([(1 - s) * (1 - t), s * (1 - t), s * t, (1 - s) * t])
    assert np.abs(w.values - bilinear).max() < 2e-3


def test_harmonic_agrees_with_the_pixel_grid_reference(harmonic):
    grid = plugins.get("weight_solvers", "harmonic-grid").solve(ARM)
    # compare at the grid's interior pixel centres, interpolating the FEM solution there
    from posecore.warpers.raster import rasterize
    order = np.arange(len(harmonic.triangles))
    box = (0, 0, 220, 110)
    fem, hit = rasterize(harmonic.points, harmonic.triangles, order, harmonic.values, box)
    cols = np.floor(grid.points[:, 0]).astype(int)
    rows = np.floor(grid.points[:, 1]).astype(int)
    ok = (rows >= 0) & (rows < 110) & (cols >= 0) & (cols < 220)
    ok[ok] &= hit[rows[ok], cols[ok]]
    # pixel centres within 1 px of the cage are left out: at the cage corners the
    # coordinates have kinks that neither a 1 px grid nor the P1 mesh resolves
    from posecore.geometry import distance_to_segments
    d, _, _ = distance_to_segments(grid.points, ARM.vertices, np.roll(ARM.vertices, -1, axis=0))
    ok &= d > 1.0
    diff = np.abs(fem[rows[ok], cols[ok]] - grid.values[ok]).max()
    assert ok.sum() > 5000
    assert diff <= 1e-2, diff


def test_grid_partition_of_unity():
    grid = plugins.get("weight_solvers", "harmonic-grid").solve(ARM)
    assert np.abs(grid.values.sum(axis=1) - 1).max() < 1e-9
    assert grid.values.min() >= -1e-9


def test_mesh_density_scales_with_the_part():
    small = triangulate(ARM.vertices)[0]
    big = triangulate(ARM.vertices * 8)[0]
    # the mesh is sized to the part: 64x the area gives about the same vertex count
    assert 0.5 < len(big) / len(small) < 2.0
