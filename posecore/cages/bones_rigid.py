"""The ``bones-rigid`` cage generator: the paper's cage plus vertex pairs that ride the bones.

Harmonic coordinates are smooth everywhere: with only the paper's vertices
(3 at each chain end, 2 at each inner joint) an elbow bend spreads over the
whole upper arm and forearm, which bend like rubber.  ``bones-rigid`` keeps
the paper's vertices and rule (see :mod:`posecore.cages.bones`) and adds, on
each bone, pairs of vertices -- one each side -- in that **bone's frame**
(along-bone position as a fraction of its length, offset along its normal).
In ``natural`` mode a pair is rebuilt from the posed bone, i.e. it moves
rigidly with it; the cage is then rigid along the bone and the harmonic blend
is confined to the gap between a joint's own vertices and the nearest pairs:
the limb bends at the joint, the bones stay straight.

Layout of bone ``k`` (length ``L``): pairs at distance :data:`GAP` x (the
side's offset) from each inner joint, and in between at most
:data:`SPACING` x (the limb's half width) apart; chain ends (which have their
own 3 vertices) need no gap.  Offsets are tight like the paper's: how far the
selection reaches along the normal near the pair, plus the margin; the
shared push-out (:func:`posecore.cages.bones.fit_cage`) then fixes any edge
that still cuts the selection.  Added vertices have ``Cage.extra = True``: the
paper's own vertices are exactly those with ``extra == False``.

Posing: ``natural`` places the pairs in the posed bone frames and the paper's
vertices by the joint rule (:func:`posecore.cages.frames.rebuild_mask`); a
rebuilt inner-joint vertex keeps its distance from the two bones (its offset
is divided by how much the bend tilts the joint line against the bones,
:func:`miter_scale`), so a bent joint is as thick as the limb instead of
pinched by ``cos(bend / 2)``.  ``translate`` moves each vertex with its joint,
and a pair with the blend of its bone's two joints (a bone's side stays a
straight line between its moved ends).
"""
from __future__ import annotations

import numpy as np

from ..data import Cage, Selection
from . import frames as fr
from .base import CageBase, deform_cage
from .bones import TARGET, fit_cage, selected_points, tight_layout

#: a pair sits this many times its side's offset away from an inner joint
#: (beyond the inner corner of a right-angle bend, so the cage does not fold there)
GAP = 1.25
#: pairs along a bone are at most this many limb half widths apart
SPACING = 2.0
#: a rebuilt joint vertex moves out at most this many times its rest offset
MAX_MITER = 2.0


def side_reach(points: np.ndarray, bones: np.ndarray, bone: int, s: float, window: float,
               side: float) -> float:
    """How far the selection reaches from bone ``bone`` along its ``side`` normal near ``s`` px along it.

    Parameters
    ----------
    points : (N, 2) selected points.
    bones : (n, 2) rest chain.
    bone : bone index (from joint ``bone`` to ``bone + 1``).
    s : distance along the bone, px from its start joint.
    window : points whose along-bone position is within ``window`` px of ``s`` count.
    side : +1 for the normal side (tangent turned +90 degrees), -1 for the other.
    """
    a, b = bones[bone], bones[bone + 1]
    t = (b - a) / np.linalg.norm(b - a)
    nrm = np.array([-t[1], t[0]]) * side
    d = points - a
    near = np.abs(d @ t - s) <= window
    if not near.any():
        return 0.0
    return max(0.0, float((d[near] @ nrm).max()))


def limb_half_width(points: np.ndarray, bones: np.ndarray, bone: int, side: float) -> float:
    """The limb's half width on one side of a bone: the median reach over the bone's middle half.

    The ends of a bone are left out (a root end may hold a piece of the body the
    lasso took along, a joint the round caps); the median ignores a stray bump.
    """
    length = float(np.linalg.norm(bones[bone + 1] - bones[bone]))
    stations = np.linspace(0.25 * length, 0.75 * length, 5)
    window = max(0.05 * length, 1.0)
    reach_ = [side_reach(points, bones, bone, s, window, side) for s in stations]
    return max(float(np.median(reach_)), 1.0)


def pair_positions(length: float, gap_start: float, gap_end: float, spacing: float) -> np.ndarray:
    """Distances along a bone (px from its start) of its vertex pairs.

    Pairs start ``gap_start`` after the start joint and end ``gap_end`` before
    the end joint, at most ``spacing`` apart; a free stretch shorter than half
    the spacing gets one pair in its middle, a bone with no free stretch none.
    """
    lo, hi = gap_start, length - gap_end
    if hi < lo - 1e-9:
        return np.zeros(0)
    if hi - lo < 0.5 * spacing:
        return np.array([0.5 * (lo + hi)])
    count = int(np.ceil((hi - lo) / max(spacing, 1e-9))) + 1
    return np.linspace(lo, hi, count)


