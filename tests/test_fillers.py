"""Hole-fillers on synthetic arrays: the rules every filler obeys, and what each is good for."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import ndimage

from posecore import plugins
from posecore.fillers import exemplar, illustration, patterns
from posecore.fillers.auto import choose
from posecore.fillers.diffusion import weighted_harmonic

ALL = ["none", "diffusion", "exemplar", "illustration", "auto"]
FILLING = ["diffusion", "exemplar", "illustration", "auto"]


def filler(name):
    return plugins.get("hole_fillers", name)


def disc(h, w, cy, cx, r):
    yy, xx = np.mgrid[:h, :w]
    return (yy - cy) ** 2 + (xx - cx) ** 2 < r * r


def premul(rgb, a):
    out = np.zeros(rgb.shape[:2] + (4,), np.float32)
    out[..., :3] = rgb * a[..., None]
    out[..., 3] = a
    return out


def restored_in_hole(truth, hole, junk=0.0, name="illustration"):
    """``truth`` with ``hole`` overwritten by ``junk`` (never to be read), filled by ``name``:
    the share of the hole's pixels within 24/255 of the truth on every channel, and the fill."""
    layer = truth.copy()
    layer[hole] = junk
    out = filler(name).fill(layer, hole, hole.copy())
    share = float(np.mean(np.abs(out - truth).max(axis=-1)[hole] <= 24 / 255))
    return share, out


