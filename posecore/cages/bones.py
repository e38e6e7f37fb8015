"""The paper's cage generator, ``bones``.

For a chain ``B_0 .. B_{n-1}`` (root first):

* each end point gives 3 vertices: one on the extension of its end bone beyond
  the end point, two perpendicular to the end bone at the end point;
* each inner joint ``B_k`` gives 2 vertices on the line through ``B_k``
  perpendicular to ``B_{k-1} - B_{k+1}``;

3 + 3 + 2(n - 2) vertices in all, in order: left side root to tip, the tip's
extension, right side tip to root, the root's extension.

Offsets are tight: each vertex sits as far out as the selection reaches in its
direction near its joint, plus a margin.  Then, while a selected pixel lies
outside the cage or closer than ``MARGIN`` to it, the vertices of the offending
edge are pushed outward; if that does not settle it, a vertex is added on that
edge (in the frame of the nearest bone, ``extra = True``).  The result is a
simple polygon containing every selected pixel centre at least ``MARGIN`` px
inside, or a :class:`~posecore.errors.PosecoreError` saying why none exists.

Posing (``deform``): ``natural`` rebuilds the vertices of moved joints from the
moved chain by the same rule (so a hand turns with its bone); ``translate``
moves them with their joint and keeps their orientation; vertices whose joints
did not move stay put.  ``joint_rule`` chooses which vertices count as moved
(see :func:`posecore.cages.frames.rebuild_mask`); the posing is
:class:`posecore.cages.base.CageBase`'s.
"""
from __future__ import annotations

import numpy as np
from scipy import ndimage

from ..data import Cage, Selection
from ..errors import PosecoreError
from ..geometry import distance_to_segments, is_simple_polygon, points_in_polygon
from . import frames as fr
from .base import CageBase

#: every selected pixel centre lies at least this far inside the cage
MARGIN = 2.0
#: the generator aims a little further out, so rounding never breaks MARGIN
TARGET = MARGIN + 1.0
MAX_PUSHES = 60
MAX_EXTRA = 24


def selected_points(selection: Selection) -> np.ndarray:
    """Centres of the selection's boundary pixels (enough to check containment)."""
    sel = selection.coverage > 0
    edge = sel & ~ndimage.binary_erosion(sel)
    ys, xs = np.nonzero(edge)
    return np.column_stack([xs + 0.5, ys + 0.5])


