"""Test art for the ground-truth fill benchmark: figures drawn with and without the limb.

A figure (legs, torso, head) with an arm in front of the torso's upper-right corner is
drawn from signed distance fields in one of several styles; the same figure without
the arm is the truth of what the arm covered.  Every shape is antialiased (a 1 px ramp
on its distance), composited premultiplied, back to front.

Styles
------
``flat``      flat colour with a dark ink outline (2-4 px), transparent backdrop.
``cel``       flat colour, a hard-edged shadow tone and an outline.
``soft``      soft gradients (light falling across each shape), no outline.
``textured``  painted look: colour noise and brush streaks, thin outline.
``pattern``   the ``flat`` figure in front of an opaque patterned wallpaper.
``painted``   real art underneath: a crop of a painted Wesnoth portrait
              (``benchmarks/fill/art``, GPL-2+) with a flat-shaded arm laid over it.

Everything random (sizes, colours, the pose) comes from one ``numpy`` generator, so a
seed names a whole family of cases.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy import ndimage

STYLES = ("flat", "cel", "soft", "textured", "pattern", "painted")
POSES = ("elbow", "shoulder+elbow", "lower", "raise")
ART = Path(__file__).resolve().parent.parent / "fill" / "art"
#: the painted backdrops: (file, shoulder of the arm laid over it, as fractions of the crop)
PAINTED = (("thug.png", (0.55, 0.28)), ("peasant.png", (0.55, 0.25)))


@dataclass(frozen=True)
class Case:
    """One benchmark input: the rest drawing, its truth without the arm, the arm's rig."""

    name: str
    style: str
    pose: str
    image: np.ndarray        # (H, W, 4) premultiplied, the figure with the arm at rest
    truth: np.ndarray        # (H, W, 4) premultiplied, the figure without the arm
    lasso: np.ndarray        # (K, 2) the selection polygon around the arm
    bones: np.ndarray        # (n, 2) rest joints
    target: np.ndarray       # (n, 2) posed joints
    #: (H, W) bool, the lines and region boundaries the generator drew in ``truth`` (outlines,
    #: silhouettes, cel shadow edges, the wallpaper's pattern edges; not texture grain), None
    #: where it did not draw the truth (the painted backdrops)
    lines: np.ndarray | None = None


def _grid(shape):
    ys, xs = np.mgrid[0:shape[0], 0:shape[1]]
    return xs + 0.5, ys + 0.5


def sd_box(shape, cx, cy, hw, hh, r):
    """Signed distance to a rounded rectangle (negative inside)."""
    x, y = _grid(shape)
    qx = np.abs(x - cx) - (hw - r)
    qy = np.abs(y - cy) - (hh - r)
    out = np.hypot(np.maximum(qx, 0), np.maximum(qy, 0)) + np.minimum(np.maximum(qx, qy), 0)
    return out - r


def sd_circle(shape, cx, cy, r):
    x, y = _grid(shape)
    return np.hypot(x - cx, y - cy) - r


def sd_chain(shape, joints, radii):
    """Signed distance to a chain of capsules (one per bone)."""
    x, y = _grid(shape)
    p = np.stack([x, y], -1)
    best = np.full(shape, np.inf)
    for k in range(len(joints) - 1):
        a, b = joints[k], joints[k + 1]
        d = b - a
        t = np.clip(((p - a) @ d) / float(d @ d), 0.0, 1.0)
        dist = np.linalg.norm(p - a - t[..., None] * d, axis=-1) - radii[k]
        best = np.minimum(best, dist)
    return best


def cover(sd):
    """Antialiased coverage of the inside of a signed distance field."""
    return np.clip(0.5 - sd, 0.0, 1.0)


def over(top_rgb, top_a, img):
    """Straight colour ``top_rgb`` with coverage ``top_a`` src-over the premultiplied ``img``."""
    a = top_a[..., None]
    out = img * (1.0 - a)
    out[..., :3] += top_rgb * a
    out[..., 3:] += a
    return out


def smooth_noise(rng, shape, scale, aniso=(1.0, 1.0)):
    """Zero-mean, unit-std smooth noise with feature size ``scale`` px."""
    n = ndimage.gaussian_filter(rng.standard_normal(shape), (scale * aniso[0], scale * aniso[1]))
    return n / (n.std() + 1e-9)