def noisy_body(h=96, w=96, seed=0):
    """An opaque, textured layer (blocky random colours)."""
    rng = np.random.default_rng(seed)
    rgb = rng.random((h // 4, w // 4, 3)).repeat(4, 0).repeat(4, 1)
    return premul(rgb, np.ones((h, w)))


def stripes(h, w, period=8):
    xx = np.mgrid[:h, :w][1]
    on = ((xx % period) < period // 2).astype(np.float64)
    rgb = np.stack([on, 0.2 + 0.0 * on, 1.0 - on], axis=-1)
    return premul(rgb, np.ones((h, w)))


def arm_scene(h=120, w=120):
    """A body (x >= 60) on transparent ground; an arm (x in [30, 80), y in [20, 100)) over both.

    Returns the layer with the arm taken off (junk left in its footprint), the hole (the whole
    footprint: the arm moved away) and the body colour.
    """
    body = np.array([0.2, 0.6, 0.9])
    rgb = np.zeros((h, w, 3))
    a = np.zeros((h, w))
    rgb[:, 60:] = body
    a[:, 60:] = 1.0
    foot = np.zeros((h, w), bool)
    foot[20:100, 30:80] = True
    layer = premul(rgb, a)
    layer[foot] = (0.9, 0.1, 0.1, 1.0)  # remnants of the red arm: must never show up
    return layer, foot, body


def test_the_built_in_fillers_are_registered():
    assert set(ALL) <= set(plugins.registry().names("hole_fillers"))
    for name in ALL:
        assert filler(name).name == name


@pytest.mark.parametrize("name", ALL)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_only_the_hole_changes_bit_for_bit(name, seed):
    rng = np.random.default_rng(seed)
    h, w = 64, 80
    a = (rng.random((h, w)) > 0.3) * rng.random((h, w))
    layer = premul(rng.random((h, w, 3)), a.astype(np.float64))
    avoid = ndimage.binary_dilation(rng.random((h, w)) > 0.97, iterations=4)
    hole = avoid & (rng.random((h, w)) > 0.3)
    before = layer.copy()
    out = filler(name).fill(layer, hole, avoid)
    assert out.shape == layer.shape and out.dtype == np.float32
    np.testing.assert_array_equal(layer, before)  # input untouched
    assert np.array_equal(out[~hole].view(np.uint32), layer[~hole].view(np.uint32))
    assert np.all(np.isfinite(out)) and out.min() >= 0.0 and out.max() <= 1.0
    # premultiplied: colour never exceeds alpha
    assert np.all(out[..., :3] <= out[..., 3:] + 1e-6)


@pytest.mark.parametrize("name", ALL)
def test_empty_hole_changes_nothing(name):
    layer = noisy_body(32, 32)
    hole = np.zeros((32, 32), bool)
    out = filler(name).fill(layer, hole, hole.copy())
    np.testing.assert_array_equal(out, layer)


@pytest.mark.parametrize("name", FILLING)
def test_result_does_not_depend_on_what_lies_in_avoid(name):
    """Nothing inside ``avoid`` is read: two different junk contents give bit-identical fills."""
    layer = stripes(96, 96)
    layer[8:32, 60:92] = noisy_body(24, 32, seed=4)
    avoid = disc(96, 96, 48, 40, 20)
    hole = avoid & disc(96, 96, 48, 44, 15)
    junk1, junk2 = layer.copy(), layer.copy()
    junk1[avoid] = (1.0, 0.0, 1.0, 1.0)
    junk2[avoid] = (0.0, 0.0, 0.0, 0.0)
    out1 = filler(name).fill(junk1, hole, avoid)
    out2 = filler(name).fill(junk2, hole, avoid)
    assert np.array_equal(out1[hole].view(np.uint32), out2[hole].view(np.uint32))
    # and the unique colour never reaches the hole
    magenta = (out1[..., 0] > 0.9) & (out1[..., 1] < 0.1) & (out1[..., 2] > 0.9)
    assert not magenta[hole].any()


@pytest.mark.parametrize("name", FILLING)
def test_vacated_area_over_empty_ground_turns_transparent_and_over_body_opaque(name):
    layer, hole, body = arm_scene()
    out = filler(name).fill(layer, hole, hole.copy())
    xx = np.mgrid[:120, :120][1]
    outside = hole & (xx < 50)
    inside = hole & (xx >= 70)
    assert outside.sum() > 1000 and inside.sum() > 500
    assert np.all(out[outside, 3] == 0.0), "the arm's old place over empty ground must be clear"
    assert np.all(out[outside, :3] == 0.0)
    assert np.all(out[inside, 3] == 1.0), "the arm's old place over the body must be opaque"
    np.testing.assert_allclose(out[inside, :3], np.broadcast_to(body, (inside.sum(), 3)), atol=1e-4)
    # the red arm never shows up anywhere in the hole
    assert np.all(out[hole, 0] <= out[hole, 3] * 0.25)
    # the new silhouette edge is crisp: at most ~2 px of partial alpha per row
    partial = hole & (out[..., 3] > 0) & (out[..., 3] < 1)
    assert partial.sum(axis=1).max() <= 3


@pytest.mark.parametrize("name", FILLING)
def test_no_transparent_pixel_inside_an_opaque_body(name):
    layer = noisy_body(96, 96, seed=3)
    avoid = disc(96, 96, 50, 45, 24)
    hole = avoid & ~disc(96, 96, 30, 45, 14)  # part of the footprint still covered
    junk = layer.copy()
    junk[avoid] = 0.0  # the part taken off leaves nothing behind
    out = filler(name).fill(junk, hole, avoid)
    assert np.all(out[hole, 3] == 1.0)


def test_diffusion_reproduces_a_constant_colour():
    layer = premul(np.broadcast_to([0.3, 0.5, 0.7], (64, 64, 3)).copy(), np.ones((64, 64)))
    avoid = disc(64, 64, 30, 30, 18)
    hole = disc(64, 64, 30, 30, 14)
    junk = layer.copy()
    junk[avoid] = (1, 0, 0, 1)
    out = filler("diffusion").fill(junk, hole, avoid)
    np.testing.assert_allclose(out[hole], layer[hole], atol=1e-6)


@pytest.mark.parametrize("translucent", [1.0, 0.4])
def test_diffusion_reproduces_a_linear_colour_field(translucent):
    h, w = 64, 96
    yy, xx = np.mgrid[:h, :w].astype(np.float64)
    rgb = np.stack([xx / w, 0.25 + 0.5 * yy / h, 1 - xx / w], axis=-1)
    layer = premul(rgb, np.full((h, w), translucent))
    avoid = disc(h, w, 32, 48, 25)
    hole = avoid & (xx > 30)
    junk = layer.copy()
    junk[avoid] = 0.0
    out = filler("diffusion").fill(junk, hole, avoid)
    np.testing.assert_allclose(out[hole], layer[hole], atol=2e-5)


def test_weighted_harmonic_closed_form_and_dead_components():
    # 1-D strip between known 0 (left) and known 1 (right): a linear ramp
    domain = np.zeros((3, 12), bool)
    domain[:, 1:11] = True
    known = ~domain
    values = np.zeros((3, 12))
    values[:, 11] = 1.0
    x = weighted_harmonic(domain, known, np.ones((3, 12)), values)[:, 0].reshape(3, 10)
    np.testing.assert_allclose(x, np.tile(np.arange(1, 11) / 11.0, (3, 1)), atol=1e-12)
    # weight 0 on the right makes it a wall: everything takes the left value
    wts = np.ones((3, 12))
    wts[:, 11] = 0.0
    x = weighted_harmonic(domain, known, wts, values)[:, 0]
    np.testing.assert_allclose(x, 0.0, atol=1e-12)
    # no source at all: the default
    x = weighted_harmonic(domain, known, np.zeros((3, 12)), values, default=0.25)[:, 0]
    np.testing.assert_allclose(x, 0.25)


def test_coarse_weighted_harmonic_is_close_to_the_exact_fill_on_a_large_domain():
    """``coarse=True`` (2x coarser grid, bilinear read-back) on a disc of ~20k pixels: a smooth
    field comes back within 4/255 (a linear one exactly), a constant one exactly; small domains
    are solved exactly."""
    from posecore.fillers import diffusion
    h = w = 200
    yy, xx = np.mgrid[:h, :w]
    domain = disc(h, w, 100, 100, 80)
    assert domain.sum() > diffusion.COARSE_ABOVE
    field = np.stack([np.sin(xx / 40.0) * 0.4 + 0.5, (yy + xx) / 400.0], -1)
    exact = weighted_harmonic(domain, ~domain, np.ones((h, w)), field)
    rough = weighted_harmonic(domain, ~domain, np.ones((h, w)), field, coarse=True)
    assert np.abs(rough - exact).max() < 4 / 255
    np.testing.assert_allclose(rough[:, 1], exact[:, 1], atol=1e-9)
    assert np.abs(rough - exact).max() > 0.0  # it did take the coarse path
    const = weighted_harmonic(domain, ~domain, np.ones((h, w)), np.full((h, w), 0.3), coarse=True)
    np.testing.assert_allclose(const, 0.3, atol=1e-12)
    small = disc(h, w, 100, 100, 20)
    np.testing.assert_array_equal(weighted_harmonic(small, ~small, np.ones((h, w)), field, coarse=True),
                                  weighted_harmonic(small, ~small, np.ones((h, w)), field))


def test_diffusion_keeps_a_translucent_layer_translucent():
    layer = premul(np.broadcast_to([0.2, 0.4, 0.8], (48, 48, 3)).copy(), np.full((48, 48), 0.4))
    hole = disc(48, 48, 24, 24, 12)
    out = filler("diffusion").fill(layer, hole, hole.copy())
    np.testing.assert_allclose(out[hole, 3], 0.4, atol=1e-6)
    np.testing.assert_allclose(out[hole, :3], layer[hole, :3], atol=1e-6)


@pytest.mark.parametrize("name", FILLING)
def test_footprint_enclosing_the_image_leaves_it_clear(name):
    layer = noisy_body(32, 32)
    hole = np.zeros((32, 32), bool)
    hole[8:24, 8:24] = True
    avoid = np.ones((32, 32), bool)  # nothing may be sampled
    out = filler(name).fill(layer, hole, avoid)
    assert np.all(out[hole] == 0.0)
    np.testing.assert_array_equal(out[~hole], layer[~hole])


def stripe_errors(names, period):
    """Mean squared error per filler on a disc hole in ``stripes`` (hole pixels junk)."""
    layer = stripes(128, 128, period=period)
    hole = disc(128, 128, 64, 64, 22)
    junk = layer.copy()
    junk[hole] = 0.5
    return {name: float(np.mean((filler(name).fill(junk, hole, hole.copy())[hole] - layer[hole]) ** 2))
            for name in names}


def test_exemplar_reproduces_stripes_better_than_diffusion():
    err = stripe_errors(("diffusion", "exemplar"), 8)
    assert err["exemplar"] < 0.3 * err["diffusion"], err
    layer = stripes(128, 128, period=8)
    hole = disc(128, 128, 64, 64, 22)
    junk = layer.copy()
    junk[hole] = 0.5
    # the synthesised hole keeps the texture's contrast (diffusion flattens it)
    out = filler("exemplar").fill(junk, hole, hole.copy())
    assert out[hole, 0].std() > 0.8 * layer[hole, 0].std()


def test_exemplar_is_deterministic():
    layer = stripes(64, 64, period=6)
    hole = disc(64, 64, 32, 32, 10)
    a = filler("exemplar").fill(layer, hole, hole.copy())
    b = filler("exemplar").fill(layer, hole, hole.copy())
    assert np.array_equal(a, b)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_exemplar_source_patches_lie_inside_the_image_and_outside_avoid(seed):
    rng = np.random.default_rng(seed)
    h, w = 40, 50
    known = ~ndimage.binary_dilation(rng.random((h, w)) > 0.985, iterations=2)
    hole = ~known & (rng.random((h, w)) > 0.5)
    lv = exemplar._Level(np.zeros((h, w, 4), np.float32), known, hole,
                         np.zeros((h, w), np.float32), exemplar.R)
    r = exemplar.R
    assert lv.srcy.size > 0
    for y, x in zip(lv.srcy, lv.srcx):
        assert r <= y < h - r and r <= x < w - r
        assert known[y - r:y + r + 1, x - r:x + r + 1].all()
    # and every centre that qualifies is offered
    count = sum(known[y - r:y + r + 1, x - r:x + r + 1].all()
                for y in range(r, h - r) for x in range(r, w - r))
    assert count == lv.srcy.size


@pytest.mark.parametrize("kind", ["flat", "stripes"])
def test_auto_gives_exactly_what_its_choice_gives(kind):
    layer = stripes(64, 64) if kind == "stripes" else \
        premul(np.broadcast_to([0.3, 0.6, 0.2], (64, 64, 3)).copy(), np.ones((64, 64)))
    hole = disc(64, 64, 32, 32, 10)
    picked = choose(layer, hole, hole)
    assert picked == "illustration"
    a = filler("auto").fill(layer, hole, hole.copy())
    b = filler(picked).fill(layer, hole, hole.copy())
    assert np.array_equal(a, b)


def test_none_clears_the_hole():
    layer = noisy_body(32, 32)
    hole = disc(32, 32, 16, 16, 8)
    out = filler("none").fill(layer, hole, hole.copy())
    assert np.all(out[hole] == 0.0)


# --------------------------------------------------------------------------- illustration

INK = np.array([0.1, 0.08, 0.12])


def outlined_box(h, w, box, body, width=3, backdrop=None):
    """A flat-colour rectangle ``box = (y0, y1, x0, x1)`` with an inner ink outline ``width`` px wide.

    ``backdrop``: None (transparent) or an RGB colour for an opaque ground.
    """
    y0, y1, x0, x1 = box
    rgb = np.zeros((h, w, 3))
    a = np.zeros((h, w))
    if backdrop is not None:
        rgb[:] = backdrop
        a[:] = 1.0
    yy, xx = np.mgrid[:h, :w]
    outer = (yy >= y0) & (yy < y1) & (xx >= x0) & (xx < x1)
    inner = (yy >= y0 + width) & (yy < y1 - width) & (xx >= x0 + width) & (xx < x1 - width)
    rgb[outer] = INK
    a[outer] = 1.0
    rgb[inner] = body
    return premul(rgb, a)


def test_illustration_continues_an_outline_straight_across_a_hole():
    """A vertical ink edge cut by a horizontal band: the line and both sides come back exactly."""
    h, w = 96, 120
    truth = outlined_box(h, w, (-10, h + 10, 60, w + 10), [0.9, 0.5, 0.2])
    hole = np.zeros((h, w), bool)
    hole[36:60, 30:100] = True  # a band across the edge, taller than the line is wide
    share, out = restored_in_hole(truth, hole, junk=(1.0, 0.0, 1.0, 1.0))
    assert share > 0.97, share
    # the line crosses: every row of the hole has ink within a pixel of x in [60, 63)
    dark = (out[..., :3].sum(-1) < 0.5) & (out[..., 3] > 0.9)
    assert all(dark[y, 59:64].sum() >= 2 for y in range(36, 60))
    # left of the line the ground stays clear, right of it the body is its flat colour
    assert np.all(out[36:60, 30:56, 3] == 0.0)
    np.testing.assert_allclose(out[36:60, 66:100, :3], np.broadcast_to([0.9, 0.5, 0.2], (24, 34, 3)),
                               atol=1e-4)


def test_illustration_turns_the_corner_of_an_outlined_box():
    """The arm covered the box's corner: the two outlines meet again at a sharp corner."""
    h, w = 120, 120
    truth = outlined_box(h, w, (30, h + 10, -10, 80), [0.3, 0.7, 0.4])
    hole = disc(h, w, 32, 80, 16)
    share, _ = restored_in_hole(truth, hole, junk=(1.0, 0.0, 1.0, 1.0))
    assert share > 0.9, share


def test_illustration_closes_an_outline_whose_whole_side_was_covered():
    """The arm lay along the box's right side: top and bottom outlines enter the hole from the
    left, parallel; they are joined by a straight side inside the hole (a U turn), the body
    fills up to it and the ground beyond stays clear."""
    h, w = 120, 120
    truth = outlined_box(h, w, (20, 100, 10, 72), [0.3, 0.7, 0.4])
    hole = np.zeros((h, w), bool)
    hole[10:110, 54:78] = True
    layer = truth.copy()
    layer[hole] = (1.0, 0.0, 1.0, 1.0)
    out = filler("illustration").fill(layer, hole, hole.copy())
    dark = (out[..., :3].sum(-1) < 0.5) & (out[..., 3] > 0.5)
    cols = [np.flatnonzero(dark[y, 54:78]).mean() + 54 for y in range(30, 90)]
    assert np.ptp(cols) <= 1.0, cols  # one straight vertical side ...
    assert 60 <= np.mean(cols) <= 76, np.mean(cols)  # ... inside the hole
    for y in (21, 98):  # the top and bottom outlines run on to it
        assert dark[y, 54:int(np.mean(cols))].all(), y
    side = int(round(np.mean(cols)))
    np.testing.assert_allclose(out[30:90, 54:side - 3, :3],
                               np.broadcast_to([0.3, 0.7, 0.4], (60, side - 57, 3)), atol=1e-4)
    assert np.all(out[30:90, side + 4:78] == 0.0)


def test_a_u_turn_reaches_a_side_the_hole_covers_only_beyond_the_ends():
    """The hole starts a few px past where the side's two outlines enter it (the arm's edge
    ran at a slant): a side drawn close to the ends would lie outside the hole, one pushed
    on lies inside it.  The U turn is the farthest that fits, not none at all."""
    from posecore.fillers import strokes
    from posecore.fillers.regions import End
    domain = np.zeros((80, 80), bool)
    domain[8:13, 20:60] = True   # where the top outline enters ...
    domain[58:63, 20:60] = True  # ... and the bottom one
    domain[5:66, 32:60] = True   # the covered side lies only this far on
    away = ndimage.distance_transform_edt(~domain)

    def end(row):
        return End(np.array([row, 20.0]), np.array([0.0, 1.0]), 0.0, np.zeros(3), 0, 1)
    pts = strokes.curve(end(10.0), end(60.0), away)
    assert pts is not None
    side = pts[(pts[:, 0] > 25) & (pts[:, 0] < 45)]
    assert side.size and np.ptp(side[:, 1]) < 0.5, side  # one straight side ...
    assert 50 <= side[:, 1].mean() <= 60, side[:, 1].mean()  # ... as far on as the hole allows
    y, x = np.round(pts[:, 0]).astype(int), np.round(pts[:, 1]).astype(int)
    assert (away[y, x] <= strokes.SLACK).mean() >= 0.98


def u_turn_across_a_box(width):
    """The curve joining two parallel line ends of ``width`` (0: boundaries without ink) that
    enter a 61 x 40 px hole from its left side, 50 px apart, and the distance to the hole."""
    from posecore.fillers import strokes
    from posecore.fillers.regions import End
    domain = np.zeros((80, 80), bool)
    domain[5:66, 20:60] = True
    away = ndimage.distance_transform_edt(~domain)
    ends = [End(np.array([row, 20.0]), np.array([0.0, 1.0]), width, np.zeros(3), 0, 1) for row in (10.0, 60.0)]
    pts = strokes.curve(ends[0], ends[1], away)
    assert pts is not None
    return pts, away


def test_a_u_turn_side_without_ink_leaves_the_holes_rim_to_the_ground():
    """A covered side that is a boundary without ink (soft shading: body against ground)
    is pushed to the hole's far end but leaves the ground the hole's last two pixels (the
    footprint's antialiased rim lies over the ground beyond the body); a side of ink is
    pushed to where its outer edge still lies on the hole's pixels."""
    last = 59  # the hole's last column

    def side(width):
        pts, _ = u_turn_across_a_box(width)
        return pts[(pts[:, 0] > 25) & (pts[:, 0] < 45), 1]
    bare, inked = side(0.0), side(3.0)
    assert np.ptp(bare) < 0.5 and np.ptp(inked) < 0.5
    # the boundary runs between pixel centres: two whole hole pixels beyond it, not three
    assert last - 2.5 <= bare.mean() <= last - 1.5, bare.mean()
    assert last - 2.5 <= inked.mean() + 1.5 <= last + 0.5, inked.mean()  # the ink's outer edge


def test_a_u_turn_without_ink_rounds_its_corners_as_far_as_the_hole_allows():
    """A shaded body's silhouette under the arm (a boundary without ink) has round corners:
    where the hole has room, its U turn's corners are round, not square; an outlined
    side's corners stay as square as fits (see the outlined box test above)."""
    from posecore.fillers import strokes

    def u_turn(width):
        pts, away = u_turn_across_a_box(width)
        y, x = np.round(pts[:, 0]).astype(int), np.round(pts[:, 1]).astype(int)
        assert (away[y, x] <= strokes.SLACK).all()  # in the hole
        side = pts[(pts[:, 0] > 30) & (pts[:, 0] < 40), 1].mean()
        return min(np.linalg.norm(pts - corner, axis=1).min() for corner in ([10.0, side], [60.0, side]))
    assert u_turn(0.0) > 4.0  # the sharp corners cut off by a round
    assert u_turn(3.0) < 1.0


def test_a_u_turn_tries_no_side_beyond_the_hole():
    """Two parallel outlines entering a hole too narrow for their U turn (it ends 12 px past
    the ends, 20 px wide where they lie 50 apart): no side fits, and the search for one tries
    no side that lies farther than :data:`SLACK` (and a pixel) beyond the hole's deepest pixel,
    where every straight sample would lie outside it, not pushes all across the image."""
    from posecore.fillers import strokes
    from posecore.fillers.regions import End
    domain = np.zeros((200, 200), bool)
    domain[5:66, 20:32] = True
    domain[25:45, 20:32] = False  # the hole splits: no side joins the two ends inside it
    away = ndimage.distance_transform_edt(~domain)
    ends = [End(np.array([row, 20.0]), np.array([0.0, 1.0]), 0.0, np.zeros(3), 0, 1) for row in (10.0, 60.0)]
    tried = []
    rounded = strokes._rounded

    def spy(points, radius, n):
        tried.append(points[1][1])  # the side's column
        return rounded(points, radius, n)
    strokes._rounded = spy
    try:
        assert strokes.curve(ends[0], ends[1], away) is None
    finally:
        strokes._rounded = rounded
    assert tried and max(tried) <= 31 + strokes.SLACK + 1.0, max(tried)


def test_a_line_end_knows_the_region_beside_it_when_the_hole_runs_along_the_line():
    """An arm lay along the inside of a box's right outline: where the outline enters the hole,
    the body beside it is unknown for 20 px back along the line; the end still finds the body
    on one side and the backdrop on the other (so it pairs with the box's top outline)."""
    from posecore.fillers.regions import RING, classes, edge_mask, ink_mask, line_ends
    h, w = 120, 120
    rgba = outlined_box(h, w, (20, 125, -10, 80), [0.3, 0.7, 0.4]).astype(np.float64)
    domain = np.zeros((h, w), bool)
    domain[10:60, 60:90] = True  # the corner, outline and all
    domain[60:80, 60:76] = True  # the body beside the outline below it
    known = ~domain
    rgba[domain] = 0.0
    ink = ink_mask(rgba, known)
    near = ndimage.distance_transform_edt(~domain) <= RING
    cls, info = classes(rgba, known, ink, edge_mask(rgba, known), near & known)
    body = int(cls[90, 40])
    ground = int(cls[90, 100])
    assert not info[body]["clear"] and info[ground]["clear"]
    side = [e for e in line_ends(rgba, cls, ink, domain) if e.width > 0 and e.point[0] > 50]
    assert len(side) == 1 and side[0].direction[0] < -0.9, side
    assert {side[0].left, side[0].right} == {body, ground}, side


def test_a_line_end_keeps_its_direction_with_a_pattern_dot_stuck_to_the_line():
    """A wallpaper's dark dot touches a vertical outline just above the hole: the stroke's
    pixels near the entry are no longer one elongated line, yet the outline's end is found
    and points straight down the line (the dot is left over, not averaged in)."""
    from posecore.fillers.regions import RING, classes, edge_mask, ink_mask, line_ends
    h, w = 120, 120
    rgba = outlined_box(h, w, (-10, 130, 40, 130), [0.3, 0.7, 0.4],
                        backdrop=[0.9, 0.8, 0.6]).astype(np.float64)
    dot = disc(h, w, 54, 47, 4.5)
    rgba[dot, :3] = INK
    domain = np.zeros((h, w), bool)
    domain[60:100, 30:70] = True
    known = ~domain
    rgba[domain] = 0.0
    ink = ink_mask(rgba, known)
    assert ink[dot].all()  # the dot is ink, stuck to the line
    near = ndimage.distance_transform_edt(~domain) <= RING
    cls, info = classes(rgba, known, ink, edge_mask(rgba, known), near & known)
    top = [e for e in line_ends(rgba, cls, ink, domain) if e.width > 0 and e.point[0] < 62]
    assert len(top) == 1, top
    assert top[0].direction[0] > 0.99 and abs(top[0].point[1] - 41) < 1.5, top
    assert 2.0 <= top[0].width <= 4.5, top


def ink_beside_a_hole(rgba, *boxes):
    """Clear the pixels of ``boxes`` (row and column slices) of ``rgba`` in place, as a vacated
    area: ``(domain, known, ink)``, ``ink`` the ink mask of the known pixels."""
    from posecore.fillers.regions import ink_mask
    domain = np.zeros(rgba.shape[:2], bool)
    for box in boxes:
        domain[box] = True
    known = ~domain
    rgba[domain] = 0.0
    return domain, known, ink_mask(rgba, known)


def test_the_ink_mask_finds_an_outline_the_hole_runs_along():
    """An arm lay along the inside of a box's left outline: the known outline beside the hole
    is ink (its top-hat is not read through the unknown pixels' stand-in values, which
    continue the line into the hole as a dark band wider than the top-hat's square), and
    nothing else is."""
    rgba = outlined_box(120, 120, (20, 130, 40, 130), [0.3, 0.7, 0.4]).astype(np.float64)
    outline = np.abs(rgba[..., :3] - INK).max(axis=-1) < 0.02
    # along the inside of the left outline, and over it below
    domain, known, ink = ink_beside_a_hole(rgba, (slice(10, 100), slice(43, 60)), (slice(60, 100), slice(30, 60)))
    assert ink[outline & known].all()
    assert not ink[~outline].any()


def test_a_dark_strip_the_hole_left_of_a_region_is_not_ink():
    """A dark blue band (darker than the ink's limit, wider than an ink line) was covered by
    the arm but for a 4 px strip beside the light backdrop: read from the known pixels alone
    the strip is a thin dark stroke, yet it is not the outlines' colour, so it stays a region."""
    rgba = outlined_box(120, 120, (20, 130, 20, 130), [0.3, 0.7, 0.4]).astype(np.float64)
    rgba[30:110, 60:90, :3] = [0.1, 0.15, 0.45]  # a dark band inside the box
    # a hole over all of the band but its left 4 px
    domain, known, ink = ink_beside_a_hole(rgba, (slice(40, 100), slice(64, 100)))
    assert not ink[40:100, 60:64].any()
    assert ink[50:90, 20:23].all()  # the outline is ink


def test_an_outline_the_ink_mask_missed_beside_a_dark_region_gives_ink_line_ends():
    """A box's left outline runs between the backdrop and a dark lower half: the top-hat
    misses it there (the dark half is not light enough beside it), so that stretch of the
    outline is a thin class of the ink's colour.  Its line end is still an ink end, not the
    boundary of a region."""
    from posecore.fillers.continuation import continue_lines
    from posecore.fillers.regions import RING, classes, edge_mask
    rgba = outlined_box(120, 120, (20, 130, 40, 130), [0.3, 0.7, 0.4], width=4).astype(np.float64)
    rgba[60:126, 44:126, :3] = [0.25, 0.12, 0.3]  # the dark lower half
    outline = np.abs(rgba[..., :3] - INK).max(axis=-1) < 0.02
    # along the inside of the left outline, and over it below
    domain, known, ink = ink_beside_a_hole(rgba, (slice(40, 60), slice(44, 60)), (slice(70, 100), slice(30, 60)))
    assert not ink[100:126, 40:44].any()  # missed beside the dark half
    near = ndimage.distance_transform_edt(~domain) <= RING
    cls, info = classes(rgba, known, ink, edge_mask(rgba, known), near & known)
    assert any(np.abs(c["colour"] - INK).max() < 0.02 for c in info)  # the outline is a class
    ends, _ = continue_lines(rgba, known, cls, info, ink, domain)
    left = [e for e in ends if outline[int(round(e.point[0])), int(round(e.point[1]))] or e.point[1] < 46]
    below = [e for e in left if e.point[0] > 95]
    assert len(below) == 1 and below[0].width > 0, ends


def test_an_outline_whose_body_side_is_hidden_at_one_end_pairs_by_the_backdrop():
    """The hole ran along the inside of a torso's side outline, so where that outline enters
    it the body beside it is unknown; its known side is the backdrop, as at the top outline's
    end: the two are one ink line.  Without ink (two silhouette boundaries) the backdrop alone
    still does not make them one."""
    from dataclasses import replace

    from posecore.fillers.regions import End
    from posecore.fillers.strokes import compatible
    ink = np.array([0.1, 0.1, 0.1])
    top = End(np.array([20.0, 30.0]), np.array([0.0, 1.0]), 3.0, ink, 0, 1)  # backdrop above, body below
    side = End(np.array([90.0, 60.0]), np.array([-1.0, 0.0]), 3.0, ink, -1, 0)  # body side unknown
    assert compatible(top, side, clear={0})
    assert not compatible(replace(top, width=0.0), replace(side, width=0.0), clear={0})
    # a known body that differs still contradicts
    assert not compatible(top, replace(side, left=2), clear={0})


def test_illustration_never_samples_across_an_ink_line():
    """Two regions of different colours separated by ink: each side of the hole keeps its own colour."""
    h, w = 96, 96
    truth = outlined_box(h, w, (-10, h + 10, 48, w + 10), [0.2, 0.3, 0.9], backdrop=[0.95, 0.9, 0.2])
    hole = disc(h, w, 48, 50, 20)
    layer = truth.copy()
    layer[hole] = 0.0
    out = filler("illustration").fill(layer, hole, hole.copy())
    left = hole & (np.mgrid[:h, :w][1] < 42)
    right = hole & (np.mgrid[:h, :w][1] > 56)
    np.testing.assert_allclose(out[left, :3], np.broadcast_to([0.95, 0.9, 0.2], (left.sum(), 3)), atol=1e-4)
    np.testing.assert_allclose(out[right, :3], np.broadcast_to([0.2, 0.3, 0.9], (right.sum(), 3)), atol=1e-4)
    # diffusion, for comparison, mixes the two colours across the line
    mixed = filler("diffusion").fill(layer, hole, hole.copy())
    assert np.abs(mixed[left, :3] - [0.95, 0.9, 0.2]).max() > 0.1


def test_illustration_keeps_a_transparent_backdrop_transparent():
    """A flat body with an outline on a transparent ground; the hole straddles its edge."""
    h, w = 96, 96
    truth = outlined_box(h, w, (20, 80, 20, 60), [0.8, 0.3, 0.3])
    hole = disc(h, w, 50, 60, 16)
    layer = truth.copy()
    layer[hole] = (0.0, 1.0, 0.0, 1.0)
    out = filler("illustration").fill(layer, hole, hole.copy())
    ground = hole & (np.mgrid[:h, :w][1] >= 66)
    assert ground.sum() > 100 and np.all(out[ground] == 0.0)
    inside = hole & (np.mgrid[:h, :w][1] < 54)
    assert np.all(out[inside, 3] == 1.0)


def test_illustration_works_on_a_crop_around_the_hole():
    """What lies beyond the context margin cannot change the result (no whole-canvas passes)."""
    h, w = 200, 260
    layer = outlined_box(h, w, (40, 160, 40, 120), [0.5, 0.6, 0.9])
    hole = disc(h, w, 100, 120, 14)
    box = illustration.crop_box(hole)
    other = layer.copy()
    far = np.ones((h, w), bool)
    far[box] = False
    other[far] = (0.3, 0.1, 0.0, 1.0)
    a = filler("illustration").fill(layer, hole, hole.copy())
    b = filler("illustration").fill(other, hole, hole.copy())
    assert np.array_equal(a[hole].view(np.uint32), b[hole].view(np.uint32))
    assert box[0].stop - box[0].start < h and box[1].stop - box[1].start < w


def test_illustration_continues_a_cel_shadow_edge():
    """A hard shadow boundary (no ink) entering the hole runs on straight across it."""
    h, w = 96, 96
    yy, xx = np.mgrid[:h, :w]
    lit = (xx + 0.5 * yy) < 70
    rgb = np.where(lit[..., None], [0.9, 0.7, 0.5], [0.6, 0.45, 0.3])
    truth = premul(rgb, np.ones((h, w)))
    hole = disc(h, w, 40, 50, 15)
    share, _ = restored_in_hole(truth, hole)
    assert share > 0.93, share


def test_illustration_resynthesises_a_patterned_backdrop():
    """Two-colour stripes (many wallpaper-sized pieces per colour) are one patterned region:
    the hole gets stripes by patches (as exemplar does), not the flat fill of one colour."""
    err = stripe_errors(("diffusion", "illustration"), 16)
    assert err["illustration"] < 0.3 * err["diffusion"], err


def dotted(h, w, period, dot, back):
    """An opaque wallpaper of small antialiased dots (radius 0.3 ``period``) on ``back``."""
    yy, xx = np.mgrid[:h, :w] + 0.5
    d = np.hypot(xx % period - period / 2, yy % period - period / 2) - 0.3 * period
    m = np.clip(0.5 - d, 0, 1)[..., None]
    return premul(np.asarray(back) * (1 - m) + np.asarray(dot) * m, np.ones((h, w)))


@pytest.mark.parametrize("dot,body", [((0.15, 0.3, 0.4), None), ((0.3, 0.7, 0.2), (0.35, 0.75, 0.3))],
                         ids=["dark", "body-coloured"])
def test_illustration_resynthesises_a_wallpaper_of_small_dots(dot, body):
    """Dots too small to be regions (dark ones are taken as ink, lighter ones merge into the
    class around them or into a body of their colour beside the hole) are still a pattern: the
    hole gets dots by patches, not the flat fill of the backdrop."""
    truth = dotted(128, 128, 11.0, dot, (0.93, 0.69, 0.6))
    if body is not None:
        truth[:, :30] = premul(np.broadcast_to(body, (128, 30, 3)), np.ones((128, 30)))
    hole = disc(128, 128, 64, 64, 22)
    layer = truth.copy()
    layer[hole] = 0.0
    err = {name: float(np.mean((filler(name).fill(layer, hole, hole.copy())[hole] - truth[hole]) ** 2))
           for name in ("diffusion", "illustration")}
    assert err["illustration"] < 0.5 * err["diffusion"], err
    out = filler("illustration").fill(layer, hole, hole.copy())
    assert out[hole, 0].std() > 0.7 * truth[hole, 0].std()


@pytest.mark.parametrize("dot,back", [((0.3, 0.6, 0.3), (0.93, 0.69, 0.66)),
                                      ((0.49, 0.57, 0.24), (0.59, 0.59, 0.47))],
                         ids=["contrasting", "faint"])
def test_illustration_copies_a_wallpaper_of_large_dots_of_their_own_colour(dot, back):
    """Dots large enough to be regions (a class of their own, the backdrop around them one piece):
    the ring cuts them into parts of any size, yet measured whole they are alike, so they are a
    pattern and so is the ground they lie in; the hole gets them back copied along their period."""
    truth = dotted(128, 128, 16.0, dot, back)
    hole = disc(128, 128, 64, 64, 24)
    share, _ = restored_in_hole(truth, hole)
    assert share > 0.95, share


def test_the_ground_of_a_patterns_dots_and_the_dots_of_its_ground_are_the_pattern_too():
    """Dots of a class of their own in a ground class, a plain body beside them: when either
    the dots or the ground are a pattern, so is the other; the body is not."""
    h, w = 96, 96
    yy, xx = np.mgrid[:h, :w] + 0.5
    dot = np.hypot(xx % 16 - 8, yy % 16 - 8) < 5
    cls = np.where(dot, 1, 0)
    cls[:, :30] = 2
    colours = [np.array([0.93, 0.69, 0.6]), np.array([0.3, 0.6, 0.3]), np.array([0.4, 0.4, 0.8])]
    rgb = np.stack(colours)[cls]
    rgba = premul(rgb, np.ones((h, w))).astype(np.float64)
    info = [{"clear": False, "colour": c} for c in colours]
    near = (yy > 30) & (yy < 66)
    for pat, other in (([True, False, False], 1), ([False, True, False], 0)):
        got = patterns._grounds(cls, info, near, rgba, None, rgb, np.array(pat))
        assert got[other] and not got[2], (pat, got)


def test_a_wallpapers_pieces_off_the_ring_are_its_source_but_a_region_of_another_colour_is_not():
    """Checks away from the hole (regions that do not reach the ring, so without a class) are the
    pattern's to copy from; a disc of a colour near a mixture of the two (a head) is not."""
    from posecore.fillers.coverage import fill_domain
    from posecore.fillers.regions import RING, classes, edge_mask, ink_mask
    h, w = 128, 128
    yy, xx = np.mgrid[:h, :w]
    m = ((yy // 16 + xx // 16) % 2).astype(np.float64)[..., None]
    rgb = np.array([0.85, 0.66, 0.8]) * (1 - m) + np.array([0.56, 0.45, 0.26]) * m
    head = (yy - 22) ** 2 + (xx - 22) ** 2 < 12 ** 2
    rgb[head] = (0.9, 0.71, 0.57)
    hole = disc(h, w, 64, 64, 24)
    known = ~hole
    rgba = np.where(known[..., None], premul(rgb, np.ones((h, w))).astype(np.float64), 0.0)
    domain = fill_domain(hole, hole)
    from_hole = ndimage.distance_transform_edt(~domain)
    near = (from_hole <= RING) & known
    ink = ink_mask(rgba, known)
    cls, info = classes(rgba, known, ink, edge_mask(rgba, known), near)
    pat = patterns.patterned(cls, info, near, rgba, ink)
    assert pat.sum() == 2
    src = illustration.pattern_source(rgba, domain, ink, cls, info, pat)
    assert not src[head].any()
    away = ndimage.distance_transform_edt(~head) > illustration.INK_AWAY + 1
    far = known & (from_hole > RING + 2) & away
    assert (cls[far] < 0).mean() > 0.5  # most of the pattern there has no class ...
    assert src[far].mean() > 0.9, src[far].mean()  # ... and is the pattern's source


def test_illustration_rebuilds_shading_that_darkens_towards_the_silhouette():
    """A softly shaded body darkening towards its edge (no outline) over a clear backdrop, the
    hole across the edge: the body's part of the hole darkens towards the new edge as the
    truth does (a harmonic fill of the colour stays as light as the ring), and the backdrop's
    part stays clear."""
    h, w = 128, 128
    xx = np.mgrid[:h, :w][1] + 0.5
    edge = 80.0
    depth = np.clip((edge - xx) / 32.0, 0, 1)
    rgb = np.array([0.5, 0.85, 0.7]) * (0.45 + 0.55 * np.sqrt(depth))[..., None]
    truth = premul(np.clip(rgb, 0, 1), np.clip(edge - xx + 0.5, 0, 1))
    hole = disc(h, w, 64, edge, 20)
    layer = truth.copy()
    layer[hole] = 0.0
    out = filler("illustration").fill(layer, hole, hole.copy())
    body = hole & (truth[..., 3] >= 1.0) & (xx > edge - 12)
    err = np.abs(out - truth).max(axis=-1)
    assert np.mean(err[body] <= 24 / 255) > 0.9, np.mean(err[body] <= 24 / 255)
    assert np.all(out[hole & (xx > edge + 3), 3] == 0.0)


def test_shading_darkens_fully_only_towards_a_silhouette_drawn_from_evidence():
    """A body (known on the left) and the backdrop (known on the right) with the domain
    between, labelled body up to x = 30: at a guessed silhouette (no drawn curve there) the
    distance shading is rebuilt by lies part of the way to the known backdrop, so the shading
    darkens less towards a guess that may lie far from the hidden edge; along a drawn curve
    the silhouette is evidence and the distance is the pixel's own."""
    from posecore.fillers.shading import GUESSED, edge_distances as _edge_distances
    h, w = 40, 60
    cls = np.full((h, w), -1)
    cls[:, :20] = 1
    cls[:, 50:] = 0
    domain = np.zeros((h, w), bool)
    domain[:, 20:50] = True
    known = ~domain
    label = np.where(domain, np.where(np.arange(w) < 30, 1, 0)[None, :], -1)
    info = [{"clear": True, "colour": np.zeros(3)}, {"clear": False, "colour": np.ones(3)}]
    guessed = _edge_distances(domain, known, cls, info, label, np.zeros((h, w), bool))[0]
    assert 0.0 < GUESSED < 1.0
    assert np.allclose(guessed[:, 29], GUESSED * 1.0 + (1.0 - GUESSED) * 21.0)
    drawn = np.zeros((h, w), bool)
    drawn[:, 30] = True
    along = _edge_distances(domain, known, cls, info, label, drawn)[0]
    assert np.allclose(along[:, 29], 1.0)
    assert np.allclose(_edge_distances(domain, known, cls, info, label)[0][:, 29], 1.0)


def grained_body(h=128, w=128, seed=0):
    """An opaque painted region: light falling across it (x) and a fine colour grain (sigma 1.5)."""
    rng = np.random.default_rng(seed)
    noise = ndimage.gaussian_filter(rng.standard_normal((h, w)), 1.5)
    shade = 0.45 + 0.3 * np.mgrid[:h, :w][1] / w + 0.08 * noise / noise.std()
    return premul(np.clip(np.array([0.9, 0.75, 0.5]) * shade[..., None], 0, 1), np.ones((h, w)))


def grain_detail(img):
    rgb = img[..., :3].astype(np.float64)
    return rgb - np.stack([ndimage.gaussian_filter(rgb[..., c], 1.5) for c in range(3)], -1)


def test_illustration_resynthesises_the_grain_of_a_textured_region_over_its_shading():
    """A grained, shaded region: the hole gets grain of the region's own strength (the harmonic
    fill has none) and the shading continues (the colour at the scale of the light is the
    truth's, as the harmonic fill's is)."""
    truth = grained_body()
    hole = disc(128, 128, 64, 64, 24)
    ring = ndimage.binary_dilation(hole, iterations=illustration.RING) & ~hole
    assert illustration.grain(grain_detail(truth), ring) > illustration.TEXTURE
    layer = truth.copy()
    layer[hole] = 0.0
    inner = ndimage.binary_erosion(hole, iterations=3)
    got = {}
    for name in ("diffusion", "illustration"):
        out = filler(name).fill(layer, hole, hole.copy())
        low = [ndimage.gaussian_filter(img[..., 0].astype(np.float64), 6) for img in (out, truth)]
        got[name] = (illustration.grain(grain_detail(out), inner),
                     float(np.abs(low[0] - low[1])[inner].mean()))
    want = illustration.grain(grain_detail(truth), inner)
    assert got["diffusion"][0] < 0.1 * want, (got, want)
    assert 0.5 * want < got["illustration"][0] < 1.5 * want, (got, want)
    assert got["illustration"][1] < max(1.5 * got["diffusion"][1], 0.02), got


def streaked_body(seed, h=128, w=128):
    """An opaque painted region: light falling across it (x), brush streaks along x (sigma 1 x 5)
    and a fine grain (sigma 1)."""
    rng = np.random.default_rng(seed)
    streak = ndimage.gaussian_filter(rng.standard_normal((h, w)), (1.0, 5.0))
    fine = ndimage.gaussian_filter(rng.standard_normal((h, w)), 1.0)
    shade = (0.45 + 0.3 * np.mgrid[:h, :w][1] / w + 0.06 * streak / streak.std()
             + 0.05 * fine / fine.std())
    return premul(np.clip(np.array([0.9, 0.75, 0.5]) * shade[..., None], 0, 1), np.ones((h, w)))


def test_illustration_keeps_the_brush_streaks_of_a_textured_region():
    """The streaks re-synthesised into a textured region keep their length: the hole's detail
    between the scales of 3 and 8 px (a streak's length, not the grain's width) is, over three
    bodies, of at least 0.6 of the ring's strength (a split of the patches' detail at 4 px kept
    0.53)."""
    def band(img):
        rgb = img[..., :3].astype(np.float64)
        return np.stack([ndimage.gaussian_filter(rgb[..., c], 3) - ndimage.gaussian_filter(rgb[..., c], 8)
                         for c in range(3)], -1)
    hole = disc(128, 128, 64, 64, 24)
    inner = ndimage.binary_erosion(hole, iterations=3)
    ring = ndimage.binary_dilation(hole, iterations=8) & ~hole
    kept = []
    for seed in (0, 2, 3):
        truth = streaked_body(seed)
        layer = truth.copy()
        layer[hole] = 0.0
        out = filler("illustration").fill(layer, hole, hole.copy())
        kept.append(band(out)[inner].std(axis=0).max() / band(truth)[ring].std(axis=0).max())
    assert np.median(kept) >= 0.6, kept


@pytest.mark.parametrize("body,seed", [(grained_body, 0), (grained_body, 1), (grained_body, 2),
                                       (streaked_body, 0), (streaked_body, 2)])
def test_illustration_lays_in_grain_of_the_rings_strength(body, seed):
    """The grain re-synthesised into a textured region is as strong as the ring's (its robust
    std within 15 % below, 25 % above), not calmer (the patches matched to the smooth harmonic
    start were the calm ones: 0.69-0.95 of it)."""
    truth = body(seed=seed)
    hole = disc(128, 128, 64, 64, 24)
    inner = ndimage.binary_erosion(hole, iterations=3)
    ring = ndimage.binary_dilation(hole, iterations=8) & ~hole
    layer = truth.copy()
    layer[hole] = 0.0
    out = filler("illustration").fill(layer, hole, hole.copy())
    ratio = illustration.grain(grain_detail(out), inner) / illustration.grain(grain_detail(truth), ring)
    assert 0.85 <= ratio <= 1.25, ratio


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_painted_grain_is_not_a_wallpaper_of_dots(seed):
    """The specks of a grained body are dots of unlike sizes, not a printed pattern's (which are
    alike): the body is not patterned (it keeps its own shading under re-synthesised grain)."""
    from posecore.fillers.regions import RING, classes, edge_mask, ink_mask
    truth = grained_body(seed=seed)
    hole = disc(128, 128, 64, 64, 24)
    known = ~hole
    rgba = np.where(known[..., None], truth.astype(np.float64), 0.0)
    near = (ndimage.distance_transform_edt(~hole) <= RING) & known
    ink = ink_mask(rgba, known)
    cls, info = classes(rgba, known, ink, edge_mask(rgba, known), near)
    assert all(len(patterns.dots(rgba, cls, info, k, near, ink)) >= patterns.PIECES
               for k in range(len(info)))  # there are specks enough to be dots ...
    assert not patterns.patterned(cls, info, near, rgba, ink).any()  # ... but not alike


def test_illustration_keeps_flat_regions_flat():
    """A flat region has no grain: the hole gets its colour exactly (no patches laid in)."""
    layer = premul(np.broadcast_to([0.3, 0.6, 0.4], (96, 96, 3)).copy(), np.ones((96, 96)))
    hole = disc(96, 96, 48, 48, 20)
    junk = layer.copy()
    junk[hole] = 0.0
    out = filler("illustration").fill(junk, hole, hole.copy())
    assert np.abs(out[hole] - layer[hole]).max() < 1 / 255


def test_illustration_fills_far_apart_holes_each_on_its_own_crop():
    """Two holes far apart give, each, exactly what filling it alone gives."""
    h, w = 120, 400
    layer = outlined_box(h, w, (20, 100, 20, 380), [0.5, 0.6, 0.9])
    a, b = disc(h, w, 60, 60, 12), disc(h, w, 60, 340, 12)
    assert len(illustration.separate(a | b, a | b)) == 2
    both = filler("illustration").fill(layer, a | b, a | b)
    for hole in (a, b):
        alone = filler("illustration").fill(layer, hole, hole.copy())
        assert np.array_equal(both[hole].view(np.uint32), alone[hole].view(np.uint32))


def test_illustration_fills_a_poster_sized_hole_on_a_coarser_grid():
    """A crop above SCALE_ABOVE pixels is filled on a coarser grid: the two flat regions and
    the ink line between them still come back, opaque, in their own colours."""
    h, w = 640, 640
    truth = outlined_box(h, w, (-10, h + 10, 320, w + 10), [0.9, 0.5, 0.2], width=8,
                         backdrop=[0.2, 0.4, 0.8])
    yy, xx = np.mgrid[:h, :w]
    hole = (yy - 320) ** 2 + (xx - 320) ** 2 < 200 ** 2
    assert illustration.crop_box(hole)[0].stop ** 2 > illustration.SCALE_ABOVE
    share, out = restored_in_hole(truth, hole, junk=(1.0, 0.0, 1.0, 1.0))
    assert np.all(out[hole, 3] > 1 - 1 / 255)
    assert share > 0.95, share
    dark = out[..., :3].sum(-1) < 0.6
    assert all(dark[y, 316:332].sum() >= 4 for y in range(130, 510))


def test_default_fill_does_not_draw_a_cut_bars_end_back():
    """A bar on a clear layer, its end cut off and bent down (the Krita ORA interop case): the
    end's vacated place turns clear; the bar's two edges are not joined around it again."""
    import posecore
    from posecore.document import Document
    img = np.zeros((80, 120, 4), np.float32)
    img[30:50, 20:100] = (0.8, 0.3, 0.1, 1.0)
    spec = posecore.load_spec({"version": 1, "parts": [{"name": "bar end",
        "selection": [{"op": "add", "polygon": [[58, 25], [110, 25], [110, 55], [58, 55]]}],
        "bones": [[60, 40], [80, 40], [98, 40]], "pose": [[60, 40], [74, 52], [82, 70]]}]})
    res = posecore.apply_spec(Document.single(img), spec)
    filled = res.filled[0].pixels
    assert np.all(filled[30:50, 85:100, 3] == 0.0)
    np.testing.assert_array_equal(filled[30:50, 20:50], img[30:50, 20:50])  # the rest stays
    assert res.composite[40, 96, 3] == 0.0


def test_illustration_does_not_grow_a_left_over_sliver_of_outline_into_the_hole():
    """The lasso missed a sliver of the moved part's outline, left on the clear ground beside
    the hole: the ground it stands on stays clear (no black blob), the body's edge is continued."""
    h, w = 96, 120
    truth = outlined_box(h, w, (-10, h + 10, 60, w + 10), [0.9, 0.5, 0.2])
    layer = truth.copy()
    layer[40:56, 24:30] = (*INK, 1.0)  # the sliver, 6 px wide, against the hole
    hole = np.zeros((h, w), bool)
    hole[36:60, 30:100] = True
    layer[hole] = (1.0, 0.0, 1.0, 1.0)
    out = filler("illustration").fill(layer, hole, hole.copy())
    assert np.all(out[36:60, 30:56, 3] == 0.0), out[36:60, 30:56, 3].max()
    dark = (out[..., :3].sum(-1) < 0.5) & (out[..., 3] > 0.9)
    assert all(dark[y, 59:64].sum() >= 2 for y in range(36, 60))


def test_a_free_pixel_joins_the_region_on_its_side_of_an_ink_line():
    """Specks too small to be regions join the nearest region, but never one across ink: the
    pixels right of an outline (a pattern's dot cut by a body's outline) are the region right of
    it, though the region left of it lies nearer across the line."""
    from posecore.fillers import regions
    h, w = 20, 60
    lab = np.zeros((h, w), np.int64)
    lab[:, :40] = 1
    lab[:, 48:] = 2
    ink = np.zeros((h, w), bool)
    ink[:, 40:42] = True
    out = regions._join(lab, ~ink, ink)
    assert np.all(out[:, 42:48] == 2), out[5, 36:50]
    assert np.all(out[:, :40] == 1) and np.all(out[ink] == 0)


def torso_and_leg_on_a_wallpaper():
    """An outlined torso (rows 30-100, its right side at columns 69-71) over a wallpaper of dots,
    an outlined leg below it ending left of the torso's side, and a hole along the side down past
    the leg's top (the arm hung there)."""
    h, w = 150, 110
    truth = dotted(h, w, 16.0, (0.3, 0.6, 0.3), (0.93, 0.69, 0.66)).astype(np.float64)
    yy, xx = np.mgrid[:h, :w]
    for (y0, y1, x0, x1), body in (((97, h + 10, 36, 62), (0.6, 0.3, 0.3)),
                                   ((30, 100, -10, 72), (0.5, 0.8, 0.5))):
        truth[(yy >= y0) & (yy < y1) & (xx >= x0) & (xx < x1), :3] = INK
        truth[(yy >= y0 + 3) & (yy < y1 - 3) & (xx >= x0 + 3) & (xx < x1 - 3), :3] = body
    hole = np.zeros((h, w), bool)
    hole[22:112, 52:75] = True
    return truth.astype(np.float32), hole


def test_a_patterned_backdrop_alone_does_not_make_two_outlines_one():
    """The torso's top outline and the leg's outline bound only the wallpaper in common: they are
    not joined (that drew a line up the torso from the leg's side); the torso's side is closed by
    a U turn of its top and bottom outlines, within 2 px of where it was."""
    truth, hole = torso_and_leg_on_a_wallpaper()
    layer = truth.copy()
    layer[hole] = (1.0, 0.0, 1.0, 1.0)
    out = filler("illustration").fill(layer, hole, hole.copy())
    dark = (out[..., :3].sum(-1) < 0.5) & (out[..., 3] > 0.5)
    assert not dark[40:90, 52:66].any()  # nothing drawn across the torso
    np.testing.assert_allclose(out[40:90, 52:66, :3], np.broadcast_to([0.5, 0.8, 0.5], (50, 14, 3)),
                               atol=1e-4)
    for y in range(40, 90, 10):
        side = np.flatnonzero(dark[y, 52:75]).mean() + 52
        assert abs(side - 70.0) <= 2.0, (y, side)


def fill_across_torso_side(truth):
    """Fill ``truth`` with a hole across the side of a torso whose outline is at x = 69..72 and
    assert both sides of it are restored (the torso's plain part and the wallpaper's beyond);
    the fill and the hole."""
    hole = np.zeros(truth.shape[:2], bool)
    hole[46:96, 44:110] = True
    layer = truth.copy()
    layer[hole] = (1.0, 0.0, 1.0, 1.0)
    out = filler("illustration").fill(layer, hole, hole.copy())
    ok = np.abs(out - truth).max(axis=-1) <= 24 / 255
    assert ok[46:96, 44:66].mean() > 0.98, ok[46:96, 44:66].mean()
    assert ok[46:96, 76:110].mean() > 0.97, ok[46:96, 76:110].mean()
    return out, hole


def test_a_body_of_the_wallpapers_ground_colour_is_kept_apart_from_the_wallpaper():
    """An outlined torso as light as the ground of the dotted wallpaper it stands on (one class
    by colour), the hole across its side: the torso's plain piece is a body of its own, so its
    part of the hole stays plain (no dots copied into it), the wallpaper's gets its dots back and
    the side is drawn where it was."""
    h, w = 150, 170
    back = (0.93, 0.69, 0.66)
    truth = dotted(h, w, 16.0, (0.3, 0.6, 0.3), back).astype(np.float64)
    yy, xx = np.mgrid[:h, :w]
    truth[(yy >= 30) & (yy < 110) & (xx < 72), :3] = INK
    truth[(yy >= 33) & (yy < 107) & (xx < 69), :3] = back
    truth = truth.astype(np.float32)
    out, hole = fill_across_torso_side(truth)
    dark = (out[..., :3].sum(-1) < 0.5) & hole
    for y in range(50, 92, 8):
        assert abs(np.flatnonzero(dark[y, 44:110]).mean() + 44 - 70.0) <= 2.0, y


@pytest.mark.parametrize("dark", [(0.3, 0.25, 0.15), (0.54, 0.43, 0.27)], ids=["ink", "brown"])
def test_a_light_stripe_between_dark_ones_and_the_hole_stays_the_wallpapers(dark):
    """Stripes whose dark ones segmentation takes for ink, beside an outlined torso a little
    darker than the light ones (one class by colour): the pieces of light stripe between the
    hole and a dark one meet only ink and the unknown, as the torso's sliver would, but are of
    the stripes' colour, not the torso's; they stay the wallpaper's, which gets its stripes."""
    h, w = 150, 170
    yy, xx = np.mgrid[:h, :w] + 0.5
    t = (xx * np.cos(0.7) + yy * np.sin(0.7)) % 10.0
    m = np.clip(3.0 - np.abs(t - 5.0), 0, 1)[..., None]
    rgb = np.array([0.62, 0.75, 0.54]) * (1 - m) + np.array(dark) * m
    y, x = np.mgrid[:h, :w]
    rgb[(y >= 30) & (y < 110) & (x < 72)] = INK
    rgb[(y >= 33) & (y < 107) & (x < 69)] = (0.53, 0.71, 0.52)
    truth = premul(rgb, np.ones((h, w)))
    fill_across_torso_side(truth)


@pytest.mark.parametrize("kind", ["checks", "stripes"])
def test_illustration_copies_a_periodic_wallpaper_along_its_repeats(kind):
    """A printed wallpaper repeats exactly: the hole gets it back copied along its period
    (checks of 10 px, diagonal stripes), nearly every pixel within 24/255 and as sharp as the
    truth, where patches re-synthesise it only roughly."""
    h, w = 128, 128
    yy, xx = np.mgrid[:h, :w]
    if kind == "checks":
        m = ((yy // 10 + xx // 10) % 2).astype(np.float64)
    else:
        m = np.clip(np.abs(((xx + yy) / 14.0) % 1.0 - 0.5) * 14.0 - 3.0, 0.0, 1.0)
    c0, c1 = np.array([0.9, 0.8, 0.6]), np.array([0.3, 0.4, 0.6])
    truth = premul(c0 * (1 - m[..., None]) + c1 * m[..., None], np.ones((h, w)))
    hole = disc(h, w, 64, 64, 24)
    share, _ = restored_in_hole(truth, hole)
    assert share > 0.98, share


def test_a_line_end_pointing_a_little_away_still_turns_the_corner_its_ray_meets():
    """An ink line rising at 27 degrees and a vertical one meet at a corner the hole covers; the
    hole runs far down the vertical line, so the rising end points a little away from the
    other end (a leg's outline meeting a torso's rounded bottom corner), yet their rays meet
    ahead of both: the corner is drawn, every ink pixel of the hole within 1 px of the truth's."""
    h, w = 160, 140
    yy, xx = np.mgrid[:h, :w] + 0.0
    corner = np.array([70.0, 80.0])
    a0 = corner + np.array([40.0, -80.0])
    b0 = corner + np.array([90.0, 0.0])

    def to_segment(p, q):
        d = q - p
        t = np.clip(((yy - p[0]) * d[0] + (xx - p[1]) * d[1]) / (d @ d), 0, 1)
        return np.hypot(yy - p[0] - t * d[0], xx - p[1] - t * d[1])
    dist = np.minimum(to_segment(a0, corner), to_segment(corner, b0))
    cover = np.clip(2.0 - dist, 0.0, 1.0)[..., None]
    truth = premul(np.array([0.95, 0.9, 0.8]) * (1 - cover) + INK * cover, np.ones((h, w)))
    hole = np.zeros((h, w), bool)
    hole[62:131, 60:100] = True
    layer = truth.copy()
    layer[hole] = (1.0, 0.0, 1.0, 1.0)
    out = filler("illustration").fill(layer, hole, hole.copy())
    dark = hole & (out[..., :3].sum(-1) < 1.0)
    assert dark.sum() > 100
    assert dist[dark].max() <= 2.0 + 1.0, dist[dark].max()  # the ink lies on the truth's line ...
    on_line = hole & (dist <= 0.5) & (ndimage.distance_transform_edt(hole) > 3)
    assert dark[on_line].mean() > 0.95, dark[on_line].mean()  # ... and covers it, corner included


def scattered_dots(h, w, period, dot, back, seed=0):
    """:func:`dotted`'s dots, each moved at random by up to a third of ``period``: a painting's
    grain of alike specks, which repeats under no shift."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:h, :w] + 0.5
    m = np.zeros((h, w))
    for cy in np.arange(period / 2, h, period):
        for cx in np.arange(period / 2, w, period):
            jy, jx = rng.uniform(-period / 3, period / 3, 2)
            d = np.hypot(xx - cx - jx, yy - cy - jy) - 0.3 * period
            m = np.maximum(m, np.clip(0.5 - d, 0, 1))
    return premul(np.asarray(back) * (1 - m[..., None]) + np.asarray(dot) * m[..., None], np.ones((h, w)))


@pytest.mark.parametrize("printed", [True, False], ids=["printed", "scattered"])
def test_only_a_pattern_that_repeats_is_paired_as_a_backdrop(monkeypatch, printed):
    """Alike specks make a pattern either way, but only a printed wallpaper (a lattice of dots,
    repeating exactly) is a backdrop for pairing line ends; scattered specks may be the grain
    of a painted body (a tunic), whose outlines pair as a body's do."""
    make = dotted if printed else scattered_dots
    truth = make(128, 128, 11.0, (0.15, 0.3, 0.4), (0.93, 0.69, 0.6))
    hole = disc(128, 128, 64, 64, 22)
    seen = {}
    real = illustration.continue_lines

    def spy(*args):
        seen["pattern"] = args[6:]
        return real(*args)
    monkeypatch.setattr(illustration, "continue_lines", spy)
    real_pat = illustration.patterned

    def spy_pat(*args, **kwargs):
        out = real_pat(*args, **kwargs)
        seen["patterned"] = bool(out.any())
        return out
    monkeypatch.setattr(illustration, "patterned", spy_pat)
    layer = truth.copy()
    layer[hole] = 0.0
    filler("illustration").fill(layer, hole, hole.copy())
    assert seen["patterned"]
    assert (len(seen["pattern"][0]) > 0) == printed, seen


def test_a_boundary_along_a_sliver_of_unknown_pixels_still_gives_a_line_end():
    """A selection's antialiased edge left a thin strip of unknown pixels lying along a box's
    top edge (no outline) up to 2 px before the fill domain, not part of the domain: the known
    boundary beside the domain is too short for a line end, but across the sliver (its pixels
    given the classes of their nearest known pixels) the edge runs on, and its end is found,
    pointing along the edge into the domain with the backdrop and the box on its sides."""
    from posecore.fillers.regions import RING, across_slivers, classes, edge_mask, ink_mask, line_ends
    h, w = 120, 120
    rgb = np.zeros((h, w, 3))
    a = np.zeros((h, w))
    rgb[40:100, 10:110], a[40:100, 10:110] = [0.8, 0.5, 0.4], 1.0
    rgba = premul(rgb, a).astype(np.float64)
    domain = np.zeros((h, w), bool)
    domain[30:110, 70:90] = True
    sliver = np.zeros((h, w), bool)
    sliver[39:41, 50:68] = True  # along the edge, 2 px short of the domain
    known = ~domain & ~sliver
    rgba[~known] = 0.0
    near = ndimage.distance_transform_edt(~domain) <= RING
    ink = ink_mask(rgba, known)
    cls, info = classes(rgba, known, ink, edge_mask(rgba, known), near & known)
    box, ground = int(cls[60, 40]), int(cls[20, 40])
    assert not info[box]["clear"] and info[ground]["clear"]

    def top_ends(c):
        return [e for e in line_ends(rgba, c, ink, domain) if e.point[0] < 45 and e.point[1] < 75]
    assert not top_ends(cls)  # the known boundary beside the domain alone is too short
    lined = across_slivers(cls, known, domain)
    assert (lined[known] == cls[known]).all() and (lined[domain] == -1).all()
    ends = top_ends(lined)
    assert len(ends) == 1 and ends[0].direction[1] > 0.95, ends
    assert {ends[0].left, ends[0].right} == {box, ground}, ends


def test_a_change_of_hue_without_a_step_in_any_channel_parts_two_regions():
    """A yellow torso over a green leg, no outline: each channel steps by less than a colour
    edge's threshold at the junction (red by 0.125 down, green by 0.1 up), but the hue changes;
    in art drawn without ink the torso and the leg are two classes, and a hole across the junction
    is filled with the torso's colour above it and the leg's below it, not a blend of the two."""
    h, w = 120, 120
    torso, leg = np.array([0.625, 0.7, 0.35]), np.array([0.5, 0.8, 0.3])
    rgb = np.zeros((h, w, 3))
    a = np.zeros((h, w))
    rgb[15:60, 20:100], a[15:60, 20:100] = torso, 1.0
    rgb[60:110, 30:90], a[60:110, 30:90] = leg, 1.0
    truth = premul(rgb, a)
    hole = np.zeros((h, w), bool)
    hole[40:80, 45:75] = True
    above, below = _one_class_each(truth, hole)
    assert above >= 0 and below >= 0 and above != below
    layer = truth.copy()
    layer[hole] = 0.0
    out = filler("illustration").fill(layer, hole, hole.copy())
    assert np.abs(out[54:60, 45:75, :3] - torso).max() < 0.02
    assert np.abs(out[60:66, 45:75, :3] - leg).max() < 0.02


def rounded_outlined_box(h, w, box, radius, body, width=3):
    """A flat-colour rectangle ``box = (y0, y1, x0, x1)`` with corners rounded by ``radius`` px
    and an inner ink outline ``width`` px wide, over a transparent ground."""
    y0, y1, x0, x1 = box
    yy, xx = np.mgrid[:h, :w] + 0.5
    cy, cx = (y0 + y1) / 2, (x0 + x1) / 2
    qy = np.abs(yy - cy) - ((y1 - y0) / 2 - radius)
    qx = np.abs(xx - cx) - ((x1 - x0) / 2 - radius)
    sd = np.hypot(np.maximum(qy, 0), np.maximum(qx, 0)) + np.minimum(np.maximum(qy, qx), 0) - radius
    rgb = np.zeros((h, w, 3))
    rgb[sd <= 0] = INK
    rgb[sd <= -width] = body
    return premul(rgb, (sd <= 0).astype(float)), sd


def filled_side(truth, hole, rows):
    """Fill ``truth`` with ``hole`` unknown: the fill, its dark opaque (ink) pixels, and on each
    of ``rows`` the mean column of the ink within the hole's columns (where a side was drawn)."""
    layer = truth.copy()
    layer[hole] = (1.0, 0.0, 1.0, 1.0)
    out = filler("illustration").fill(layer, hole, hole.copy())
    dark = (out[..., :3].sum(-1) < 0.5) & (out[..., 3] > 0.5)
    x0, x1 = np.flatnonzero(hole.any(axis=0))[[0, -1]]
    return out, dark, np.array([np.flatnonzero(dark[y, x0:x1 + 1]).mean() + x0 for y in rows])


def test_illustration_continues_a_rounded_corner_round_a_covered_side():
    """The arm lay along a rounded box's right side, wider than it: the top outline enters the
    hole straight, the bottom one on its rounded corner (its direction is the arc's mean, 40
    degrees off the top one's).  The line goes on round that corner to the side the corner
    puts it on, straight up it, and into the top outline by a corner as round: where the box
    was, not where the hole ends."""
    h, w = 130, 110
    truth, sd = rounded_outlined_box(h, w, (20, 110, 10, 72), 16.0, [0.3, 0.7, 0.4])
    hole = np.zeros((h, w), bool)
    hole[12:101, 52:86] = True
    out, dark, cols = filled_side(truth, hole, range(40, 90))
    assert np.abs(cols - 70.0).max() <= 1.0, cols  # the box's own side, straight
    ink = sd > -3.0
    drawn = dark & hole
    # the corners are round as the box's: every drawn ink pixel lies on its outline
    assert (ndimage.distance_transform_edt(~(ink & (sd <= 0)))[drawn] <= 1.5).all()
    assert (out[hole][..., 3][sd[hole] > 1.5] < 0.5).all()  # the ground beyond stays clear


def test_a_line_entering_at_a_junction_goes_on_round_the_torso_s_corner():
    """A rounded torso over a narrower leg, the arm over the torso's side down to where its
    rounded bottom corner meets the leg's outline: at the hole the two lines are one ink
    junction (an L, no line end as a whole).  Its two branches are line ends of their own:
    the torso's bottom outline goes on round its corner and up the torso's side, where the
    box was (not at the hole's edge), and the leg's outline stops at the junction (nothing
    drawn up inside the torso)."""
    h, w = 140, 110
    torso, sd = rounded_outlined_box(h, w, (20, 110, 10, 72), 16.0, [0.3, 0.7, 0.4])
    leg = outlined_box(h, w, (100, h + 10, 12, 68), [0.45, 0.3, 0.6])
    truth = np.where(torso[..., 3:] > 0, torso, leg).astype(np.float32)
    hole = np.zeros((h, w), bool)
    hole[12:106, 67:86] = True
    out, dark, cols = filled_side(truth, hole, range(35, 95))
    assert np.abs(cols - 70.0).max() <= 1.0, cols  # the torso's own side, straight
    assert not (dark & hole & (sd < -4.0)).any()  # no line up inside the torso
    assert (out[hole][..., 3][sd[hole] > 1.5] < 0.5).all()  # the ground beyond stays clear


def test_bend_fits_the_rounded_corner_a_line_enters_on():
    """The bottom outline of a rounded box enters the hole on its corner's arc: the corner
    fitted to the box's contour is the outline's own circle (centre and radius within 1 px),
    and a straight outline entering the hole has no corner."""
    from posecore.fillers.continuation import bend
    from posecore.fillers.regions import End
    h, w = 130, 110
    truth, sd = rounded_outlined_box(h, w, (20, 110, 10, 72), 16.0, [0.3, 0.7, 0.4])
    known = np.ones((h, w), bool)
    known[12:101, 52:86] = False
    region = known & (sd <= -3.0)  # the box inside its outline
    arc = End(np.array([101.0, 68.0]), np.array([-0.57, 0.82]), 3.0, np.zeros(3), 1, 0)
    c = bend(arc, region, known)
    assert c is not None
    # the outline's centre line, in pixel-index coordinates: 1.5 px inside the box's edge
    np.testing.assert_allclose(c.centre, (93.5, 55.5), atol=1.0)
    assert abs(c.radius - 14.5) <= 1.0, c.radius
    assert c.turned > 35.0, c.turned
    np.testing.assert_allclose(np.abs(c.along), (0.0, 1.0), atol=0.05)  # the bottom edge before it
    straight = End(np.array([21.0, 51.0]), np.array([0.0, 1.0]), 3.0, np.zeros(3), 0, 1)
    assert bend(straight, region, known) is None


def test_bend_reads_the_line_s_own_contour_not_a_piece_across_the_ink():
    """A piece of the same region lies across the outline beside the entry (a patch of the
    body's colour in the ground: a pattern's dot segmented with it): the corner is still the
    outline's own, fitted to the contour piece nearest the entry."""
    from posecore.fillers.continuation import bend
    from posecore.fillers.regions import End
    h, w = 130, 110
    _, sd = rounded_outlined_box(h, w, (20, 110, 10, 72), 16.0, [0.3, 0.7, 0.4])
    known = np.ones((h, w), bool)
    known[12:101, 52:86] = False
    region = known & (sd <= -3.0)
    region[103:108, 71:76] = True  # beyond the outline, outside the box
    arc = End(np.array([101.0, 68.0]), np.array([-0.57, 0.82]), 3.0, np.zeros(3), 1, 0)
    c = bend(arc, region, known)
    assert c is not None
    np.testing.assert_allclose(c.centre, (93.5, 55.5), atol=1.0)
    assert abs(c.radius - 14.5) <= 1.0, c.radius


def _one_class_each(truth, hole):
    """Classes of ``truth`` with ``hole`` unknown, as the filler segments art without ink: the
    class above and below row 60 at column 60 (the hole's middle)."""
    from posecore.fillers.regions import RING, classes, edge_mask, ink_mask
    known = ~hole
    rgba = np.where(known[..., None], truth.astype(np.float64), 0.0)
    near = ndimage.distance_transform_edt(hole) <= RING
    ink = ink_mask(rgba, known)
    assert not ink.any()
    cls, _ = classes(rgba, known, ink, edge_mask(rgba, known, hue=True), near & known)
    return int(cls[35, 60]), int(cls[90, 60])


def test_a_step_darker_in_every_channel_parts_two_regions_without_ink():
    """A softly shaded torso darkening down to its lower edge over a darker leg, no outline:
    at the junction each channel steps by 0.1, less than a colour edge's threshold, and the
    hue does not change, but the lightness steps by sqrt(3) times that; in art drawn without
    ink the torso and the leg are two classes."""
    h, w = 120, 120
    rgb = np.zeros((h, w, 3))
    down = np.linspace(0.0, 1.0, 45)[:, None, None]
    top, bottom = np.array([0.75, 0.7, 0.75]), np.array([0.55, 0.5, 0.55])
    rgb[15:60] = top + down * (bottom - top)
    rgb[60:110] = bottom - 0.1
    a = np.zeros((h, w))
    a[15:110] = 1.0
    hole = np.zeros((h, w), bool)
    hole[40:80, 45:75] = True
    torso, leg = _one_class_each(premul(rgb, a), hole)
    assert torso >= 0 and leg >= 0 and torso != leg


def test_a_boundary_meeting_the_silhouette_at_a_t_is_not_cut_short_by_it():
    """A torso over a leg as wide, no outline, their light falling off towards their common
    right-hand silhouette; a hole over the junction leaves a 3 px strip of the body beside the
    silhouette.  The torso/leg step (red by 0.24) is a colour edge, also in that strip: the
    silhouette's alpha step a few px across does not mask it, so the torso and the leg do not
    meet through the strip and are two classes."""
    h, w = 120, 120
    rgb = np.zeros((h, w, 3))
    a = np.zeros((h, w))
    rgb[15:60, 20:80], a[15:60, 20:80] = [0.74, 0.5, 0.5], 1.0
    rgb[60:110, 20:80], a[60:110, 20:80] = [0.5, 0.5, 0.5], 1.0
    rgb *= (1.0 - 0.3 * np.clip((np.arange(w) - 70) / 10.0, 0.0, 1.0))[None, :, None]
    hole = np.zeros((h, w), bool)
    hole[40:80, 40:77] = True
    torso, leg = _one_class_each(premul(rgb, a), hole)
    assert torso >= 0 and leg >= 0 and torso != leg
