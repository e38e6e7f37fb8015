"""Which of the image's paths are the rest bones and which the target pose.

Pure logic on :class:`PathInfo` records (GIMP glue makes them from the image's paths), so it is
tested without GIMP.  A bone path is an open stroke with one anchor per joint, root first.

The preselection rule (what the dialog picks before the user chooses):

1. A path named like the rest bones (``bones``, ``rest``, ``skeleton``, ``rig``) is the rest; one
   named like the target (``pose``, ``target``) is the target.
2. Otherwise the *older* of the two most recently drawn bone paths with as many anchors is the
   rest and the newer one the target: draw the rest, then the target (GIMP puts the new path on
   top of the list and selects it, so neither list order nor the selection decides).  Age is the
   path's tattoo (GIMP numbers an image's items in creation order and keeps the numbers in XCF
   files), then its item id.
3. With a single bone path: its second stroke if it has one, else no target path — the joints
   are dragged on the preview.

Empty and closed paths are listed (so the user sees them) but never preselected.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

REST_NAMES = re.compile(r"\b(bones?|rest|skeleton|rig)\b", re.IGNORECASE)
TARGET_NAMES = re.compile(r"\b(pose|target)\b", re.IGNORECASE)

#: target choices that are not a path: the rest path's second stroke, or joints dragged by hand
SECOND_STROKE = "second-stroke"
DRAG = "drag"


class UserError(Exception):
    """A one-line message for the user (``posecore: error: ...``)."""


@dataclass(frozen=True)
class PathInfo:
    """What the dialog needs of one GIMP path."""

    ident: int          # GIMP item id (per session)
    tattoo: int         # per image, increasing with creation, saved in XCF
    name: str
    strokes: tuple = ()  # per stroke: tuple of (x, y) anchors
    closed: tuple = ()   # per stroke: closed?

    @property
    def age(self):
        return (self.tattoo, self.ident)

    @property
    def is_bones(self) -> bool:
        """An open first stroke of at least two anchors."""
        return bool(self.strokes) and not self.closed[0] and len(self.strokes[0]) >= 2

    def label(self) -> str:
        if not self.strokes:
            return f"{self.name} (empty)"
        if self.closed[0]:
            return f"{self.name} (closed)"
        n = len(self.strokes[0])
        extra = f", {len(self.strokes)} strokes" if len(self.strokes) > 1 else ""
        return f"{self.name} ({n} joints{extra})"


@dataclass(frozen=True)
class Choice:
    """The preselection: a rest path id and a target (a path id, SECOND_STROKE or DRAG)."""

    rest: int | None
    target: object = DRAG
    why: str = ""


def preselect(paths, remembered: tuple | None = None) -> Choice:
    """The rest and target the dialog shows first (see the module docstring).

    ``remembered`` is ``(rest name, target name or SECOND_STROKE/DRAG)`` from the last run on
    this same image; it wins when its paths are still there.
    """
    paths = sorted(paths, key=lambda p: p.age)
    bones = [p for p in paths if p.is_bones]
    by_name = {p.name: p for p in bones}
    if remembered and remembered[0] in by_name:
        rest = by_name[remembered[0]]
        target = remembered[1]
        if target in by_name and target != rest.name and _count(by_name[target]) == _count(rest):
            return Choice(rest.ident, by_name[target].ident, "the paths used last time on this image")
        if target == SECOND_STROKE and len(rest.strokes) > 1:
            return Choice(rest.ident, SECOND_STROKE, "the paths used last time on this image")
        if target == DRAG:
            return Choice(rest.ident, DRAG, "the paths used last time on this image")
    if not bones:
        return Choice(None, DRAG, "no open path with two or more anchors")
    named_rest = [p for p in bones if REST_NAMES.search(p.name)]
    named_target = [p for p in bones if TARGET_NAMES.search(p.name) and p not in named_rest]
    if named_rest:
        rest = named_rest[0]
        target = _target_for(rest, named_target or bones)
        return _finish(rest, target, f"{rest.name!r} is named like the rest bones")
    if named_target:
        target = named_target[-1]
        older = [p for p in bones if p is not target and _count(p) == _count(target)]
        if older:
            before = [p for p in older if p.age < target.age]
            rest = before[-1] if before else older[0]
            return Choice(rest.ident, target.ident, f"{target.name!r} is named like the target pose")
    # the older of the two most recent bone paths with as many anchors
    for target in reversed(bones):
        older = [p for p in bones if p.age < target.age and _count(p) == _count(target)]
        if older:
            rest = older[-1]
            return Choice(rest.ident, target.ident,
                          f"{rest.name!r} was drawn before {target.name!r}: the older path is the rest")
    rest = bones[-1]
    return _finish(rest, None, f"{rest.name!r} is the only bone path")


def _count(p: PathInfo) -> int:
    return len(p.strokes[0])


def _target_for(rest, candidates):
    """The newest candidate with as many anchors as ``rest``, preferring paths drawn after it."""
    same = [p for p in candidates if p is not rest and _count(p) == _count(rest)]
    if not same:
        return None
    newer = [p for p in same if p.age > rest.age]
    return (newer or same)[-1]


def _finish(rest, target, why) -> Choice:
    if target is not None:
        return Choice(rest.ident, target.ident, why)
    if len(rest.strokes) > 1 and len(rest.strokes[1]) == _count(rest):
        return Choice(rest.ident, SECOND_STROKE, why + "; its second stroke is the target")
    return Choice(rest.ident, DRAG, why + "; drag the joints on the preview")


def chains(paths, rest_id, target, dragged=None):
    """(rest joints, target joints) for a choice; raise UserError when they do not fit.

    ``target`` is a path id, SECOND_STROKE or DRAG (then ``dragged`` holds the joints).
    """
    by_id = {p.ident: p for p in paths}
    rest = by_id.get(rest_id)
    if rest is None:
        raise UserError("posecore: error: choose the path of the rest bones (draw it with the Paths "
                        "tool: one anchor per joint, root first)")
    if not rest.strokes:
        raise UserError(f"posecore: error: the path {rest.name!r} is empty (click the joints with "
                        f"the Paths tool, root first)")
    _open(rest.name, rest.closed[0])
    joints = list(rest.strokes[0])
    if len(joints) < 2:
        raise UserError(f"posecore: error: the rest bones {rest.name!r} have {len(joints)} anchor; "
                        f"a bone chain needs at least 2 (root first)")
    if target == DRAG:
        pose = list(dragged) if dragged is not None else list(joints)
        where = "the dragged joints"
    elif target == SECOND_STROKE:
        if len(rest.strokes) < 2:
            raise UserError(f"posecore: error: no target pose: choose a second path, or draw the target "
                            f"as a second stroke of {rest.name!r}")
        _open(f"{rest.name} (second stroke)", rest.closed[1])
        pose, where = list(rest.strokes[1]), f"{rest.name!r} (second stroke)"
    else:
        other = by_id.get(target)
        if other is None:
            raise UserError("posecore: error: the target path is gone from the image")
        if other.ident == rest.ident:
            raise UserError(f"posecore: error: the rest bones and the target pose are the same path "
                            f"{rest.name!r}; choose another target, or its second stroke")
        if not other.strokes:
            raise UserError(f"posecore: error: the target path {other.name!r} is empty")
        _open(other.name, other.closed[0])
        pose, where = list(other.strokes[0]), repr(other.name)
    if len(pose) != len(joints):
        raise UserError(f"posecore: error: the target pose {where} has {len(pose)} anchors but the rest "
                        f"bones {rest.name!r} have {len(joints)}; give both the same joints")
    return joints, pose


def _open(name, closed):
    if closed:
        raise UserError(f"posecore: error: the bone path {name!r} is closed; draw an open path "
                        f"(one anchor per joint, root first)")