def rigid_layout(bones: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The paper's vertices with tight offsets, and the bone pairs, in polygon order.

    Returns
    -------
    owners, frames, local, extra : per vertex (see :class:`~posecore.data.Cage`).
    """
    n = len(bones)
    p_owners, _, paper_local = tight_layout(bones, points)  # the paper's vertices, as ``bones``
    left = {k: paper_local[k, 1] for k in range(n)}                 # v > 0 side
    right = {k: -paper_local[n + 1 + (n - 1 - k), 1] for k in range(n)}  # v < 0 side, as distance

    def pairs(k: int, side: float) -> list[tuple[float, float]]:
        a, b = bones[k], bones[k + 1]
        length = float(np.linalg.norm(b - a))
        offs = left if side > 0 else right
        width = limb_half_width(points, bones, k, side)   # of the limb itself, not what the lasso took along
        half = width + TARGET
        gap_start = GAP * min(offs[k], 2 * half) if k > 0 else 0.5 * SPACING * half
        gap_end = GAP * min(offs[k + 1], 2 * half) if k + 1 < n - 1 else 0.5 * SPACING * half
        out = []
        s_all = pair_positions(length, gap_start, gap_end, SPACING * width)
        window = 0.75 * width
        for s in s_all:
            v = side_reach(points, bones, k, s, window, side) + TARGET
            out.append((s / length, side * v))
        return out

    owners, frames, local, extra = [], [], [], []

    def add(owner, frame, loc, is_extra):
        owners.append(owner); frames.append(frame); local.append(loc); extra.append(is_extra)

    for k in range(n):                                   # left side, root to tip
        add(k, fr.JOINT, paper_local[k], False)
        if k < n - 1:
            for loc in pairs(k, +1.0):
                add(k, fr.BONE, loc, True)
    add(n - 1, fr.JOINT, paper_local[n], False)          # tip extension
    for j, k in enumerate(range(n - 1, -1, -1)):         # right side, tip to root
        add(k, fr.JOINT, paper_local[n + 1 + j], False)
        if k > 0:
            for loc in reversed(pairs(k - 1, -1.0)):
                add(k - 1, fr.BONE, loc, True)
    add(0, fr.JOINT, paper_local[2 * n + 1], False)      # root extension
    return (np.array(owners), np.array(frames), np.array(local, np.float64), np.array(extra, bool))


def miter_scale(rest: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Per joint: how much to scale a joint vertex's offset so it keeps its distance from the bones.

    A vertex on the joint line (perpendicular to the paper's joint tangent) at
    offset ``v`` is ``v * c`` from the line of an adjacent bone, ``c`` the
    cosine between the joint tangent and that bone; a bend lowers ``c``.  The
    scale is ``c_rest / c_posed`` (with ``c`` the smaller of the two bones'),
    at most :data:`MAX_MITER`; 1 at the chain ends.
    """
    def tilt(chain):
        t = fr.joint_tangents(chain)
        bt, _ = fr.bone_tangents(chain)
        c = np.ones(len(chain))
        for k in range(1, len(chain) - 1):
            c[k] = min(abs(t[k] @ bt[k - 1]), abs(t[k] @ bt[k]))
        return c
    c_rest, c_pose = tilt(np.asarray(rest, np.float64)), tilt(np.asarray(pose, np.float64))
    return np.minimum(c_rest / np.maximum(c_pose, 1e-6), MAX_MITER)


class BonesRigidCage(CageBase):
    """The paper's cage plus bone-frame vertex pairs: bones stay straight, joints bend."""

    name = "bones-rigid"

    def build(self, bones: np.ndarray, selection: Selection) -> Cage:
        """Cage around ``selection`` for the rest chain ``bones`` (root first).

        Raises :class:`~posecore.errors.PosecoreError` when no simple cage holds the selection.
        """
        bones = np.asarray(bones, np.float64)
        pts = selected_points(selection)
        owners, frames, local, extra = rigid_layout(bones, pts)
        return fit_cage(self.name, bones, pts, owners, frames, local, extra)

    def deform(self, cage: Cage, bones: np.ndarray, pose: np.ndarray, mode: str,
               joint_rule: str) -> np.ndarray:
        """Posed cage vertices (see the module docstring)."""
        out = deform_cage(cage, bones, pose, mode, joint_rule)
        if mode != "natural":
            return out
        rebuild, _ = fr.rebuild_mask(bones, pose, cage.owners, cage.frames, joint_rule)
        scale = miter_scale(bones, pose)
        joint = (cage.frames == fr.JOINT) & rebuild
        if joint.any():
            local = cage.local.copy()
            local[:, 1] *= np.where(joint, scale[cage.owners], 1.0)
            out[joint] = fr.place(pose, cage.owners[joint], cage.frames[joint], local[joint])
        return out
