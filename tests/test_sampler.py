"""The bilinear sampler in C (``posecore.warpers._mapfill.sample``) against OpenCV's remap.

``maps.sample_map`` samples 4-channel parts with the C sampler where it is built, and with
``cv2.remap`` (bilinear, constant border 0) otherwise.  The two must agree bitwise: OpenCV 5
computes, for a float32 image and a float32 map, ``ix = floor(x)``, ``fx = x - ix`` (float32,
exact), zero for a pixel none of whose taps is inside (``ix`` outside -1 .. W - 1 or ``iy``
outside -1 .. H - 1), zero for each tap outside, and per channel three fused multiply-adds:
``top = fma(fx, p01 - p00, p00)``, ``bottom = fma(fx, p11 - p10, p10)``,
``fma(fy, bottom - top, top)``.  The C sampler does the same operations in the same order, so
every finite map gives the same bits, on maps covering the inside, taps straddling each border,
pixels just outside, :data:`~posecore.warpers.maps.OUTSIDE`, integer and half-integer
coordinates, negative fractions and huge magnitudes.  A coordinate that is not finite samples 0
in C; OpenCV gives 0 or nan there, depending on the pixels around it.
"""

import numpy as np
import pytest

from posecore.warpers import maps

from helpers import require_mapfill

cv2 = pytest.importorskip("cv2")


@pytest.fixture(scope="module", autouse=True)
def c_sampler():
    require_mapfill("sampler", "fma")
    assert maps.C_SAMPLER


