"""The ``mesh`` warper's fast path (source map + bilinear sampler) against the first implementation.

:func:`posecore.warpers.mesh.warp_reference` is the first mesh warper (per-pixel barycentrics,
numba bilinear sampler).  The fast path must give the same pixels within 1/255, cover every
pixel the reference covers (no new holes), keep the identity exact and draw folds the same.
"""
import math

import numpy as np
import pytest

from posecore.data import Patch
from posecore.pipeline import is_folded
from posecore.warpers import maps
from posecore.warpers.mesh import MeshWarper, warp_reference
from posecore.warpers.raster import rasterize

from helpers import sample_rigs


@pytest.fixture(scope="module")
def rigs():
    return sample_rigs()


def turned(bones, deg, about=1):
    """The bones after ``about`` turned by ``deg`` degrees about joint ``about``."""
    a = math.radians(deg)
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    out = np.array(bones, float)
    out[about + 1:] = (out[about + 1:] - out[about]) @ R.T + out[about]
    return out


def both(rig, points, canvas):
    args = (rig.part, rig.weights.points, points, rig.weights.triangles, rig.draw_order, canvas)
    return MeshWarper().warp(*args), warp_reference(*args)


def compare(new, ref):
    assert (new.x, new.y) == (ref.x, ref.y) and new.pixels.shape == ref.pixels.shape
    assert new.pixels.dtype == np.float32
    diff = float(np.abs(new.pixels - ref.pixels).max()) if ref.pixels.size else 0.0
    assert diff <= 1 / 255, diff
    # a new hole: a pixel the reference gives a visible alpha (one that survives 8 bits) that
    # the fast path leaves empty (the reference's 1e-11 alphas next to an empty pixel do not count)
    new_holes = int(((ref.pixels[..., 3] >= 0.5 / 255) & (new.pixels[..., 3] <= 0)).sum())
    assert new_holes == 0
    return diff


@pytest.mark.parametrize("deg", [0.0, 17.0, -35.0, 80.0, 170.0])
def test_the_fast_path_gives_the_reference_pixels(rigs, deg):
    for rig in rigs:
        canvas = rig.selection.shape
        joints = turned(rig.bones, deg) if len(rig.bones) > 2 else turned(rig.bones, deg, 0)
        points = rig.weights.deform(rig.pose_cage(joints, "natural"))
        compare(*both(rig, points, canvas))


def test_a_fold_is_drawn_like_the_reference(rigs):
    folds = 0
    for rig in rigs:
        points = rig.weights.deform(rig.pose_cage(turned(rig.bones, 175.0, len(rig.bones) - 2), "translate"))
        folds += is_folded(rig.weights.points, points, rig.weights.triangles)
        compare(*both(rig, points, rig.selection.shape))
    assert folds, "no pose folded: the test does not test folds"


def test_translations_and_the_canvas_edge(rigs):
    rig = rigs[0]
    H, W = rig.selection.shape
    for shift in ([0.5, 0.0], [0.25, -0.75], [13.3, 7.9], [-rig.part.x - 40.2, 3.1], [W, 0.0]):
        points = rig.weights.points + np.array(shift)
        compare(*both(rig, points, (H, W)))


def test_the_identity_is_exact(rigs):
    for rig in rigs:
        new, _ = both(rig, rig.weights.points.copy(), rig.selection.shape)
        px = rig.part.pixels
        x, y = rig.part.x - new.x, rig.part.y - new.y
        inside = new.pixels[y:y + px.shape[0], x:x + px.shape[1]]
        covered = maps.source_map(rig.weights.points, rig.weights.triangles, rig.draw_order, rig.weights.points,
                                  (rig.part.x, rig.part.y, rig.part.x + px.shape[1], rig.part.y + px.shape[0]),
                                  (rig.part.x, rig.part.y))[..., 0] != maps.OUTSIDE
        assert covered[px[..., 3] > 0].all()
        assert np.array_equal(inside[covered], px[covered])


