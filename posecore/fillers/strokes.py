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
* **Shape**: where the two directions' rays meet ahead of both ends and the line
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


def _u_turn(a, b, away, n):
    """Two corners and a straight side joining parallel ends ``a`` and ``b`` (None: no room).

    The side is pushed as far along the ends' common direction as the hole allows
    (every sample within :data:`SLACK` of it, the corners rounded as little as
    needed, :data:`FILLETS`, or without ink as much as fits): what the hole covered of the region between the two
    lines is taken to be region, its covered side kept straight.  The pushes are tried
    outwards from the ends; those that do not fit before the first that does are
    skipped (the hole may begin a few px past where the lines enter it), and the
    search stops at the first that does not fit after it.  The side is then drawn back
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
            y, x = np.round(pts[:, 0]).astype(int), np.round(pts[:, 1]).astype(int)
            if (y < 0).any() or (y >= h).any() or (x < 0).any() or (x >= w).any():
                return None
            if (away[y, x] > SLACK).mean() <= 0.02:
                return pts
        return None

    best = None
    for s in np.arange(2.0, h + w, 1.0):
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


def curve(a, b, away=None):
    """Sample points (N, 2) of the curve joining ends ``a`` and ``b`` (None: cannot join).

    ``away`` (distance to the hole) is needed for a U turn (parallel ends).
    """
    p, q = a.point, b.point
    chord = q - p
    dist = float(np.linalg.norm(chord))
    n = max(int(dist * DENSITY * 1.5), 8)
    if away is not None and np.dot(a.direction, b.direction) > np.cos(np.radians(U_TURN)):
        return _u_turn(a, b, away, n)
    corner = _corner(a, b)
    if corner is not None:
        return _polyline(np.array([p, corner, q]), n)
    c1 = p + a.direction * dist / 3.0
    c2 = q + b.direction * dist / 3.0
    u = np.linspace(0.0, 1.0, n)[:, None]
    return ((1 - u) ** 3 * p + 3 * (1 - u) ** 2 * u * c1 + 3 * (1 - u) * u ** 2 * c2 + u ** 3 * q)


def pair_ends(ends, domain, clear=(), ink=None):
    """Greedy pairing of compatible ends by cost; returns ``[(i, j, samples)]``.

    A curve may run over the known ``ink`` as if inside the hole (a line along a visible line).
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
        pts = curve(ends[i], ends[j], away)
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
