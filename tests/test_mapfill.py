"""The source-map kernel in C (``posecore.warpers._mapfill``) against the numba kernel.

The two must fill bitwise the same map: same pixels covered, same float in every pixel, on
the samples' rigs in many poses and on random meshes whose spans are shorter and longer than
the C kernel's branch-free head.
"""
import math

import numpy as np
import pytest

from posecore.warpers import maps
from posecore.warpers.mesh import posed_box

from helpers import require_mapfill, sample_rigs


pytestmark = pytest.mark.usefixtures("c_kernel")


@pytest.fixture(scope="module")
def c_kernel():
    require_mapfill("kernel", "avx2")


def both_kernels(screen, triangles, order, attr, box, origin):
    """The map of each kernel, as uint32 bit patterns (h, w, 2), and how many pixels it covers."""
    x0, y0, x1, y1 = box
    h, w = y1 - y0, x1 - x0
    args = (np.ascontiguousarray(screen, np.float64), maps._indices(triangles), maps._indices(order),
            np.ascontiguousarray(attr, np.float64), x0, y0, h, w,
            float(origin[0]) + 0.5, float(origin[1]) + 0.5)
    out = []
    for kernel in (maps._source_map, maps._mapfill.fill):
        buf = np.full(maps.map_floats(h, w), maps.OUTSIDE, np.float32)
        assert kernel(*args, buf) is not False
        out.append(buf[:2 * h * w].view(np.uint32).reshape(h, w, 2))
    covered = int((out[0][..., 0] != np.float32(maps.OUTSIDE).view(np.uint32)).sum())
    return out[0], out[1], covered


def assert_same(screen, triangles, order, attr, box, origin, give_map=False):
    """That both kernels fill the same map; how many pixels it covers (or the map, as uint32)."""
    numba_map, c_map, covered = both_kernels(screen, triangles, order, attr, box, origin)
    differ = int((numba_map != c_map).any(axis=2).sum())
    assert differ == 0, f"{differ} of {covered} covered pixels differ"
    return c_map if give_map else covered


@pytest.fixture(scope="module")
def rigs():
    return sample_rigs()


def turned(bones, deg, about):
    a = math.radians(deg)
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    out = np.array(bones, float)
    out[about + 1:] = (out[about + 1:] - out[about]) @ R.T + out[about]
    return out


@pytest.mark.parametrize("deg", [0.0, 17.0, -35.0, 80.0, 175.0])
def test_the_rigs_give_bitwise_the_numba_map(rigs, deg):
    covered = 0
    for rig in rigs:
        about = 1 if len(rig.bones) > 2 else 0
        points = rig.weights.deform(rig.pose_cage(turned(rig.bones, deg, about), "natural"))
        H, W = rig.selection.shape
        for shift in ([0.0, 0.0], [0.37, -0.61], [-rig.part.x - 40.2, 3.1]):  # the last: off the canvas edge
            posed = points + np.array(shift)
            covered += assert_same(posed, rig.weights.triangles, rig.draw_order, rig.weights.points,
                                   posed_box(posed, W, H), (rig.part.x, rig.part.y))
    assert covered > 10_000


@pytest.mark.parametrize("index_dtype", [np.int32, np.int64])
def test_spans_of_every_length_and_clipped_boxes(index_dtype):
    """Overlapping triangles from a fraction of a pixel to 14 px wide in a random order, some
    crossing the box's edges: spans of 0 to 14 pixels, rows clipped on every side."""
    rng = np.random.default_rng(1)
    n = 600
    centre = rng.uniform(-4, 44, (n, 1, 2))
    size = rng.uniform(0.3, 7.0, (n, 1, 1))
    screen = (centre + size * rng.uniform(-1, 1, (n, 3, 2))).reshape(-1, 2)
    attr = rng.uniform(0, 100, screen.shape)
    triangles = np.arange(3 * n, dtype=index_dtype).reshape(n, 3)
    order = rng.permutation(n).astype(index_dtype)
    for box in ((0, 0, 40, 40), (3, 5, 37, 33), (10, 10, 11, 40), (-6, 2, 50, 3)):
        assert assert_same(screen, triangles, order, attr, box, (2, -3)) > 0


def test_the_later_triangle_wins_where_consecutive_triangles_share_rows():
    """A chain of small triangles, each the last one moved 1 to 3 px right and 0 to 2 rows
    down (with other rest positions): consecutive triangles in draw order cover pixels of the
    same rows, the later one's span starting further right.  A kernel that drew the rows of
    two triangles in one group of lanes and stored them pixel by pixel across the lanes would
    let the earlier triangle win there; every pixel must hold the last covering triangle's
    value, as in numba."""
    rng = np.random.default_rng(5)
    n = 300
    corner = np.zeros((n, 2))
    for k in range(1, n):
        corner[k] = corner[k - 1] + [rng.integers(1, 4) + rng.uniform(-0.3, 0.3), rng.integers(0, 3)]
        if corner[k, 0] > 50 or corner[k, 1] > 60:     # start the chain again further left / up
            corner[k] = [rng.uniform(0, 2), rng.uniform(0, 60)]
    height = rng.uniform(1.2, 6.0, n)
    width = rng.uniform(4.0, 7.0, n)
    tri = np.stack([corner, corner + np.stack([width, 0.3 * height], 1), corner + np.stack([0.5 + 0 * height, height], 1)], 1)
    screen = (tri + 2.5).reshape(-1, 2)
    attr = rng.uniform(0, 100, screen.shape)
    triangles = np.arange(3 * n).reshape(n, 3)
    box = (0, 0, 64, 72)
    c_map = assert_same(screen, triangles, np.arange(n), attr, box, (0, 0), give_map=True)
    outside = np.float32(maps.OUTSIDE).view(np.uint32)
    claimed = np.zeros(c_map.shape[:2], bool)
    overlapped = 0
    for k in range(n - 1, -1, -1):    # the last triangle first: it wins where it covers
        alone = both_kernels(screen[3 * k:3 * k + 3], triangles[:1], np.arange(1), attr[3 * k:3 * k + 3], box, (0, 0))[1]
        mine = alone[..., 0] != outside
        assert (c_map[mine & ~claimed] == alone[mine & ~claimed]).all(), f"triangle {k} lost to an earlier one"
        overlapped += int((mine & claimed).sum())
        claimed |= mine
    assert claimed.sum() > 1500 and overlapped > 500


