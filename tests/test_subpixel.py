"""Sub-pixel poses are sampled bilinearly, as the README promises.

A part translated by a fraction of a pixel must equal one bilinear remap of the source,
``scipy.ndimage.map_coordinates(order=1)``, away from the part's edge.  Nearest-neighbour
sampling (or a coordinate rounded anywhere on the way) differs from it by up to a full
grey level on a noise texture.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

import posecore
from posecore.data import PixelFormat
from posecore.warpers.raster import sample_bilinear

H, W = 60, 90
BOX = (15, 12, 75, 48)  # the part's rectangle x0, y0, x1, y1
ROOT_CLEARANCE = 18     # px from the root end left out: the root seam reaches the first bone's middle (x 32.5)
RNG = np.random.default_rng(11)
NOISE = RNG.random((H, W, 3)).astype(np.float32)


def bilinear_reference(src: np.ndarray, coords: np.ndarray) -> np.ndarray:
    """Continuous (x, y) coordinates (pixel centres at +0.5) sampled with map_coordinates."""
    rows, cols = coords[..., 1] - 0.5, coords[..., 0] - 0.5
    return np.stack([ndimage.map_coordinates(src[..., k].astype(np.float64), [rows, cols], order=1,
                                             mode="constant", cval=0.0)
                     for k in range(src.shape[2])], axis=-1)


@pytest.mark.parametrize("offset", [(0.5, 0.5), (0.25, -0.5), (-0.3, 0.7)])
def test_sampling_kernel_equals_map_coordinates(offset):
    src = np.concatenate([NOISE, np.ones((H, W, 1), np.float32)], axis=-1)
    gy, gx = np.mgrid[0:H, 0:W] + 0.5
    coords = np.stack([gx - offset[0], gy - offset[1]], axis=-1)
    inner = np.zeros((H, W), bool)
    inner[2:-2, 2:-2] = True
    got = sample_bilinear(src, (0, 0), coords, inner)
    want = bilinear_reference(src, coords)
    np.testing.assert_allclose(got[inner], want[inner], atol=1e-6)
    assert np.all(got[~inner] == 0)


def picture() -> np.ndarray:
    """Opaque noise everywhere (premultiplied float RGBA): every sample position matters."""
    return np.concatenate([NOISE, np.ones((H, W, 1), np.float32)], axis=-1)


def translated(offset, cage_generator: str) -> np.ndarray:
    x0, y0, x1, y1 = BOX
    bones = [[20.0, 30.0], [45.0, 30.0], [70.0, 30.0]]
    pose = [[x + offset[0], y + offset[1]] for x, y in bones]
    spec = posecore.load_spec({
        "version": 1, "fill": "diffusion", "cage_generator": cage_generator,
        "parts": [{"name": "p", "mode": "translate", "bones": bones, "pose": pose,
                   "selection": [{"op": "add", "polygon": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]}]}]})
    doc = posecore.Document.single(picture(), PixelFormat("float32", 4, True))
    return posecore.apply_spec(doc, spec).composite


@pytest.mark.parametrize("cage_generator", ["bones", "bones-rigid"])
@pytest.mark.parametrize("offset", [(0.5, 0.5), (0.5, -0.25)])
def test_half_pixel_translation_is_one_bilinear_remap(offset, cage_generator):
    out = translated(offset, cage_generator)
    x0, y0, x1, y1 = BOX
    gy, gx = np.mgrid[0:H, 0:W] + 0.5
    want = bilinear_reference(picture(), np.stack([gx - offset[0], gy - offset[1]], axis=-1))
    # away from the part's edge, and from its root end: there the root-seam rule (posecore.selection
    # .art.leave_root_seam) leaves pixels that continue the body (here: noise of a matching colour)
    inner = (slice(y0 + 3, y1 - 3), slice(x0 + ROOT_CLEARANCE, x1 - 3))
    diff = np.abs(out[inner][..., :3] - want[inner][..., :3])
    assert diff.max() < 1e-4, f"max |diff| {diff.max():.4f}; {int((diff > 1e-4).sum())} samples differ"
    # the picture is not the translated copy's nearest-neighbour reading either way
    nearest = picture()[inner][..., :3]
    assert np.abs(out[inner][..., :3] - nearest).max() > 0.1


def grid_mesh(n: int, m: int, shift=(0.5, 0.5)):
    """Vertices on pixel centres (or ``shift``ed), two triangles per square, both diagonals."""
    gy, gx = np.mgrid[0:n, 0:m]
    pts = np.column_stack([gx.ravel() + shift[0], gy.ravel() + shift[1]]).astype(np.float64)
    tris = []
    for r in range(n - 1):
        for c in range(m - 1):
            a, b, d, e = r * m + c, r * m + c + 1, (r + 1) * m + c, (r + 1) * m + c + 1
            tris += [[a, b, e], [a, e, d]] if (r + c) % 2 else [[a, b, d], [b, e, d]]
    return pts, np.array(tris)


@pytest.mark.parametrize("shift", [(0.5, 0.5), (0.5, 0.0), (0.0, 0.5)])
def test_rasterizer_leaves_no_crack_where_pixel_centres_sit_on_edges(shift):
    """Pixel centres on shared edges and on vertices (the ``harmonic-grid`` mesh has its vertices
    on pixel centres) belong to a triangle: the union covers the mesh's hull without a gap."""
    from posecore.warpers.raster import rasterize
    pts, tris = grid_mesh(9, 12, shift)
    attr = pts.copy()
    values, hit = rasterize(pts, tris, np.arange(len(tris)), attr, (0, 0, 14, 11))
    gy, gx = np.mgrid[0:11, 0:14] + 0.5
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    hull = (gx >= lo[0]) & (gx <= hi[0]) & (gy >= lo[1]) & (gy <= hi[1])
    assert hit[hull].all(), f"{int((hull & ~hit).sum())} pixel centres inside the mesh left uncovered"
    assert not hit[~hull].any()
    # and the interpolated rest position is the pixel centre itself (exact barycentrics)
    np.testing.assert_allclose(values[hit][:, 0], gx[hit], atol=1e-9)
    np.testing.assert_allclose(values[hit][:, 1], gy[hit], atol=1e-9)
