"""Joint-chain interaction: what dragging one joint does to the others.

Pure functions on lists of ``(x, y)`` joints, root first.  This is UI
interaction logic (where the user's hand puts the joints); the geometry that
turns joints into a deformation (cage, weights, warp) is posecore's.

* ``fk``: dragging joint ``k`` rotates the bone ``k-1 -> k`` about joint
  ``k-1`` towards the pointer (its length kept) and carries joints ``k+1...``
  rigidly with it.  Dragging the root translates the whole chain.
* ``ik``: dragging joint ``k >= 2`` places it by two-bone inverse kinematics:
  joint ``k-2`` stays, joint ``k-1`` bends so that both bone lengths are kept
  and the tip reaches the pointer (or as far as it can towards it); joints
  after ``k`` are carried rigidly with bone ``k-1 -> k``.  For ``k < 2`` it
  falls back to ``fk``.
* ``free``: only joint ``k`` moves (the paper's behaviour).
"""
from __future__ import annotations

import math

DRAG_MODES = ("fk", "ik", "free")


def _rotate(p, centre, angle):
    c, s = math.cos(angle), math.sin(angle)
    dx, dy = p[0] - centre[0], p[1] - centre[1]
    return (centre[0] + c * dx - s * dy, centre[1] + s * dx + c * dy)


def _angle(a, b):
    return math.atan2(b[1] - a[1], b[0] - a[0])


def _rigid(points, old_a, old_b, new_a, new_b):
    """Carry ``points`` with the segment old_a->old_b moving to new_a->new_b (rotation + translation)."""
    turn = _angle(new_a, new_b) - _angle(old_a, old_b)
    out = []
    for p in points:
        q = _rotate(p, old_a, turn)
        out.append((q[0] + new_a[0] - old_a[0], q[1] + new_a[1] - old_a[1]))
    return out


def drag(joints, k: int, target, mode: str = "fk"):
    """The chain after dragging joint ``k`` to ``target``; ``joints`` is not modified."""
    pts = [(float(x), float(y)) for x, y in joints]
    if not 0 <= k < len(pts):
        raise IndexError(k)
    tx, ty = float(target[0]), float(target[1])
    if mode not in DRAG_MODES:
        raise ValueError(f"unknown drag mode {mode!r}")
    if mode == "free":
        pts[k] = (tx, ty)
        return pts
    if k == 0:
        dx, dy = tx - pts[0][0], ty - pts[0][1]
        return [(x + dx, y + dy) for x, y in pts]
    if mode == "ik" and k >= 2:
        return _two_bone(pts, k, (tx, ty))
    parent = pts[k - 1]
    if math.dist(parent, (tx, ty)) < 1e-9:
        return pts
    turn = _angle(parent, (tx, ty)) - _angle(parent, pts[k])
    return pts[:k] + [_rotate(p, parent, turn) for p in pts[k:]]


def _two_bone(pts, k, target):
    a, b, c = pts[k - 2], pts[k - 1], pts[k]
    l1, l2 = math.dist(a, b), math.dist(b, c)
    d = math.dist(a, target)
    reach_max, reach_min = l1 + l2, abs(l1 - l2)
    d_eff = min(max(d, reach_min + 1e-9), reach_max - 1e-9) if reach_max > 1e-9 else 0.0
    base = _angle(a, target) if d > 1e-9 else _angle(a, c)
    # angle at a between a->target and a->b (law of cosines)
    cos_a = (l1 * l1 + d_eff * d_eff - l2 * l2) / max(2 * l1 * d_eff, 1e-12)
    alpha = math.acos(max(-1.0, min(1.0, cos_a)))
    # keep the bend on the side it is now
    cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    sign = -1.0 if cross > 0 else 1.0
    nb = (a[0] + l1 * math.cos(base + sign * alpha), a[1] + l1 * math.sin(base + sign * alpha))
    tip_dir = _angle(nb, (a[0] + d_eff * math.cos(base), a[1] + d_eff * math.sin(base)))
    nc = (nb[0] + l2 * math.cos(tip_dir), nb[1] + l2 * math.sin(tip_dir))
    rest = _rigid(pts[k + 1:], b, c, nb, nc)
    return pts[:k - 1] + [nb, nc] + rest


def nearest(joints, point, radius: float):
    """Index of the joint nearest ``point`` within ``radius``, else None."""
    best, best_d = None, radius
    for i, j in enumerate(joints):
        d = math.dist(j, point)
        if d <= best_d:
            best, best_d = i, d
    return best
