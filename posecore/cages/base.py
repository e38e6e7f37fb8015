"""The base class of cage generators: a generator writes :meth:`CageBase.build`, the rest is here.

A cage vertex hangs off the bone chain: an *owner* (a joint or a bone), a *frame* (joint
or bone frame, :mod:`posecore.cages.frames`) and *local* coordinates in it.  From those
the base class poses the cage for every mode:

* ``natural``: the vertices whose frame moved are rebuilt in the posed frames (a hand
  turns with its bone); which count as moved is the spec's ``joint_rule``
  (:func:`posecore.cages.frames.rebuild_mask`); the others stay put;
* ``translate``: every vertex moves with its joint (a bone-frame vertex with the blend
  of its bone's two joints) and keeps its orientation;
* ``cage``: the spec gives the posed cage itself (:meth:`posecore.Rig.pose_cage`).

:meth:`CageBase.hang` turns polygon vertices into such a cage (each vertex in the frame
of its nearest bone), so a generator that only computes a polygon is a few lines: see
``examples/posecore-hull-cage`` and ``docs/plugins.md``.
"""
from __future__ import annotations

import numpy as np

from ..data import Cage, Selection
from ..errors import PosecoreError
from ..geometry import distance_to_segments, is_simple_polygon
from . import frames as fr


class CageBase:
    """What every cage generator shares: posing (:meth:`deform`) and building a
    :class:`~posecore.data.Cage` from owners / frames / local coordinates (:meth:`make`,
    :meth:`hang`).  Subclasses set ``name`` and write :meth:`build`."""

    name: str = ""

    def build(self, bones: np.ndarray, selection: Selection) -> Cage:
        """A simple polygon containing the (non-empty) selection, hung off the rest ``bones``."""
        raise NotImplementedError(f"cage generator {self.name!r} does not implement build()")

    def make(self, bones: np.ndarray, owners, frames, local, extra=None) -> Cage:
        """The cage of vertices given in local frames of the rest ``bones``, named after this generator."""
        owners = np.asarray(owners, np.int64)
        frames = np.asarray(frames, np.int64)
        local = np.asarray(local, np.float64).reshape(len(owners), 2)
        extra = np.zeros(len(owners), bool) if extra is None else np.asarray(extra, bool)
        vertices = fr.place(np.asarray(bones, np.float64), owners, frames, local)
        return Cage(vertices=vertices, owners=owners, frames=frames, local=local, extra=extra,
                    generator=self.name)

    def hang(self, bones: np.ndarray, vertices) -> Cage:
        """The cage with these polygon ``vertices`` (K, 2), each in the frame of its nearest bone.

        Raises :class:`~posecore.errors.PosecoreError` when the polygon is not simple.
        """
        bones = np.asarray(bones, np.float64)
        vertices = np.asarray(vertices, np.float64)
        if len(vertices) < 3 or not is_simple_polygon(vertices):
            raise PosecoreError(f"cage generator {self.name!r}: the cage is not a simple polygon")
        _, owners, _ = distance_to_segments(vertices, bones[:-1], bones[1:])
        local = [fr.to_local(bones, int(k), fr.BONE, v) for k, v in zip(owners, vertices)]
        return self.make(bones, owners, np.full(len(vertices), fr.BONE), local)

    def deform(self, cage: Cage, bones: np.ndarray, pose: np.ndarray, mode: str,
               joint_rule: str) -> np.ndarray:
        """(K, 2) posed cage vertices for mode ``natural`` or ``translate`` (see the module docstring)."""
        return deform_cage(cage, bones, pose, mode, joint_rule)


def deform_cage(cage: Cage, bones, pose, mode: str, joint_rule: str) -> np.ndarray:
    """Posed cage vertices from the cage's owners / frames / local (see the module docstring)."""
    out = np.array(cage.vertices, np.float64)
    if mode == "natural":
        rebuild, _ = fr.rebuild_mask(bones, pose, cage.owners, cage.frames, joint_rule)
        moved = fr.place(pose, cage.owners, cage.frames, cage.local)
        out[rebuild] = moved[rebuild]
    elif mode == "translate":
        out = out + fr.translate(bones, pose, cage.owners, cage.frames, cage.local)
    else:
        raise PosecoreError(f"unknown mode {mode!r}")
    return out