def remap(src, where):
    out = cv2.remap(src, where, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return out.reshape(where.shape[:2] + (src.shape[2],))


def sample(src, where):
    out = np.full(where.shape[:2] + (4,), np.nan, np.float32)
    assert maps._mapfill.sample(src, where, out) is True
    return out


def assert_bitwise(src, where):
    """The C sampler's samples are OpenCV's, bit for bit (-0.0 and nan patterns included)."""
    ours, cv = sample(src, where), remap(src, where)
    differ = (ours.view(np.uint32) != cv.view(np.uint32)).any(axis=2)
    assert not differ.any(), (f"{int(differ.sum())} of {differ.size} pixels differ, e.g. at "
                              f"{where[differ][:3].tolist()}: {ours[differ][:3].tolist()} vs {cv[differ][:3].tolist()}")
    return ours


def image(rng, h, w, c=4):
    """Values of every sign and scale, with exact zeros and negative zeros."""
    src = (rng.normal(size=(h, w, c)) * rng.choice([1e-3, 1.0, 1e3], size=(h, w, 1))).astype(np.float32)
    src[rng.random((h, w)) < 0.1] = 0.0
    src[rng.random((h, w)) < 0.05] = -0.0
    return src


def coords(rng, shape, x, y):
    """A map of ``shape`` (h, w) with x uniform in ``x`` and y in ``y``."""
    m = np.empty(shape + (2,), np.float32)
    m[..., 0] = rng.uniform(*x, shape)
    m[..., 1] = rng.uniform(*y, shape)
    return m


H, W = 37, 53


@pytest.mark.parametrize("case", ["inside", "left", "right", "top", "bottom", "corners", "everywhere",
                                  "just outside", "OUTSIDE", "integers", "half integers", "negative fractions",
                                  "huge", "mixed"])
def test_the_c_sampler_is_opencvs_remap_bitwise(case):
    rng = np.random.default_rng(abs(hash(case)) % 2 ** 32)
    src = image(rng, H, W)
    shape = (41, 83)   # 83 = 10 groups of 8 and 3: the padded tail
    if case == "inside":
        m = coords(rng, shape, (0, W - 1), (0, H - 1))
    elif case == "left":
        m = coords(rng, shape, (-1.5, 0.5), (-0.5, H - 0.5))
    elif case == "right":
        m = coords(rng, shape, (W - 1.5, W + 0.5), (-0.5, H - 0.5))
    elif case == "top":
        m = coords(rng, shape, (-0.5, W - 0.5), (-1.5, 0.5))
    elif case == "bottom":
        m = coords(rng, shape, (-0.5, W - 0.5), (H - 1.5, H + 0.5))
    elif case == "corners":
        m = coords(rng, shape, (-1.5, 1.5), (-1.5, 1.5))
        m[::2] += np.array([W - 1, H - 1], np.float32)
    elif case == "everywhere":
        m = coords(rng, shape, (-3, W + 2), (-3, H + 2))
    elif case == "just outside":
        # the last coordinates with a tap inside and the first without, on every side
        edges = np.array([-1.0, np.nextafter(np.float32(-1), np.float32(-2)), W - 1, np.nextafter(np.float32(W), np.float32(0)),
                          W, H - 1, np.nextafter(np.float32(H), np.float32(0)), H, 0.0, -0.0, np.float32(-1e-7)], np.float32)
        m = coords(rng, shape, (-0.5, W - 0.5), (-0.5, H - 0.5))
        pick = rng.random(shape) < 0.5
        m[..., 0][pick] = rng.choice(edges, pick.sum())
        m[..., 1][~pick] = rng.choice(edges, (~pick).sum())
    elif case == "OUTSIDE":
        m = coords(rng, shape, (-3, W + 2), (-3, H + 2))
        m[rng.random(shape) < 0.6] = maps.OUTSIDE
        m[:, :16] = maps.OUTSIDE   # whole groups of eight outside
    elif case == "integers":
        m = np.round(coords(rng, shape, (-2, W + 1), (-2, H + 1)))
    elif case == "half integers":
        m = np.round(coords(rng, shape, (-2, W + 1), (-2, H + 1)) * 2) / 2
    elif case == "negative fractions":
        m = -coords(rng, shape, (0, 1.2), (0, 1.2))
    elif case == "huge":
        m = coords(rng, shape, (-3, W + 2), (-3, H + 2))
        big = np.array([1e7, -1e7, 2.0 ** 31, -2.0 ** 31, 3e9, -3e9, 1e38, -1e38, 3.4e38, -3.4e38], np.float32)
        pick = rng.random(shape + (2,)) < 0.3
        m[pick] = rng.choice(big, pick.sum())
    else:   # groups of eight with every kind of pixel: inside, straddling, outside, OUTSIDE
        m = coords(rng, shape, (-0.5, W - 0.5), (-0.5, H - 0.5))
        kind = rng.integers(0, 4, shape)
        m[kind == 1] = coords(rng, shape, (-1.5, 0.5), (-1.5, 0.5))[kind == 1]
        m[kind == 2] = coords(rng, shape, (W + 0.5, W + 9), (-3, H + 2))[kind == 2]
        m[kind == 3] = maps.OUTSIDE
    assert_bitwise(src, np.ascontiguousarray(m, np.float32))


@pytest.mark.parametrize("size", [(1, 1), (1, 7), (7, 1), (2, 2), (2, 9), (200, 3)])
def test_small_and_thin_images(size):
    rng = np.random.default_rng(size[0] * 100 + size[1])
    h, w = size
    src = image(rng, h, w)
    for n in (1, 7, 8, 9, 17, 333):   # maps shorter than a group, one group, past it
        assert_bitwise(src, coords(rng, (1, n), (-2, w + 1), (-2, h + 1)))
    assert_bitwise(src, coords(rng, (19, 23), (-2, w + 1), (-2, h + 1)))


def test_a_posed_parts_map():
    """A map as the warper fills it: the posed part's rest positions, OUTSIDE around them."""
    rng = np.random.default_rng(7)
    src = image(rng, 120, 90)
    yy, xx = np.mgrid[0:150, 0:160].astype(np.float64)
    a = 0.6
    x = np.cos(a) * (xx - 80) - np.sin(a) * (yy - 75) + 45
    y = np.sin(a) * (xx - 80) + np.cos(a) * (yy - 75) + 60
    m = np.dstack([x, y]).astype(np.float32)
    m[(x < -0.7) | (x > 89.3) | (y < -0.2) | (y > 119.6)] = maps.OUTSIDE
    ours = assert_bitwise(src, m)
    assert (ours[m[..., 0] == maps.OUTSIDE] == 0).all()


def test_coordinates_that_are_not_finite_sample_zero():
    """OpenCV's vector path gives nan for a nan or infinite coordinate among pixels with taps
    inside and 0 elsewhere (its scalar tail, its all-outside groups); the C sampler gives 0."""
    rng = np.random.default_rng(3)
    src = image(rng, H, W)
    m = coords(rng, (9, 50), (-0.5, W - 0.5), (-0.5, H - 0.5))
    m[:, 40:] = maps.OUTSIDE
    bad = rng.random(m.shape[:2]) < 0.2
    axis = rng.integers(0, 2, m.shape[:2])
    values = rng.choice(np.array([np.nan, np.inf, -np.inf], np.float32), m.shape[:2])
    for k in (0, 1):
        m[..., k] = np.where(bad & (axis == k), values, m[..., k])
    ours, cv = sample(src, m), remap(src, m)
    assert (ours[bad].view(np.uint32) == 0).all()
    assert np.all((cv[bad] == 0) | np.isnan(cv[bad]))
    assert np.array_equal(ours[~bad].view(np.uint32), cv[~bad].view(np.uint32))


def test_sample_map_samples_four_channels_in_c(monkeypatch):
    from types import SimpleNamespace
    rng = np.random.default_rng(4)
    src = image(rng, H, W)
    m = coords(rng, (30, 30), (-2, W + 1), (-2, H + 1))
    calls = []
    real = maps._mapfill.sample
    monkeypatch.setattr(maps, "_mapfill", SimpleNamespace(sample=lambda *a: calls.append(1) or real(*a)))
    out = maps.sample_map(src, m)
    assert calls and out.dtype == np.float32 and out.shape == (30, 30, 4)
    assert np.array_equal(out.view(np.uint32), remap(src, m).view(np.uint32))
    # other channel counts: OpenCV
    for c in (1, 3):
        s = image(rng, H, W, c)
        assert np.array_equal(maps.sample_map(s, m).view(np.uint32), remap(s, m).view(np.uint32))
    assert len(calls) == 1


def test_sample_map_converts_what_the_kernel_rejects():
    rng = np.random.default_rng(5)
    src = image(rng, H, 2 * W)
    m = coords(rng, (20, 60), (-2, W + 1), (-2, H + 1))
    want = remap(np.ascontiguousarray(src[:, ::2]), m)
    # a strided image, a float64 image, a strided map, a float64 map
    assert np.array_equal(maps.sample_map(src[:, ::2], m).view(np.uint32), want.view(np.uint32))
    assert np.array_equal(maps.sample_map(src[:, ::2].astype(np.float64), m).view(np.uint32), want.view(np.uint32))
    wide = np.zeros((20, 120, 2), np.float32)
    wide[:, ::2] = m
    assert np.array_equal(maps.sample_map(src[:, ::2], wide[:, ::2]).view(np.uint32), want.view(np.uint32))
    assert np.array_equal(maps.sample_map(src[:, ::2], m.astype(np.float64)).view(np.uint32), want.view(np.uint32))


def test_the_kernel_rejects_wrong_inputs():
    src = np.zeros((8, 8, 4), np.float32)
    m = np.zeros((4, 5, 2), np.float32)
    out = np.zeros((4, 5, 4), np.float32)
    sample = maps._mapfill.sample
    with pytest.raises(TypeError):
        sample(src.astype(np.float64), m, out)
    with pytest.raises(TypeError):
        sample(src, m.astype(np.float64), out)
    with pytest.raises((BufferError, ValueError)):   # numpy: ValueError
        sample(np.zeros((8, 16, 4), np.float32)[:, ::2], m, out)   # not C-contiguous
    with pytest.raises((BufferError, ValueError)):   # numpy: ValueError
        sample(src, np.zeros((4, 10, 2), np.float32)[:, ::2], out)
    with pytest.raises(ValueError):
        sample(np.zeros((8, 8, 3), np.float32), m, out)   # 3 channels
    with pytest.raises(ValueError):
        sample(src, np.zeros((4, 5, 3), np.float32), out)
    with pytest.raises(ValueError):
        sample(src, m, np.zeros((4, 6, 4), np.float32))
    with pytest.raises(ValueError):
        buf = np.zeros(4 * 5 * 4, np.float32)
        sample(src, buf[:40].reshape(4, 5, 2), buf.reshape(4, 5, 4))   # out over the map
    with pytest.raises((TypeError, ValueError)):
        sample(src, m, out.view(np.int32))
    with pytest.raises((BufferError, ValueError)):   # numpy: ValueError
        sample(src, m, np.zeros((4, 5, 4), np.float32)[::-1])
    ro = np.zeros((4, 5, 4), np.float32)
    ro.flags.writeable = False
    with pytest.raises((BufferError, ValueError)):   # numpy: ValueError
        sample(src, m, ro)
    # an empty image: declined, out untouched
    out[:] = 7
    assert sample(np.zeros((0, 8, 4), np.float32), m, out) is False and (out == 7).all()
    assert maps.sample_map(np.zeros((0, 8, 4), np.float32), m).shape == (4, 5, 4)


def test_images_past_opencvs_limit_take_the_c_sampler(monkeypatch):
    """OpenCV addresses pixels in 16 bits (maps.CV_LIMIT); the C sampler in 32: it samples what
    OpenCV cannot, with OpenCV's arithmetic."""
    rng = np.random.default_rng(6)
    src = image(rng, H, W)
    m = coords(rng, (20, 30), (-2, W + 1), (-2, H + 1))
    want = remap(src, m)
    monkeypatch.setattr(maps, "CV_LIMIT", 8)
    assert np.array_equal(maps.sample_map(src, m).view(np.uint32), want.view(np.uint32))
