"""Local frames along a bone chain, and placing cage vertices in them.

Every cage vertex hangs off the chain in one of two kinds of frame:

* a **joint frame** (``frame = 0``) at joint ``k``: origin ``B_k``, tangent along
  the end bone at a chain end, along ``B_{k+1} - B_{k-1}`` at an inner joint
  (the paper's rule), normal the tangent turned by +90 degrees;
* a **bone frame** (``frame = 1``) of bone ``k`` (from ``B_k`` to ``B_{k+1}``):
  origin ``B_k``, tangent along the bone; the along-bone coordinate is stored as a
  fraction of the bone's length so a stretched bone carries its vertices along.

A vertex is ``origin + u * tangent + v * normal`` in its frame.
"""
from __future__ import annotations

import numpy as np

JOINT, BONE = 0, 1


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


def joint_tangents(bones: np.ndarray) -> np.ndarray:
    """Unit tangent at each joint by the paper's rule."""
    b = np.asarray(bones, np.float64)
    t = np.empty_like(b)
    t[0] = b[1] - b[0]
    t[-1] = b[-1] - b[-2]
    if len(b) > 2:
        t[1:-1] = b[2:] - b[:-2]
        # a chain folded back on itself (B_{k-1} == B_{k+1}): fall back to the incoming bone
        degenerate = np.linalg.norm(t[1:-1], axis=1) < 1e-9
        t[1:-1][degenerate] = (b[1:-1] - b[:-2])[degenerate]
    return _unit(t)


def normals(tangents: np.ndarray) -> np.ndarray:
    return np.column_stack([-tangents[:, 1], tangents[:, 0]])


def bone_tangents(bones: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.diff(np.asarray(bones, np.float64), axis=0)
    return _unit(d), np.linalg.norm(d, axis=1)


def place(bones: np.ndarray, owners: np.ndarray, frames: np.ndarray, local: np.ndarray) -> np.ndarray:
    """World positions of vertices given in local frames of ``bones``."""
    b = np.asarray(bones, np.float64)
    out = np.empty((len(owners), 2))
    jt = joint_tangents(b)
    jn = normals(jt)
    bt, bl = bone_tangents(b)
    bn = normals(bt)
    for i, (k, f) in enumerate(zip(owners, frames)):
        u, v = local[i]
        if f == JOINT:
            out[i] = b[k] + u * jt[k] + v * jn[k]
        else:
            out[i] = b[k] + u * bl[k] * bt[k] + v * bn[k]
    return out


def to_local(bones: np.ndarray, owner: int, frame: int, point: np.ndarray) -> tuple[float, float]:
    """Local coordinates of a world point in the given frame of ``bones``."""
    b = np.asarray(bones, np.float64)
    d = np.asarray(point, np.float64) - b[owner]
    if frame == JOINT:
        t = joint_tangents(b)[owner]
        n = np.array([-t[1], t[0]])
        return float(d @ t), float(d @ n)
    bt, bl = bone_tangents(b)
    t = bt[owner]
    n = np.array([-t[1], t[0]])
    return float(d @ t) / bl[owner], float(d @ n)


def rebuild_mask(bones: np.ndarray, pose: np.ndarray, owners: np.ndarray, frames: np.ndarray,
                 rule: str) -> tuple[np.ndarray, np.ndarray]:
    """Which vertices a pose rebuilds, and each joint's 'moved' flag.

    ``rule="moved"`` (the paper): a joint-frame vertex is rebuilt when its own
    joint moved; ``rule="neighbours"``: also when a joint its frame depends on
    (the neighbours along the chain) moved.  A bone-frame vertex is rebuilt when
    either end of its bone moved.
    """
    moved = np.linalg.norm(np.asarray(pose) - np.asarray(bones), axis=1) > 1e-9
    n = len(moved)
    if rule == "neighbours":
        frame_moved = moved.copy()
        frame_moved[:-1] |= moved[1:]
        frame_moved[1:] |= moved[:-1]
    else:
        frame_moved = moved
    bone_moved = moved[:-1] | moved[1:]
    out = np.empty(len(owners), bool)
    for i, (k, f) in enumerate(zip(owners, frames)):
        out[i] = frame_moved[k] if f == JOINT else bone_moved[min(k, n - 2)]
    return out, moved


def translate(bones: np.ndarray, pose: np.ndarray, owners: np.ndarray, frames: np.ndarray,
              local: np.ndarray) -> np.ndarray:
    """Per-vertex displacement in translate mode: the owner joint's (or bone's, blended) motion."""
    d = np.asarray(pose, np.float64) - np.asarray(bones, np.float64)
    out = np.empty((len(owners), 2))
    for i, (k, f) in enumerate(zip(owners, frames)):
        if f == JOINT:
            out[i] = d[k]
        else:
            s = float(np.clip(local[i][0], 0.0, 1.0))
            out[i] = (1 - s) * d[k] + s * d[k + 1]
    return out
