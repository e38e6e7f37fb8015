"""Curve completion: continue the lines that enter a hole across it.

Line ends (:class:`posecore.fillers.regions.End`) are paired greedily by cost, then
each pair is joined by a curve:

* **Compatible** ends are of the same kind (both ink of similar colour and width, or
  both boundaries without ink) and bound one region: crossing a hole, what is on a
  line's left as it enters is on its right as it leaves, so ``a.left`` meets
  ``b.right`` and ``a.right`` meets ``b.left``.  Two ends are one line when one of
  these meetings is the same opaque class (the region the line bounds goes on; the
  other side may change at a junction, e.g. a torso's bottom outline has the legs
  below it near the middle and the backdrop near its corner), or, with no opaque
  class shared, when no known side contradicts another and not only clear sides
  meet (the backdrop alone does not make two outlines one), except for an ink line
  whose other side is unknown at one end (the hole ran along the inside of the
  outline there, hiding the body beside it): the backdrop it bounds at both ends
  makes it one line.  Each *side* of an end
  is used once: at a junction the torso's bottom outline closes the torso with its
  upper side and the legs with its lower one.  The caller may map classes to region
  groups first (cel tones of one region are one group for ink lines).
* **Cost** of a pair: the distance between the entry points times
  ``(2.1 - cos a - cos b)``, ``a`` and ``b`` the angles between each end's direction
  and the chord towards the other end, so straight continuations are cheapest; a pair
  whose ends point away from each other is not a pair, unless their rays still meet ahead
  of both (a corner).
* **Shape**: where an end enters on a rounded corner (:class:`Corner`, fitted by
  :func:`.continuation.bend` to the region the two ends bound), a rounded box's side
  (:func:`_box_side`): on round that corner to where the line runs square to the other
  end's edge, straight, and into that edge by a corner as round, if it stays in the hole.
  An end that is a branch of an ink junction (:func:`.regions.line_ends`) is joined only so:
  its direction is its corner's, not a side's.  Otherwise, where the two directions' rays meet ahead of both ends and the line
  turns by more than :data:`CORNER` degrees, two straight segments through that
  point (a corner, as on a rounded-rectangle torso cut by an arm); otherwise a cubic
  Bezier with the ends' directions as tangents (control points a third of the chord
  along them).  A curve that runs farther than :data:`SLACK` px outside the hole for
  more than :data:`OUTSIDE` of its length is rejected: the lines do not meet inside it
  (running over visible ink counts as inside).  Ends pointing the same way (within
  :data:`U_TURN` degrees: the two outlines of a side the arm covered whole) are
  joined by a *U turn*: two corners and a straight side square to the end that
  meets the chord squarest, pushed as far as the hole allows (less :data:`SLACK`
  and half the width, or :data:`EDGE_INSET` more without ink), its corners rounded
  by the least of :data:`FILLETS` that keeps it inside, or for a boundary without ink
  (a shaded body's silhouette, whose corners are round) by the largest.
* **Drawing**: an ink curve gets its end's width and colour (the mean of the two
  ends), antialiased on the distance to the curve; every curve also draws a *wall*
  (the pixels within ``max(width / 2, 0.75)`` px of it, which is 8-connected) that
  region labels and colours do not cross.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy import ndimage

#: turning angle (degrees) above which meeting rays make a corner instead of a Bezier
CORNER = 35.0
#: a curve may run over known pixels for at most this share of its samples
OUTSIDE = 0.2
#: samples this close (px) to the hole still count as inside it (a line may run along its edge)
SLACK = 2.5
#: curve samples per pixel of length
DENSITY = 4.0


def shared(a, b, clear=()):
    """The sides by which two ends bound one opaque region, or None if they are not one line.

    Returns a list of ``(side of a, side of b)`` (``"L"`` / ``"R"``) whose classes are the
    same opaque class (see the module docstring); an empty list means compatible without
    a shared opaque class (unknown or clear sides only, none contradicting).
    """
    if (a.width > 0) != (b.width > 0):
        return None
    if a.width > 0:
        if np.abs(a.colour - b.colour).max() > 0.25:
            return None
        if max(a.width, b.width) > 2.2 * min(a.width, b.width) + 0.5:
            return None
    sides = [(s, t, key) for s, t, key in ((a.left, b.right, ("L", "R")), (a.right, b.left, ("R", "L")))
             if s >= 0 and t >= 0]
    common = [key for s, t, key in sides if s == t and s not in clear]
    if common:
        return common  # the region a line bounds continues: other sides may change at junctions
    if any(s != t for s, t, _ in sides):
        return None
    if sides and all(s in clear for s, _, _ in sides) and not (a.width > 0 and len(sides) == 1):
        return None  # (an ink line whose body side is unknown at one end: see the module docstring)
    return common


def compatible(a, b, clear=()):
    """Whether two ends may be the two ends of one line (see the module docstring)."""
    return shared(a, b, clear) is not None


#: ends whose directions are within this many degrees of parallel (same way) turn back: a U
U_TURN = 30.0


def _polyline(points, n):
    """``n`` samples per segment along the straight segments through ``points``."""
    u = np.linspace(0.0, 1.0, n)[:, None]
    return np.concatenate([p + u * (q - p) for p, q in zip(points[:-1], points[1:])])


#: a U turn's side without ink lies this much (px) farther in than one of ink would: the
#: hole's last pixels are the footprint's antialiased rim over the ground beyond the body
#: (an ink side's half width keeps its outer edge in already)
EDGE_INSET = 1.0

#: radii (px) tried for the rounded corners of a U turn (of ink the least, without ink the largest that fits)
FILLETS = (0.0, 4.0, 8.0, 12.0, 18.0, 26.0)


def _rounded(points, radius, n):
    """Samples along the straight segments through ``points``, inner corners rounded by ``radius``."""
    out = []
    start = points[0]
    for k in range(1, len(points) - 1):
        c = points[k]
        u = c - points[k - 1]
        v = points[k + 1] - c
        lu, lv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
        r = min(radius, 0.5 * lu, 0.5 * lv)
        u, v = u / max(lu, 1e-9), v / max(lv, 1e-9)
        p, q = c - u * r, c + v * r
        out.append(_polyline(np.array([start, p]), n))
        t = np.linspace(0.0, 1.0, max(int(4 * r * DENSITY), 2))[:, None]
        out.append((1 - t) ** 2 * p + 2 * t * (1 - t) * c + t ** 2 * q)
        start = q
    out.append(_polyline(np.array([start, points[-1]]), n))
    return np.concatenate(out)


#: the most samples a rounded corner of :func:`_rounded` has (its largest fillet)
QUAD_MAX = int(4 * max(FILLETS) * DENSITY)


def _deepest(away, d):
    """The farthest any pixel of the hole (``away`` 0) lies along unit direction ``d``."""
    y, x = np.nonzero(away == 0)
    return float(np.max(y * d[0] + x * d[1])) if y.size else -np.inf


def _in_hole(pts, away):
    """Whether the samples ``pts`` lie within :data:`SLACK` of the hole (``away``: the distance
    to it), all but 2 % of them; None when one falls off the image."""
    h, w = away.shape
    y, x = np.round(pts[:, 0]).astype(int), np.round(pts[:, 1]).astype(int)
    if (y < 0).any() or (y >= h).any() or (x < 0).any() or (x >= w).any():
        return None
    return bool((away[y, x] > SLACK).mean() <= 0.02)


def _u_turn(a, b, away, n):
    """Two corners and a straight side joining parallel ends ``a`` and ``b`` (None: no room).

    The side is pushed as far along the ends' common direction as the hole allows
    (every sample within :data:`SLACK` of it, the corners rounded as little as
    needed, :data:`FILLETS`, or without ink as much as fits): what the hole covered of the region between the two
    lines is taken to be region, its covered side kept straight.  The pushes are tried
    outwards from the ends; those that do not fit before the first that does are
    skipped (the hole may begin a few px past where the lines enter it), and the
    search stops at the first that does not fit after it, or where a side would lie
    beyond the hole's deepest pixel by more than :data:`SLACK` (no deeper one fits).  The side is then drawn back
    by :data:`SLACK` and half the ink width, and for a boundary without ink by
    :data:`EDGE_INSET` more.
    """
    chord = (b.point - a.point) / max(float(np.linalg.norm(b.point - a.point)), 1e-9)
    # the covered side runs square to the end that meets the chord squarest (a straight edge;
    # the other may enter on a rounded corner)
    d = min((a.direction, b.direction), key=lambda v: abs(float(np.dot(v, chord))))
    base = max(float(np.dot(a.point, d)), float(np.dot(b.point, d)))
    h, w = away.shape

    def fit(s):
        pa = a.point + (base - np.dot(a.point, d) + s) * d
        pb = b.point + (base - np.dot(b.point, d) + s) * d
        for r in (FILLETS[::-1] if a.width + b.width == 0 else FILLETS):  # see the module docstring
            pts = _rounded(np.array([a.point, pa, pb, b.point]), r, n)
            inside = _in_hole(pts, away)
            if inside is None:
                return None
            if inside:
                return pts
        return None

    # a side deeper than every pixel of the hole (``away`` 0) by SLACK and a rounded pixel's
    # 0.71 px lies farther than SLACK from it at all its straight samples, which are n of at
    # most 3 n + 2 * QUAD_MAX: where n outweighs 2 % of that, no deeper push fits either
    deepest = _deepest(away, d)
    stop = deepest - base + SLACK + 0.75 if n > 0.02 * (3 * n + 2 * QUAD_MAX) else np.inf
    best = None
    for s in np.arange(2.0, h + w, 1.0):
        if s > stop:
            break
        if fit(s) is None:
            if best is not None:
                break
            continue
        best = s
    if best is None:
        return None
    inset = EDGE_INSET if a.width + b.width == 0 else 0.0
    far = max(best - SLACK - inset - 0.25 * (a.width + b.width), 2.0)
    return fit(far)


def _corner(a, b):
    """Where the rays of ends ``a`` and ``b`` meet ahead of both, within twice their distance,
    if the line turns there by more than :data:`CORNER` degrees; else None."""
    chord = b.point - a.point
    dist = float(np.linalg.norm(chord))
    m = np.column_stack([a.direction, -b.direction])
    turn = np.degrees(np.arccos(np.clip(np.dot(a.direction, -b.direction), -1.0, 1.0)))
    if turn > CORNER and abs(np.linalg.det(m)) > 1e-6:
        s, t = np.linalg.solve(m, chord)
        if s > 0 and t > 0 and s < 2 * dist and t < 2 * dist:
            return a.point + s * a.direction
    return None


#: a box's side goes on at most this many degrees more round a corner the line entered on ...
SIDE_TURN = 150.0
#: ... which it has turned round by at least this many degrees at the entry: a shorter arc
#: leaves its radius, and so where the side lies, uncertain by more than the 2 px a line may
#: be off (set on seeds 1, 3-7 of the fill benchmark: arcs of 36-52 degrees put the side
#: within 2 px, of 26-33 not); the other end's corner, however short, still gives its edge
SIDE_SEEN = 35.0


def _rot(v):
    """``v`` turned by a right angle (the sense of :func:`_cross` > 0)."""
    return np.array([-v[1], v[0]])


def _cross(u, v):
    """The z component of the cross product of 2-vectors ``u`` and ``v``."""
    return float(u[0] * v[1] - u[1] * v[0])


class Corner(NamedTuple):
    """The rounded corner a line enters the hole on (:func:`.continuation.bend`)."""

    centre: np.ndarray  # (2,) its circle's centre
    radius: float       # its circle's radius, px (the line's own)
    turned: float       # how far the line has turned round it at the entry, degrees
    edge: np.ndarray    # (2,) a point of the straight edge before the corner (on the line)
    along: np.ndarray   # (2,) unit direction of that edge, towards the corner


def _box_side(s, b, away, n):
    """The side of a rounded box joining ends ``s`` and ``b``, each an ``(End, Corner or None)``
    pair (``b``'s corner given: the rounded corner it enters on); None where it does not fit.

    The line goes on round ``b``'s corner to where it runs square to ``s``'s edge (a box's
    sides meet square), straight along that side, and turns into ``s``'s edge by a corner as
    round as ``b``'s (a box's corners alike; less where ``s``'s edge comes closer to the
    side): the side lies where ``b``'s corner puts it, not where the hole ends, if the line
    has turned round it by :data:`SIDE_SEEN` degrees.  ``s``'s edge is its straight stretch
    before its own corner if it enters on one, else its end.
    Every sample lies within :data:`SLACK` of the hole (as a U turn's).
    """
    (s, cs), (b, cb) = s, b
    if cb.turned < SIDE_SEEN:
        return None
    centre, radius = cb.centre, cb.radius
    d, origin = (s.direction, s.point) if cs is None else (cs.along, cs.edge)
    rb = b.point - centre
    sense = 1.0 if _cross(rb, b.direction) > 0 else -1.0  # b runs round its corner this way
    turn = np.arctan2(sense * _cross(rb, d), float(np.dot(rb, d))) % (2 * np.pi)
    if turn > np.radians(SIDE_TURN):
        return None
    tangent = centre + radius * d  # where b's corner runs square to s's edge
    ahead = float(np.dot(tangent - origin, d))
    heading = -sense * _rot(d)  # along the side, from s's corner towards b's
    fillet = min(radius, ahead)
    pa = origin + ahead * d
    if fillet < 2.0 or float(np.dot(tangent - pa, heading)) < fillet:
        return None
    t = np.linspace(0.0, 0.5 * np.pi, max(int(fillet * DENSITY * 1.6), 2))[:, None]
    round_s = pa - fillet * d + fillet * heading + fillet * (np.cos(t) * -heading + np.sin(t) * d)
    t = np.linspace(0.0, turn, max(int(radius * turn * DENSITY), 2))[:, None]
    round_b = centre + radius * (np.cos(t) * d - sense * np.sin(t) * _rot(d))
    pts = np.concatenate([_polyline(np.array([origin, pa - fillet * d]), n), round_s,
                          _polyline(np.array([pa + fillet * heading, tangent]), n), round_b])
    start = int(np.argmin(np.hypot(*(pts - s.point).T)))  # s may enter on its own corner already
    pts = np.concatenate([_polyline(np.array([s.point, pts[start]]), 4), pts[start:],
                          _polyline(np.array([pts[-1], b.point]), 4)])
    return pts if _in_hole(pts, away) else None


def curve(a, b, away=None, corners=(None, None)):
    """Sample points (N, 2) of the curve joining ends ``a`` and ``b`` (None: cannot join).

    ``away`` (distance to the hole) is needed for a U turn (parallel ends) and a box's side;
    ``corners``: the rounded corner each end enters on, or None (:func:`.continuation.bend`).
    """
    p, q = a.point, b.point
    chord = q - p
    dist = float(np.linalg.norm(chord))
    n = max(int(dist * DENSITY * 1.5), 8)
    if away is not None and any(c is not None for c in corners):
        # round the corner the line has turned farther round (the better known one)
        ends = sorted(zip((a, b), corners), key=lambda ec: -1.0 if ec[1] is None else ec[1].turned)
        pts = _box_side(ends[0], ends[1], away, n)
        if pts is not None:
            return pts
    if a.junction or b.junction:  # (its direction is the corner's: no U turn, corner or Bezier)
        return None
    if away is not None and np.dot(a.direction, b.direction) > np.cos(np.radians(U_TURN)):
        return _u_turn(a, b, away, n)
    corner = _corner(a, b)
    if corner is not None:
        return _polyline(np.array([p, corner, q]), n)
    c1 = p + a.direction * dist / 3.0
    c2 = q + b.direction * dist / 3.0
    u = np.linspace(0.0, 1.0, n)[:, None]
    return ((1 - u) ** 3 * p + 3 * (1 - u) ** 2 * u * c1 + 3 * (1 - u) * u ** 2 * c2 + u ** 3 * q)


def pair_ends(ends, domain, clear=(), ink=None, bend=None):
    """Greedy pairing of compatible ends by cost; returns ``[(i, j, samples)]``.

    A curve may run over the known ``ink`` as if inside the hole (a line along a visible line).
    ``bend(i, side)``: the :class:`Corner` end ``i`` enters on, on the side (``"L"`` / ``"R"``)
    of the region it bounds with the other end, or None (a rounded box's side, :func:`_box_side`).
    """
    cand = []
    h, w = domain.shape
    for i in range(len(ends)):
        for j in range(i + 1, len(ends)):
            a, b = ends[i], ends[j]
            common = shared(a, b, clear)
            if common is None:
                continue
            chord = b.point - a.point
            d = float(np.linalg.norm(chord))
            if d < 2.0:
                continue
            u = chord / d
            ca, cb = float(np.dot(a.direction, u)), float(np.dot(b.direction, -u))
            parallel = np.dot(a.direction, b.direction) > np.cos(np.radians(U_TURN))
            # (an end may point a little away from the other when their rays still meet ahead of
            # both: a leg's outline meeting the rounded corner of a torso's bottom)
            if ((ca < 0.0 or cb < 0.0) and not (parallel and min(ca, cb) > -0.3)
                    and _corner(a, b) is None):
                continue
            cand.append((d * (2.1 - ca - cb), i, j, common))
    cand.sort(key=lambda c: c[0])
    used = set()
    out = []
    room = domain if ink is None else domain | ink
    away = ndimage.distance_transform_edt(~room) if cand else None
    for _, i, j, common in cand:
        # each side of a line continues one region boundary: a junction's line serves two
        keys = [k for sa, sb in (common or [("L", "R"), ("R", "L")]) for k in ((i, sa), (j, sb))]
        if any(key in used for key in keys):
            continue
        corners = (None, None)
        if bend is not None and common:  # the rounded corners on the side of the region they bound
            corners = (bend(i, common[0][0]), bend(j, common[0][1]))
        pts = curve(ends[i], ends[j], away, corners)
        if pts is None:
            continue
        y = np.clip(np.round(pts[:, 0]).astype(int), 0, h - 1)
        x = np.clip(np.round(pts[:, 1]).astype(int), 0, w - 1)
        inside = (pts[:, 0] >= 0) & (pts[:, 0] < h) & (pts[:, 1] >= 0) & (pts[:, 1] < w)
        if not inside.all() or (away[y, x] > SLACK).mean() > OUTSIDE:
            continue
        used.update(keys)
        out.append((i, j, pts))
    return out


def ray(end, domain):
    """Samples of a straight continuation of ``end`` until it leaves ``domain`` (None if it never enters)."""
    h, w = domain.shape
    step = 1.0 / DENSITY
    n = int(2 * (h + w) * DENSITY)
    t = np.arange(n) * step
    pts = end.point + t[:, None] * end.direction
    y = np.round(pts[:, 0]).astype(int)
    x = np.round(pts[:, 1]).astype(int)
    inside = (y >= 0) & (y < h) & (x >= 0) & (x < w)
    stop = np.flatnonzero(~inside)
    last = stop[0] if stop.size else n
    ind = np.zeros(n, bool)
    ind[:last] = domain[y[:last], x[:last]]
    entered = np.flatnonzero(ind)
    if entered.size == 0:
        return None
    after = np.flatnonzero(~ind[entered[0]:last])
    end_at = entered[0] + after[0] if after.size else last
    return pts[:end_at] if end_at > 2 * DENSITY else None


def distance_to(points, shape, reach):
    """Distance from every pixel centre within ``reach`` of ``points`` to the nearest sample.

    Returns
    -------
    (H, W) float ndarray
        ``inf`` farther than ``reach``.
    """
    from scipy.spatial import cKDTree
    h, w = shape
    out = np.full(shape, np.inf)
    y0 = max(int(np.floor(points[:, 0].min() - reach)), 0)
    y1 = min(int(np.ceil(points[:, 0].max() + reach)) + 1, h)
    x0 = max(int(np.floor(points[:, 1].min() - reach)), 0)
    x1 = min(int(np.ceil(points[:, 1].max() + reach)) + 1, w)
    if y1 <= y0 or x1 <= x0:
        return out
    yy, xx = np.mgrid[y0:y1, x0:x1]
    # sample coordinates are in pixel-index units (row, col) of pixel centres
    d, _ = cKDTree(points).query(np.column_stack([yy.ravel(), xx.ravel()]), distance_upper_bound=reach)
    out[y0:y1, x0:x1] = d.reshape(yy.shape)
    return out


def draw(ends, pairs, shape):
    """Rasterise the curves ``[(i, j, samples)]`` (``j`` may be None: a continued end).

    Returns
    -------
    ink_cover : (H, W) float ndarray, antialiased ink coverage in [0, 1].
    ink_colour : (H, W, 3) float ndarray, straight ink colour where covered.
    wall : (H, W) bool ndarray, the pixels labels and colours must not cross.
    """
    cover = np.zeros(shape)
    colour = np.zeros(shape + (3,))
    wall = np.zeros(shape, bool)
    for i, j, pts in pairs:
        a = ends[i]
        b = a if j is None else ends[j]
        width = 0.5 * (a.width + b.width)
        d = distance_to(pts, shape, width / 2 + 2.0)
        wall |= d <= max(width / 2, 0.75)
        if width > 0:
            c = np.clip(width / 2 + 0.5 - d, 0.0, 1.0)
            more = c > cover
            cover = np.where(more, c, cover)
            colour[more] = 0.5 * (a.colour + b.colour)
    return cover, colour, wall