class Painter:
    """Paints shapes in one style onto a premultiplied canvas."""

    def __init__(self, style, rng, shape):
        self.style, self.rng, self.shape = style, rng, shape
        self.ink = np.array([0.08, 0.06, 0.1]) + rng.random(3) * 0.08
        self.width = float(rng.uniform(2.0, 4.0)) if style in ("flat", "cel", "pattern") else 1.6
        self.light = rng.uniform(-1, 1, 2)
        self.light /= np.linalg.norm(self.light)
        self.grain = smooth_noise(rng, shape, 2.0)
        self.streak = smooth_noise(rng, shape, 1.5, (0.6, 4.0))
        #: the drawn lines and boundaries still visible (see :attr:`Case.lines`)
        self.lines = np.zeros(shape, bool)

    def shape_colour(self, sd, base):
        """Straight colour of a shape's interior in this style."""
        x, y = _grid(self.shape)
        base = np.asarray(base, float)
        inside = sd < 0
        if not inside.any():
            return np.broadcast_to(base, self.shape + (3,)).copy()
        ys, xs = np.nonzero(inside)
        cx, cy = xs.mean(), ys.mean()
        span = max(np.ptp(xs), np.ptp(ys), 1)
        u = ((x - cx) * self.light[0] + (y - cy) * self.light[1]) / span
        if self.style == "cel":
            lit = u < 0.12
            self._shadow_edge = np.abs(u - 0.12) * span <= LINE_PX
            f = np.where(lit, 1.0, 0.68)[..., None]
            return base * f
        if self.style == "soft":
            depth = np.clip(-sd / (0.25 * span), 0, 1)
            f = (0.72 + 0.45 * depth ** 0.5) * (1.0 - 0.35 * u)
            return np.clip(base * f[..., None], 0, 1)
        if self.style == "textured":
            f = 1.0 + 0.10 * self.grain + 0.12 * self.streak - 0.25 * u
            return np.clip(base * f[..., None], 0, 1)
        return np.broadcast_to(base, self.shape + (3,)).copy()

    def paint(self, img, sd, base, outline=True):
        self._shadow_edge = None
        img = over(self.shape_colour(sd, base), cover(sd), img)
        self.lines &= sd > LINE_PX  # what the shape covers is hidden, its own edge drawn
        self.lines |= np.abs(sd) <= LINE_PX
        if outline and self.style != "soft":
            w = self.width
            band = np.abs(sd + w / 2) - w / 2  # inner outline of width w
            img = over(np.broadcast_to(self.ink, self.shape + (3,)), cover(band), img)
            self.lines |= np.abs(sd + w) <= LINE_PX
            inner = sd < -w
        else:
            inner = sd < 0
        if self._shadow_edge is not None:
            self.lines |= self._shadow_edge & inner
        return img


#: a drawn line or boundary (:attr:`Case.lines`) is the pixels within this many px of it
LINE_PX = 1.0


def wallpaper(rng, shape):
    """An opaque patterned backdrop: stripes, checks or dots in two colours; and its pattern's
    edges (where the two colours meet, as :attr:`Case.lines`)."""
    x, y = _grid(shape)
    c0, c1 = rng.uniform(0.45, 0.95, 3), rng.uniform(0.2, 0.7, 3)
    kind = rng.integers(3)
    period = float(rng.uniform(10, 18))
    if kind == 0:
        a = rng.uniform(0, math.pi)
        t = (x * math.cos(a) + y * math.sin(a)) / period
        m = np.clip((np.abs((t % 1.0) - 0.5) - 0.25) * period + 0.5, 0, 1)
    elif kind == 1:
        m = ((np.floor(x / period) + np.floor(y / period)) % 2).astype(float)
    else:
        dx = (x % period) - period / 2
        dy = (y % period) - period / 2
        m = cover(np.hypot(dx, dy) - period * 0.3)
    rgb = c0 * (1 - m[..., None]) + c1 * m[..., None]
    edge = ndimage.binary_dilation(m >= 0.5) & ~ndimage.binary_erosion(m >= 0.5)
    return np.concatenate([rgb, np.ones(shape + (1,))], -1), edge


def read_art(name):
    """A committed art crop as premultiplied float RGBA."""
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(ART / name))
    px = buf.get_pixels(oiio.FLOAT)
    if px.shape[2] == 3:
        px = np.concatenate([px, np.ones(px.shape[:2] + (1,), px.dtype)], -1)
    px = px.astype(np.float64)
    px[..., :3] *= px[..., 3:]
    return px


def rotate_about(points, centre, degrees):
    a = math.radians(degrees)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    return (np.asarray(points, float) - centre) @ rot.T + centre


def fk(rest, angles):
    out = np.asarray(rest, float).copy()
    for k, ang in enumerate(angles):
        if ang:
            out[k + 1:] = rotate_about(out[k + 1:], out[k], ang)
    return out


