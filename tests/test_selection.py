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


def _continues_body_reference(px, body, where, reach):
    """The definition of ``continues_body`` as a loop over every shift on the whole box."""
    from posecore.selection.art import SAME_ART
    straight = px[..., :3] / np.maximum(px[..., 3:4], 1e-6)
    h, w = body.shape
    out = np.zeros((h, w), bool)
    for dy in range(-reach, reach + 1):
        for dx in range(-reach, reach + 1):
            if dy * dy + dx * dx > reach * reach:
                continue
            ys, xs = slice(max(dy, 0), h + min(dy, 0)), slice(max(dx, 0), w + min(dx, 0))
            yd, xd = slice(max(-dy, 0), h + min(-dy, 0)), slice(max(-dx, 0), w + min(-dx, 0))
            close = np.abs(straight[yd, xd] - straight[ys, xs]).max(axis=-1) <= SAME_ART
            out[yd, xd] |= body[ys, xs] & close
    return out & where


@pytest.mark.parametrize("seed", range(6))
def test_continues_body_looks_only_at_the_band_and_gives_the_reference_answer(seed):
    from posecore.selection.art import continues_body
    rng = np.random.default_rng(seed)
    h, w = rng.integers(11, 60, 2)   # the loop needs the box wider than the reach
    a = rng.choice([0.0, 0.3, 1.0], (h, w, 1)).astype(np.float32)
    # few colours, so that "the same colour" happens often, some just beyond SAME_ART
    px = (rng.choice([0.1, 0.2, 0.21, 0.33, 0.8], (h, w, 3)) * a).astype(np.float32)
    px = np.concatenate([px, a], axis=-1)
    body = rng.random((h, w)) < 0.4
    where = rng.random((h, w)) < 0.3
    for reach in (0, 1, 3, 10):
        got = continues_body(px, body, where, reach)
        assert got.dtype == bool and np.array_equal(got, _continues_body_reference(px, body, where, reach))


def test_continues_body_on_a_drawn_arm_at_the_root():
    from posecore.selection.art import continues_body
    from posecore_bench import pose_family as pf
    fig, lassos, _ = pf.family(pf.TUNE_SEED, quick=True)[0]
    image = pf.draw(fig, fig.joints)[0].astype(np.float32)
    cov = rasterize_polygon(lassos[2][1], *image.shape[:2])       # a lasso that cuts into the torso
    body = (image[..., 3] >= 0.5) & (cov <= 0)
    from scipy import ndimage
    where = (cov > 0) & (image[..., 3] >= 0.5) & (ndimage.distance_transform_edt(~body) <= 5)
    assert where.sum() > 20
    got = continues_body(image, body, where, 10)
    assert got.any() and np.array_equal(got, _continues_body_reference(image, body, where, 10))


def test_dilate8_is_a_3x3_binary_dilation():
    from scipy import ndimage
    from posecore.selection.art import dilate8
    rng = np.random.default_rng(3)
    for _ in range(50):
        m = rng.random(tuple(rng.integers(1, 25, 2))) < rng.random() * 0.3
        assert np.array_equal(dilate8(m), ndimage.binary_dilation(m, structure=np.ones((3, 3), bool)))


def test_lasso_coverage_is_exact_sixteenths_and_the_same_in_a_window():
    rng = np.random.default_rng(7)
    for _ in range(40):
        poly = rng.uniform(-10, 90, (int(rng.integers(3, 30)), 2))
        whole = rasterize_polygon(poly, 70, 80)
        assert np.array_equal(whole * 16, np.round(whole * 16))    # k / 16 of 16 samples
        x0, y0, x1, y1 = (int(v) for v in rng.integers(0, 35, 4) * [1, 1, 2, 2])
        assert np.array_equal(rasterize_polygon(poly, 70, 80, (x0, y0, x1, y1)), whole[y0:y1, x0:x1])
    # even-odd by brute force at the 16 rook samples of each pixel
    from posecore.selection.lasso import ROOKS
    poly = rng.uniform(0, 30, (12, 2))
    cov = rasterize_polygon(poly, 30, 30)
    yy, xx = np.mgrid[0:30, 0:30]
    inside = np.zeros((30, 30))
    for sx, sy in ROOKS:
        pts = np.column_stack([(xx + sx).ravel(), (yy + sy).ravel()])
        # even-odd: count crossings of a ray to the right
        a, b = poly, np.roll(poly, -1, axis=0)
        py = pts[:, 1:2]
        crosses = ((a[:, 1] <= py) != (b[:, 1] <= py))
        xc = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / np.where(b[:, 1] == a[:, 1], 1, b[:, 1] - a[:, 1])
        inside += ((crosses & (xc > pts[:, 0:1])).sum(axis=1) % 2).reshape(30, 30)
    assert np.abs(cov - inside / 16).max() <= 1 / 16 + 1e-6
