"""Selection sources: lasso ops, soft edges, alpha, mask, wand."""
import numpy as np
import pytest

from posecore import write_document
from posecore.document import Document
from posecore.errors import PosecoreError
from posecore.selection import select
from posecore.selection.lasso import rasterize_polygon
from posecore.spec import load_spec


def steps(entries, base=None):
    spec = load_spec({"version": 1, "parts": [{"selection": entries, "bones": [[0, 0], [1, 1]],
                                               "pose": [[0, 0], [1, 1]]}]}, base_dir=base)
    return spec.parts[0].selection


LAYER = np.zeros((100, 120, 4), np.float32)


def test_lasso_area_and_soft_edge():
    cov = rasterize_polygon(np.array([[10.0, 10.0], [70.3, 10.0], [70.3, 50.6], [10.0, 50.6]]), 100, 120)
    # coverage integrates to the area, within 1/32 per edge pixel (16-sample quantisation)
    assert abs(cov.sum() - 60.3 * 40.6) < (40 + 60) / 32
    assert abs(cov[30, 70] - 0.3) < 0.05 and abs(cov[50, 30] - 0.6) < 0.05  # antialiased edges
    assert cov[30, 40] == 1 and cov[5, 5] == 0


def test_ops_apply_in_order():
    a = {"op": "add", "polygon": [[10, 10], [60, 10], [60, 60], [10, 60]]}
    b = {"op": "add", "polygon": [[40, 10], [90, 10], [90, 60], [40, 60]]}
    sub = dict(b, op="subtract")
    inter = dict(b, op="intersect")
    union = select(LAYER, steps([a, b])).coverage
    diff = select(LAYER, steps([a, sub])).coverage
    both = select(LAYER, steps([a, inter])).coverage
    assert union[30, 20] == 1 and union[30, 80] == 1
    assert diff[30, 20] == 1 and diff[30, 50] == 0 and diff[30, 80] == 0
    assert both[30, 20] == 0 and both[30, 50] == 1 and both[30, 80] == 0


def test_self_intersecting_lasso_uses_even_odd():
    # a bow-tie: two triangles (left and right) meeting at the centre, both selected
    cov = rasterize_polygon(np.array([[10.0, 10.0], [90.0, 90.0], [90.0, 10.0], [10.0, 90.0]]), 100, 100)
    assert cov[50, 20] == 1 and cov[50, 80] == 1
    assert cov[20, 50] == 0 and cov[80, 50] == 0
    # a pentagram's centre is wound twice: even-odd leaves it out
    ang = np.radians(np.arange(5) * 144 - 90)
    star = np.column_stack([50 + 40 * np.cos(ang), 50 + 40 * np.sin(ang)])
    cov = rasterize_polygon(star, 100, 100)
    assert cov[50, 50] == 0 and cov[15, 50] == 1


def test_selection_is_clipped_to_the_image():
    cov = select(LAYER, steps([{"op": "add", "polygon": [[-50, -50], [30, -50], [30, 30], [-50, 30]]}])).coverage
    assert cov.shape == (100, 120)
    assert cov[:29, :29].min() == 1


def test_alpha_threshold_selects_opaque_pixels_and_their_fringe():
    layer = np.zeros((50, 50, 4), np.float32)
    layer[10:20, 10:20] = 1.0
    layer[10:20, 20] = 0.2  # antialiased fringe
    cov = select(layer, steps([{"op": "add", "alpha": 0.5}])).coverage
    assert cov[15, 15] == 1 and cov[15, 20] == 1 and cov[15, 30] == 0


def test_mask_file(tmp_path):
    mask = np.zeros((100, 120, 4), np.float32)
    mask[20:40, 30:60] = 1.0
    write_document(tmp_path / "mask.png", Document.single(mask))
    cov = select(LAYER, steps([{"op": "add", "mask": "mask.png"}], base=tmp_path)).coverage
    assert cov[30, 40] == 1 and cov[10, 10] == 0
    small = np.ones((10, 10, 4), np.float32)
    write_document(tmp_path / "small.png", Document.single(small))
    with pytest.raises(PosecoreError, match="mask is 10x10, the layer is 120x100"):
        select(LAYER, steps([{"op": "add", "mask": "small.png"}], base=tmp_path))


def test_magic_wand_is_contiguous_within_tolerance():
    layer = np.zeros((60, 90, 4), np.float32)
    layer[10:50, 10:40] = [0.8, 0.2, 0.2, 1.0]
    layer[10:50, 25:40, 0] = 0.75           # within tolerance of the seed colour
    layer[10:50, 50:80] = [0.8, 0.2, 0.2, 1.0]  # same colour, not connected
    cov = select(layer, steps([{"op": "add", "wand": {"seed": [12, 12], "tolerance": 0.1}}])).coverage
    assert cov[30, 20] == 1 and cov[30, 30] == 1 and cov[30, 60] == 0
    cov = select(layer, steps([{"op": "add", "wand": {"seed": [12, 12], "tolerance": 0.01}}])).coverage
    assert cov[30, 20] == 1 and cov[30, 30] == 0
    with pytest.raises(PosecoreError, match="outside the 90x60 image"):
        select(layer, steps([{"op": "add", "wand": {"seed": [500, 12]}}]))


def test_pieces_the_lasso_cut_off_travel_with_the_part_but_the_body_does_not():
    from posecore.selection import capture_severed
    layer = np.zeros((100, 200, 4), np.float32)
    layer[20:80, 0:60] = 1.0        # the body, which the lasso cuts into at the shoulder
    layer[45:55, 60:170] = 1.0      # the arm
    layer[47:53, 170:180] = 1.0     # a fingertip the lasso misses
    cov = rasterize_polygon(np.array([[50.0, 40.0], [168.0, 40.0], [168.0, 60.0], [50.0, 60.0]]), 100, 200)
    out = capture_severed(layer, cov)
    assert out[50, 175] == 1.0                       # the fingertip joins the part
    assert out[30, 20] == 0.0 and out[50, 40] == 0.0  # the body stays
    assert np.array_equal(out[cov > 0], cov[cov > 0])  # the selection itself is unchanged