def test_spans_of_every_length_write_only_their_own_pixels():
    """Overlapping triangles from a fraction of a pixel to 14 px wide, in a random order: spans of
    0 to 14 pixels, shorter and longer than the branch-free head (``maps.HEAD``).  The map covers
    exactly the pixels the per-pixel reference covers, with the value of the triangle drawn last:
    a head store past a span's end lands in the spill pixel, never on a neighbour's pixel."""
    rng = np.random.default_rng(0)
    n = 400
    centre = rng.uniform(2, 38, (n, 1, 2))
    size = rng.uniform(0.3, 7.0, (n, 1, 1))
    screen = (centre + size * rng.uniform(-1, 1, (n, 3, 2))).reshape(-1, 2)
    triangles = np.arange(3 * n).reshape(n, 3)
    attr = rng.uniform(0, 100, screen.shape)  # unrelated per triangle: a stray store shows
    order = rng.permutation(n)
    box = (0, 0, 40, 40)
    where = maps.source_map(screen, triangles, order, attr, box, (0, 0))
    coords, hit = rasterize(screen, triangles, order, attr, box)
    assert np.array_equal(where[..., 0] != maps.OUTSIDE, hit)
    assert (where[~hit] == maps.OUTSIDE).all()
    assert np.abs(where[hit] - (coords[hit] - 0.5)).max() < 1e-4
    assert hit.sum() > 500


def test_a_source_map_needs_its_spill_pixel():
    screen = np.array([[0.0, 0.0], [8.0, 0.0], [0.0, 8.0]])
    args = (screen, np.array([[0, 1, 2]]), np.arange(1), screen, (0, 0, 8, 8), (0, 0))
    with pytest.raises(ValueError):
        maps.fill_source_map(*args, np.full(2 * 8 * 8, maps.OUTSIDE, np.float32))
    where = maps.fill_source_map(*args, maps.scratch_map(8, 8))
    assert where.shape == (8, 8, 2) and (where[..., 0] != maps.OUTSIDE).sum() == 36


def test_remap_is_exact_bilinear_on_float_pixels():
    """OpenCV 4 rounded sub-pixel offsets to 1/32; the warper needs the exact bilinear weights."""
    src = np.zeros((4, 8, 4), np.float32)
    src[:, 4:] = 1.0
    where = np.array([[[3 + f, 1.0] for f in (1 / 64, 0.3, 0.01, 0.5)]], np.float32)
    got = maps.sample_map(src, where)[0, :, 0]
    assert np.allclose(got, [1 / 64, 0.3, 0.01, 0.5], atol=1e-6), got


def test_the_numba_sampler_takes_what_opencv_cannot_address(rigs, monkeypatch):
    rig = rigs[0]
    points = rig.weights.deform(rig.pose_cage(turned(rig.bones, 30.0), "natural"))
    fast, _ = both(rig, points, rig.selection.shape)
    monkeypatch.setattr(maps, "CV_LIMIT", 8)
    monkeypatch.setattr(maps, "C_SAMPLER", False)   # where the C sampler does not run
    big, _ = both(rig, points, rig.selection.shape)
    assert np.abs(big.pixels - fast.pixels).max() <= 1e-5


@pytest.mark.skipif(not maps.C_SAMPLER, reason="the C sampler is not built or this CPU lacks AVX2 and FMA")
def test_the_c_sampler_warps_the_pixels_opencv_does(rigs, monkeypatch):
    """The warper's output does not depend on which of its samplers runs: bit for bit."""
    for rig in rigs:
        for deg in (0.0, 35.0, 175.0):
            points = rig.weights.deform(rig.pose_cage(turned(rig.bones, deg), "natural"))
            args = (rig.part, rig.weights.points, points, rig.weights.triangles, rig.draw_order, rig.selection.shape)
            c = MeshWarper().warp(*args)
            monkeypatch.setattr(maps, "C_SAMPLER", False)
            cv = MeshWarper().warp(*args)
            monkeypatch.setattr(maps, "C_SAMPLER", True)
            assert (c.x, c.y) == (cv.x, cv.y)
            assert np.array_equal(c.pixels.view(np.uint32), cv.pixels.view(np.uint32))


def test_an_empty_box_and_a_degenerate_mesh():
    part = Patch(np.ones((4, 4, 4), np.float32), 0, 0)
    rest = np.array([[0.0, 0.0], [4.0, 0.0], [0.0, 4.0]])
    tris = np.array([[0, 1, 2]])
    out = MeshWarper().warp(part, rest, rest + 100.0, tris, np.arange(1), (50, 50))  # off the canvas
    assert out.pixels.shape[0] * out.pixels.shape[1] == 0
    flat = np.array([[0.0, 0.0], [2.0, 2.0], [4.0, 4.0]])  # zero area: nothing drawn
    assert not MeshWarper().warp(part, rest, flat, tris, np.arange(1), (50, 50)).pixels.any()