def test_vertices_on_pixel_centres_and_degenerate_triangles():
    """Vertices on pixel centres and within TOL of them, horizontal and vertical edges, zero
    and near-zero areas: every tolerance and tie the kernels decide."""
    t = maps.TOL
    tris_screen = [
        [[2.5, 2.5], [9.5, 2.5], [2.5, 9.5]],               # edges through pixel centres
        [[2.5, 2.5 + t], [9.5, 2.5 - t], [6.0, 9.5 + t]],   # vertices just off the centres
        [[4.5, 1.5], [4.5, 8.5], [11.5, 5.5 - t / 2]],      # a vertical edge; vertex 1 near a centre
        [[1.0, 1.0], [3.0, 3.0], [5.0, 5.0]],               # zero area: nothing drawn
        [[1.0, 1.0], [30.0, 1.0 + 1e-14], [2.0, 1.0]],      # near-zero area
        [[0.5, 12.5], [20.5, 12.5], [10.5, 12.5 + 2 * t]],  # flat, one row
        [[5.5, 5.5], [5.5, 5.5], [5.5, 5.5]],               # a point
    ]
    screen = np.array(tris_screen, float).reshape(-1, 2)
    triangles = np.arange(len(screen)).reshape(-1, 3)
    attr = np.random.default_rng(2).uniform(0, 50, screen.shape)
    order = np.arange(len(triangles))
    assert assert_same(screen, triangles, order, attr, (0, 0, 16, 16), (0, 0)) > 30


def test_fill_source_map_takes_the_c_kernel_and_falls_back_to_numba(monkeypatch):
    rng = np.random.default_rng(3)
    screen = rng.uniform(0, 30, (90, 2))
    triangles = np.arange(90).reshape(30, 3)
    args = (screen, triangles, np.arange(30), screen * 0.5, (0, 0, 32, 32), (0, 0))
    assert maps.C_KERNEL
    in_c = maps.source_map(*args).copy()
    monkeypatch.setattr(maps, "C_KERNEL", False)
    in_numba = maps.source_map(*args)
    assert np.array_equal(in_c.view(np.uint32), in_numba.view(np.uint32))
    assert (in_c[..., 0] != maps.OUTSIDE).sum() > 100


def test_the_c_kernel_checks_its_buffer():
    screen = np.array([[0.0, 0.0], [8.0, 0.0], [0.0, 8.0]])
    tris = np.array([[0, 1, 2]])
    common = (screen, tris, np.arange(1), screen, 0, 0, 8, 8, 0.5, 0.5)
    with pytest.raises(ValueError):
        maps._mapfill.fill(*common, np.full(2 * 8 * 8, maps.OUTSIDE, np.float32))  # no spill pixel
    with pytest.raises(TypeError):
        maps._mapfill.fill(*common, np.full(maps.map_floats(8, 8), maps.OUTSIDE, np.float64))
    with pytest.raises(TypeError):
        maps._mapfill.fill(screen.astype(np.float32), *common[1:], maps.scratch_map(8, 8))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1e300, 2.0 ** 52])
def test_the_c_kernel_declines_what_numba_converts_differently(bad):
    """A screen coordinate that is not finite or not below 2**52: the C kernel leaves the map
    untouched and says so, and fill_source_map gives the numba map."""
    rng = np.random.default_rng(4)
    screen = rng.uniform(0, 30, (60, 2))
    screen[7, 1] = bad
    triangles = np.arange(60).reshape(20, 3)
    args = (screen, triangles, np.arange(20), screen * 0.5, (0, 0, 32, 32), (0, 0))
    buf = maps.scratch_map(32, 32)
    assert maps._mapfill.fill(screen, triangles, np.arange(20), screen, 0, 0, 32, 32, 0.5, 0.5, buf) is False
    assert (buf == maps.OUTSIDE).all()
    numba_buf = np.full(maps.map_floats(32, 32), maps.OUTSIDE, np.float32)
    maps._source_map(screen, maps._indices(triangles), maps._indices(np.arange(20)), screen * 0.5,
                     0, 0, 32, 32, 0.5, 0.5, numba_buf)
    got = maps.source_map(*args)
    assert np.array_equal(got.view(np.uint32), numba_buf[:-2].reshape(32, 32, 2).view(np.uint32))
    assert (got[..., 0] != maps.OUTSIDE).sum() > 50
