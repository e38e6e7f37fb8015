"""Persistence and the parts' state: plain Python, no Qt, no Krita, no numpy.

A :class:`Part` is a selection (its bounding rectangle and one coverage byte per pixel, as Krita
gives it), a joint chain placed root first, the current pose and a mode.  :class:`Rig` holds the
parts of one source layer top first (index 0 drawn on top) and turns them into the JSON kept in
the document's ``posecore-rig`` annotation.
"""
from __future__ import annotations

import base64
import math
import zlib
from dataclasses import dataclass, field

from . import chain
from .errors import UserError

RIG_VERSION = 2


@dataclass
class Part:
    key: str
    name: str
    rect: tuple  # (x, y, w, h) of the selection
    coverage: bytes  # w * h bytes
    bones: list = field(default_factory=list)
    pose: list = field(default_factory=list)
    mode: str = "natural"
    status: str = "placing"  # placing -> building -> ready | error
    cage: list = field(default_factory=list)  # posed cage (layer pixels)
    folded: bool = False
    error: str = ""
    keys: list = field(default_factory=list)  # [{"t": seconds, "joints", "mode"}] (the timeline)

    @property
    def ready(self) -> bool:
        return self.status == "ready"

    def to_json(self) -> dict:
        return {"key": self.key, "name": self.name, "rect": list(self.rect), "mode": self.mode,
                "selection": base64.b64encode(zlib.compress(self.coverage, 6)).decode("ascii"),
                "bones": [list(b) for b in self.bones], "pose": [list(b) for b in self.pose],
                "rigged": self.status in ("ready", "building"), "keys": self.keys}

    @classmethod
    def from_json(cls, raw: dict) -> "Part":
        rect = tuple(int(v) for v in raw["rect"])
        cov = zlib.decompress(base64.b64decode(raw["selection"]))
        if len(cov) != rect[2] * rect[3]:
            raise UserError("the saved rig's selection is damaged")
        return cls(str(raw["key"]), str(raw["name"]), rect, cov,
                   [tuple(b) for b in raw["bones"]], [tuple(b) for b in raw["pose"]],
                   raw.get("mode", "natural"), keys=list(raw.get("keys", [])))


class Rig:
    """The parts of one source layer (top first) and the user's choices."""

    def __init__(self):
        self.layer_id = ""
        self.size = (0, 0)
        self.parts: list[Part] = []
        self.active = -1
        self.drag_mode = "fk"
        self.fill = ""
        self._serial = 0
        self._drag = None

    @property
    def part(self):
        return self.parts[self.active] if 0 <= self.active < len(self.parts) else None

    def need_part(self) -> Part:
        if self.part is None:
            raise UserError("No part yet: select a body part in Krita and press 'Use selection'.")
        return self.part

    def add_part(self, rect, coverage: bytes) -> Part:
        self._serial += 1
        taken = {p.name for p in self.parts} | {p.key for p in self.parts}
        n = len(self.parts) + 1
        while f"part {n}" in taken:
            n += 1
        key = f"p{self._serial}"
        while key in taken:
            self._serial += 1
            key = f"p{self._serial}"
        part = Part(key, f"part {n}", tuple(rect), coverage)
        self.parts.insert(0, part)
        self.active = 0
        return part

    def remove_part(self, index: int) -> Part:
        part = self.parts.pop(index)
        self.active = min(self.active, len(self.parts) - 1)
        return part

    def move_part(self, index: int, delta: int) -> None:
        j = index + delta
        if 0 <= index < len(self.parts) and 0 <= j < len(self.parts):
            self.parts[index], self.parts[j] = self.parts[j], self.parts[index]
            self.active = j if self.active == index else (index if self.active == j else self.active)

    # ------------------------------------------------------------------ joints
    def add_joint(self, x: float, y: float) -> None:
        part = self.need_part()
        if part.status != "placing":
            raise UserError("This part is rigged: drag its joints, or press 'Reset joints' to place them again.")
        if part.bones and math.hypot(x - part.bones[-1][0], y - part.bones[-1][1]) < 1.0:
            raise UserError("A joint must not repeat the previous one.")
        part.bones.append((float(x), float(y)))
        part.pose = list(part.bones)

    def undo_joint(self) -> None:
        part = self.need_part()
        if part.status == "placing" and part.bones:
            part.bones.pop()
            part.pose = list(part.bones)

    def reset_joints(self) -> None:
        part = self.need_part()
        part.bones, part.pose, part.cage = [], [], []
        part.status, part.error, part.folded = "placing", "", False

    def hit(self, x: float, y: float, radius: float):
        part = self.part
        return None if part is None else chain.nearest(part.pose, (x, y), radius)

    def begin_drag(self, joint: int) -> None:
        if not self.need_part().ready:
            raise UserError("Rig the part before dragging its joints.")
        self._drag = (self.active, joint)

    def drag_to(self, x: float, y: float, ik: bool = False) -> bool:
        if self._drag is None:
            return False
        index, joint = self._drag
        part = self.parts[index]
        part.pose = chain.drag(part.pose, joint, (x, y), "ik" if ik else self.drag_mode)
        return True

    def end_drag(self) -> None:
        self._drag = None

    @property
    def dragging(self) -> bool:
        return self._drag is not None

    # ------------------------------------------------------------------ the worker's view
    def posed(self, with_names: bool = False) -> list:
        """The rigged parts bottom first, as the worker's ``preview`` / ``apply`` want them."""
        out = []
        for p in reversed(self.parts):
            if p.ready:
                item = {"part": p.key, "joints": [list(j) for j in p.pose], "mode": p.mode}
                if with_names:
                    item["name"] = p.name
                out.append(item)
        return out

    # ------------------------------------------------------------------ persistence
    def to_json(self, result=None) -> dict:
        return {"posecore_rig": RIG_VERSION, "layer_id": self.layer_id, "size": list(self.size),
                "fill": self.fill, "drag_mode": self.drag_mode, "active": self.active,
                "result": result.to_json() if result is not None else None,
                "parts": [p.to_json() for p in self.parts]}

    def load_json(self, data: dict) -> list:
        """Restore parts saved by :meth:`to_json`; returns the parts to rig again."""
        if not isinstance(data, dict) or data.get("posecore_rig") != RIG_VERSION:
            raise UserError("the saved rig is from another version of the plugin")
        if list(data.get("size", [])) != list(self.size):
            raise UserError("the saved rig was made for an image of another size")
        raws = list(data.get("parts", []))
        self.parts = [Part.from_json(raw) for raw in raws]
        self._serial = len(self.parts)
        self.fill = str(data.get("fill") or "")
        self.drag_mode = data.get("drag_mode") if data.get("drag_mode") in chain.DRAG_MODES else "fk"
        self.active = min(max(int(data.get("active", 0)), 0), len(self.parts) - 1)
        return [p for p, raw in zip(self.parts, raws) if raw.get("rigged") and len(p.bones) >= 2]