def pose_angles(rng, pose):
    """Joint angles (degrees, positive clockwise on screen) of a named pose of the right arm."""
    if pose == "elbow":
        return [0.0, -float(rng.uniform(45, 90)), 0.0]
    if pose == "shoulder+elbow":
        return [-float(rng.uniform(20, 40)), -float(rng.uniform(30, 60)), 0.0]
    if pose == "lower":  # the whole arm turns down and away from the body
        return [-float(rng.uniform(25, 45)), 0.0, 0.0]
    return [-float(rng.uniform(80, 120)), float(rng.uniform(0, 30)), 0.0]  # raise


def lasso_of(sd_arm, margin):
    """A lasso polygon around the arm: the contour of its distance field at ``margin`` px."""
    from skimage.measure import approximate_polygon, find_contours
    contours = find_contours(sd_arm, margin)
    c = max(contours, key=len)
    c = approximate_polygon(c, 0.7)
    return np.column_stack([c[:, 1] + 0.5, c[:, 0] + 0.5])


def figure(rng, style, pose, shape=(360, 360)):
    """One case: a random figure in ``style``, its arm in a random ``pose``."""
    h, w = shape
    img = np.zeros(shape + (4,))
    if style == "painted":
        name, (fx, fy) = PAINTED[rng.integers(len(PAINTED))]
        art = read_art(name)
        ah, aw = art.shape[:2]
        img[:min(h, ah), :min(w, aw)] = art[:h, :w]
        sx, sy = fx * min(w, aw) + rng.uniform(-10, 10), fy * min(h, ah) + rng.uniform(-10, 10)
        length = 0.55 * min(h, ah)
        painter = Painter("flat", rng, shape)
    else:
        edges = None
        if style == "pattern":
            img, edges = wallpaper(rng, shape)
        painter = Painter(style, rng, shape)
        if edges is not None:
            painter.lines = edges
        cx, cy = w * rng.uniform(0.40, 0.48), h * rng.uniform(0.44, 0.50)
        hw, hh = w * rng.uniform(0.17, 0.22), h * rng.uniform(0.18, 0.23)
        body, legs, skin = rng.uniform(0.25, 0.95, 3), rng.uniform(0.15, 0.8, 3), \
            np.array([0.95, 0.75, 0.6]) * rng.uniform(0.85, 1.05)
        for dx in (-0.5, 0.5):
            img = painter.paint(img, sd_box(shape, cx + dx * hw, cy + hh + 0.22 * h, 0.4 * hw,
                                            0.25 * h, 6), legs)
        img = painter.paint(img, sd_box(shape, cx, cy, hw, hh, float(rng.uniform(4, 0.5 * hw))), body)
        img = painter.paint(img, sd_circle(shape, cx, cy - hh - 0.09 * h, 0.09 * h), skin)
        length = 2.0 * hh * rng.uniform(0.85, 1.0)
        r = max(10.0, 0.1 * length)  # the shoulder sits on the torso's upper-right corner
        sx, sy = cx + hw - r * rng.uniform(0.2, 1.0), cy - hh + r * rng.uniform(0.6, 1.6)
    truth = img.copy()
    lines = None if style == "painted" else painter.lines.copy()
    a0 = math.radians(rng.uniform(82, 100))  # hanging down along the torso's side
    u = np.array([math.cos(a0), math.sin(a0)])
    bones = np.array([[sx, sy], [sx, sy] + u * 0.48 * length, [sx, sy] + u * 0.9 * length,
                      [sx, sy] + u * 1.05 * length])
    r0 = max(10.0, 0.1 * length)
    radii = np.array([r0, 0.85 * r0, 0.7 * r0])
    sd_arm = sd_chain(shape, bones, radii)
    arm_colour = rng.uniform(0.3, 0.95, 3)
    image = painter.paint(img, sd_arm, arm_colour)
    target = fk(bones, pose_angles(rng, pose))
    lasso = lasso_of(sd_arm, float(rng.uniform(2.0, 5.0)))
    return Case(f"{style}/{pose}", style, pose, image.astype(np.float32), truth.astype(np.float32),
                lasso, bones, target, lines)


def family(seed, styles=STYLES, poses=POSES, shape=(360, 360)):
    """Every (style, pose) case of the family named by ``seed``."""
    out = []
    for style in styles:
        for pose in poses:
            rng = np.random.default_rng([seed, STYLES.index(style), POSES.index(pose)])
            out.append(figure(rng, style, pose, shape))
    return out