def paper_layout(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Owners, frames and unit local directions of the paper's 3 + 3 + 2(n-2) vertices."""
    owners, local = [], []
    for k in range(n):                      # left side, root to tip
        owners.append(k); local.append((0.0, 1.0))
    owners.append(n - 1); local.append((1.0, 0.0))   # tip extension
    for k in range(n - 1, -1, -1):          # right side, tip to root
        owners.append(k); local.append((0.0, -1.0))
    owners.append(0); local.append((-1.0, 0.0))      # root extension
    return np.array(owners), np.zeros(len(owners), int), np.array(local, np.float64)


def reach(points: np.ndarray, bones: np.ndarray, owner: int, direction: np.ndarray,
          tangent: np.ndarray) -> float:
    """How far the selection reaches from joint ``owner`` along ``direction`` near that joint."""
    if len(points) == 0:
        return 0.0
    b = bones
    d = points - b[owner]
    along = d @ tangent
    lo = -np.linalg.norm(b[owner] - b[owner - 1]) / 2 if owner > 0 else -np.inf
    hi = np.linalg.norm(b[owner + 1] - b[owner]) / 2 if owner < len(b) - 1 else np.inf
    is_side = abs(direction @ tangent) < 0.5
    if is_side:
        near = (along >= lo) & (along <= hi)
    else:  # an end's extension: everything beyond the end point
        near = np.ones(len(points), bool)
    if not near.any():
        return 0.0
    return max(0.0, float((d[near] @ direction).max()))


def tight_layout(bones: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Owners, frames and local coordinates of the paper's vertices (:func:`paper_layout`),
    each as far out in its direction as ``points`` reach near its joint, plus ``TARGET``."""
    owners, frames, dirs = paper_layout(len(bones))
    tangents = fr.joint_tangents(bones)
    local = np.empty_like(dirs)
    for i, (k, (u, v)) in enumerate(zip(owners, dirs)):
        t = tangents[k]
        world = u * t + v * np.array([-t[1], t[0]])
        local[i] = dirs[i] * (reach(points, bones, k, world, t) + TARGET)
    return owners, frames, local


class BonesCage(CageBase):
    """The paper's cage: 3 vertices per chain end, 2 per inner joint, tight offsets."""

    name = "bones"

    def build(self, bones: np.ndarray, selection: Selection) -> Cage:
        bones = np.asarray(bones, np.float64)
        pts = selected_points(selection)
        owners, frames, local = tight_layout(bones, pts)
        return fit_cage(self.name, bones, pts, owners, frames, local,
                        np.zeros(len(owners), bool))


def fit_cage(name, bones, pts, owners, frames, local, extra) -> Cage:
    """Push vertices out (and add some) until the cage contains ``pts`` with the margin."""
    owners, frames, local, extra = owners.copy(), frames.copy(), local.copy(), extra.copy()
    pushes = 0
    while True:
        verts = fr.place(bones, owners, frames, local)
        bad, edge, need = violations(verts, pts)
        if not bad.any():
            break
        if pushes < MAX_PUSHES:
            pushes += 1
            for e in np.unique(edge[bad]):
                amount = float(need[bad & (edge == e)].max())
                for i in (e, (e + 1) % len(verts)):
                    if frames[i] == fr.BONE:  # out along the bone's normal, on its side
                        local[i, 1] += np.sign(local[i, 1] or 1.0) * amount
                    else:  # further out along the vertex's own direction from its joint
                        local[i] += local[i] / max(np.linalg.norm(local[i]), 1e-12) * amount
            continue
        if extra.sum() >= MAX_EXTRA:
            raise PosecoreError(
                f"cannot build a cage around the selection: {int(bad.sum())} selected pixels stay "
                f"within {MARGIN:g} px of the cage (is the selection far from the bones?)")
        # add a vertex on the worst edge, out past the worst pixel
        worst = np.argmax(np.where(bad, need, -np.inf))
        e = int(edge[worst])
        a, b = verts[e], verts[(e + 1) % len(verts)]
        normal = outward_normal(verts, e)
        p = pts[worst]
        t = np.clip((p - a) @ (b - a) / max((b - a) @ (b - a), 1e-12), 0.05, 0.95)
        foot = a + t * (b - a)
        depth = (p - foot) @ normal  # >0 when the pixel is outside
        new = foot + normal * (depth + TARGET + 0.5)
        bone = nearest_bone(bones, new)
        u, v = fr.to_local(bones, bone, fr.BONE, new)
        owners = np.insert(owners, e + 1, bone)
        frames = np.insert(frames, e + 1, fr.BONE)
        local = np.insert(local, e + 1, [u, v], axis=0)
        extra = np.insert(extra, e + 1, True)
        pushes = MAX_PUSHES // 2
    if not is_simple_polygon(verts):
        raise PosecoreError(
            "cannot build a simple cage around the selection for these bones: the cage folds over "
            "itself (place the joints along the part, root first)")
    return Cage(vertices=verts, owners=owners, frames=frames, local=local, extra=extra, generator=name)


def outward_normal(verts: np.ndarray, e: int) -> np.ndarray:
    a, b = verts[e], verts[(e + 1) % len(verts)]
    d = (b - a) / max(np.linalg.norm(b - a), 1e-12)
    n = np.array([d[1], -d[0]])
    area = 0.5 * np.sum(verts[:, 0] * np.roll(verts[:, 1], -1) - np.roll(verts[:, 0], -1) * verts[:, 1])
    # for a positively oriented polygon (x right, y up convention of the shoelace) (dy, -dx) points out
    return n if area > 0 else -n


def violations(verts: np.ndarray, pts: np.ndarray):
    """Points outside the cage or too close to it: mask, nearest edge, push needed."""
    a = verts
    b = np.roll(verts, -1, axis=0)
    dist, edge, _ = distance_to_segments(pts, a, b)
    inside = points_in_polygon(pts, verts)
    signed = np.where(inside, dist, -dist)
    need = TARGET - signed
    bad = signed < MARGIN + 0.25
    return bad, edge, need


def nearest_bone(bones: np.ndarray, p: np.ndarray) -> int:
    _, idx, _ = distance_to_segments(p[None], bones[:-1], bones[1:])
    return int(idx[0])
