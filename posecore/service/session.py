"""The worker's state - layer windows, rigged parts, shared memory - and what each request does.

Everything geometric is posecore's public pipeline (:func:`~posecore.pipeline.build_rig`,
:func:`~posecore.pipeline.pose_part`, :func:`~posecore.pipeline.apply_spec`) run on windows:
a rig is built on the window around its selection, a preview composes only the rectangle the
pose changed, and Apply runs on a document made of the window the parts, their poses and the
fill's context need - so the cost follows the parts, not the canvas.
"""
from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass, field
from multiprocessing import shared_memory

import numpy as np

from .. import plugins
from ..data import Selection
from ..document import Document
from ..errors import PosecoreError, PosecoreWarning
from ..limits import Limits
from ..pipeline import apply_spec, build_rig, is_folded, pose_part
from ..spec import DEFAULT_MODE, KEY_MODES
from .animation import op_animate
from .client import PROTOCOL
from .drafts import Reductions, align, reduce
from .frames import compose
from .specs import choices, ready_spec
from .windows import (DTYPES, check_format, clip, contains, coverage_box, crop, decode, encode, grow,
                      pixel_format, place, placed_seam, points_box, shifted, union)

#: fill context around the vacated area, at least (the exemplar filler's own margin)
FILL_MARGIN = 64
#: extra pixels asked for when a window must grow, so that small drags do not ask again
SLACK = 64
#: a part larger than this (pixels of its box) is previewed at half resolution while dragging
DRAFT_PIXELS = 250_000


class Blocks:
    """The shared memory blocks the worker owns: one the client uploads into, one for replies."""

    def __init__(self):
        self.upload: shared_memory.SharedMemory | None = None
        self.reply: shared_memory.SharedMemory | None = None

    @staticmethod
    def _new(old, size):
        if old is not None:
            old.close()
            old.unlink()
        return shared_memory.SharedMemory(create=True, size=max(int(size), 1))

    def new_upload(self, size: int) -> shared_memory.SharedMemory:
        self.upload = self._new(self.upload, size)
        return self.upload

    def read(self, ref: dict, nbytes: int) -> memoryview:
        if self.upload is None or ref.get("buffer") != self.upload.name:
            raise PosecoreError(f"unknown shared memory block {ref.get('buffer')!r}")
        offset = int(ref.get("offset", 0))
        if offset < 0 or offset + nbytes > self.upload.size:
            raise PosecoreError("the pixels do not fit the shared memory block")
        return self.upload.buf[offset:offset + nbytes]

    def write(self, arrays) -> list[dict]:
        """Put ``arrays`` one after another into the reply block; their references."""
        sizes = [a.nbytes for a in arrays]
        if self.reply is None or self.reply.size < sum(sizes):
            self.reply = self._new(self.reply, max(sum(sizes), 1 << 20))
        refs, offset = [], 0
        for a, n in zip(arrays, sizes):
            self.reply.buf[offset:offset + n] = np.ascontiguousarray(a).reshape(-1).view(np.uint8)
            refs.append({"buffer": self.reply.name, "offset": offset, "nbytes": n})
            offset += n
        return refs

    def close(self) -> None:
        for block in (self.upload, self.reply):
            if block is not None:
                block.close()
                block.unlink()
        self.upload = self.reply = None


@dataclass
class LayerWindow:
    size: tuple  # (W, H) of the whole layer
    fmt: dict
    rect: tuple  # the window (x, y, w, h)
    pixels: np.ndarray  # working pixels of the window
    revision: int
    remaining: tuple = (None, None)  # (key, window pixels with the parts taken off)
    shown: dict = field(default_factory=dict)  # part key -> (pose, posed box) of the last preview
    shown_rest: tuple | None = None
    shown_key: object = None
    view: int = 0  # changes when the application shows the layer afresh
    reduced: dict = field(default_factory=dict)  # k -> (remaining key, pixels, stored, origin) at 1/k


@dataclass
class Part:
    layer: str
    name: str
    rig: object  # a Rig in layer coordinates; its selection is cropped to ``box``
    box: tuple  # the rig's selection box: what taking the part off changes
    options: dict = field(default_factory=dict)
    bones: np.ndarray | None = None  # rest joints, layer coordinates
    ready: tuple | None = None  # (rect, coverage) as the application selected it
    need: tuple | None = None  # the window rigging it looks at


def _rect(value, where) -> tuple:
    try:
        x, y, w, h = (int(v) for v in value)
    except (TypeError, ValueError):
        raise PosecoreError(f"{where}: expected [x, y, w, h], got {value!r}") from None
    if w <= 0 or h <= 0:
        raise PosecoreError(f"{where}: empty rectangle {w}x{h}")
    return (x, y, w, h)


def _points(value, where) -> np.ndarray:
    pts = np.asarray(value, np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.isfinite(pts).all():
        raise PosecoreError(f"{where}: expected a list of finite [x, y]")
    return pts


class Session:
    def __init__(self):
        self.blocks = Blocks()
        self.layers: dict[str, LayerWindow] = {}
        self.parts: dict[str, Part] = {}
        self.limits = Limits.from_env()
        self._revision = 0
        self._reductions = Reductions()

    def close(self) -> None:
        self.blocks.close()

    def handle(self, op, request, progress) -> dict:
        method = getattr(self, f"op_{op}", None) if isinstance(op, str) else None
        if method is None:
            raise PosecoreError(f"unknown request {op!r}")
        if op in ("apply", "animate"):
            return method(request, progress)
        return method(request)

    # ------------------------------------------------------------------ basics
    def op_hello(self, request) -> dict:
        return {"protocol": PROTOCOL, **choices()}

    def op_buffer(self, request) -> dict:
        size = int(request.get("size", 0))
        if not 0 < size <= 16 * self.limits.max_pixels:
            raise PosecoreError(f"a shared memory block of {size} bytes is refused")
        block = self.blocks.new_upload(size)
        return {"buffer": block.name, "size": block.size}

    def op_layer_open(self, request) -> dict:
        """A layer's size and format, and (with ``window``) the pixels of a window of it."""
        key = str(request["layer"])
        W, H = (int(v) for v in request["size"])
        if W <= 0 or H <= 0:
            raise PosecoreError(f"layer {key!r}: empty size {W}x{H}")
        fmt = check_format(request.get("format"))
        old = self.layers.get(key)
        self._revision += 1
        if request.get("window") is None:
            rect, pixels = None, None
        else:
            rect = _rect(request["window"], "layer_open window")
            if clip(rect, (W, H)) != rect:
                raise PosecoreError(f"window {list(rect)} is not inside the {W}x{H} layer")
            if rect[2] * rect[3] > self.limits.max_pixels:
                raise PosecoreError(f"window {rect[2]}x{rect[3]} is over the cap of "
                                    f"{self.limits.max_pixels} pixels")
            nbytes = rect[2] * rect[3] * 4 * np.dtype(DTYPES[fmt["dtype"]]).itemsize
            pixels = decode(self.blocks.read(request, nbytes), rect, fmt)
        new = self.layers[key] = LayerWindow((W, H), fmt, rect, pixels, self._revision, view=self._revision)
        if old is not None and (old.size, old.fmt) == (new.size, new.fmt) and request.get("keep", True):
            # the same layer, more of it: what the application shows is unchanged
            new.shown, new.shown_rest, new.shown_key = old.shown, old.shown_rest, old.shown_key
            new.view = old.view
        return {"layer": key}

    def op_drop(self, request) -> dict:
        if request.get("part") is not None:
            self.parts.pop(str(request["part"]), None)
        if request.get("layer") is not None:
            key = str(request["layer"])
            self.layers.pop(key, None)
            for k in [k for k, p in self.parts.items() if p.layer == key]:
                del self.parts[k]
        return {}

    def _layer(self, key) -> LayerWindow:
        try:
            return self.layers[str(key)]
        except KeyError:
            raise PosecoreError(f"unknown layer {key!r} (open it first)") from None

    def _part(self, key) -> Part:
        try:
            return self.parts[str(key)]
        except KeyError:
            raise PosecoreError(f"unknown part {key!r} (rig it first)") from None

    # ------------------------------------------------------------------ rig
    def op_rig(self, request) -> dict:
        key, lay = str(request["part"]), self._layer(request["layer"])
        name = str(request.get("name") or key)
        sel = request["selection"]
        srect = _rect(sel["rect"], f"{name}: selection rect")
        raw = self.blocks.read(sel, srect[2] * srect[3])
        cov = np.frombuffer(raw, np.uint8).reshape(srect[3], srect[2]).astype(np.float32) / 255.0
        cov[cov < 1.0 / 1024] = 0.0
        box = coverage_box(cov)
        if box is None:
            raise PosecoreError(f"{name}: the selection is empty: select the body part first")
        cov = np.ascontiguousarray(cov[box[1]:box[1] + box[3], box[0]:box[0] + box[2]])
        srect = (srect[0] + box[0], srect[1] + box[1], box[2], box[3])
        # what the selection's fringe and severed-piece capture look at (posecore.selection)
        limit = max(int(0.05 * int((cov >= 0.5).sum())), 1)
        need = clip(grow(srect, 4 * int(math.sqrt(limit)) + 12), lay.size)
        if need is None:
            raise PosecoreError(f"{name}: the selection lies outside the {lay.size[0]}x{lay.size[1]} layer")
        if not contains(lay.rect, need):
            return {"need": list(need)}
        part = Part(str(request["layer"]), name, None, None, dict(request.get("options") or {}),
                    _points(request["bones"], f"{name}: bones"), (srect, cov), need)
        part.rig, part.box = self._build(lay.pixels, lay.rect, part)
        self.parts[key] = part
        return {"part": key, "cage": part.rig.cage.vertices.tolist(), "box": list(part.box)}

    def _build(self, pixels, win, part: Part):
        """``part``'s rig built on ``pixels`` (the window ``win``), in layer coordinates."""
        origin = np.array(win[:2], np.float64)
        bones = part.bones - origin
        spec = _named(lambda: ready_spec([{"name": part.name, "bones": bones, "pose": bones}],
                                         options=part.options), [part.name])
        ready = Selection(place(part.ready[1], part.ready[0][:2], win))
        rig = build_rig(pixels, spec.parts[0], spec, selection=ready, where=part.name)
        own = coverage_box(rig.selection.coverage)
        if rig.seam is not None:  # the box holds the root seam too (the cut art the filler must not read)
            own = union(own, coverage_box(rig.seam.astype(np.float32)))
        covered = np.ascontiguousarray(rig.selection.coverage[own[1]:own[1] + own[3], own[0]:own[0] + own[2]])
        seam = None if rig.seam is None else np.ascontiguousarray(rig.seam[own[1]:own[1] + own[3], own[0]:own[0] + own[2]])
        return shifted(rig, win[0], win[1], Selection(covered), seam), (own[0] + win[0], own[1] + win[1], own[2], own[3])

    def _resolve(self, lay: LayerWindow, parts) -> tuple:
        """The rigs as Apply uses them and the window with the parts taken off.

        posecore takes parts off a layer one after another (``apply_spec``): a part whose
        selection meets an earlier part's is rigged again on what the earlier parts left,
        so the preview shows exactly what Apply makes.
        """
        key = (lay.revision, tuple(id(p) for p in parts), tuple(id(p.rig) for p in parts))
        if lay.remaining[0] != key:
            left = lay.pixels.copy()
            taken = np.zeros(left.shape[:2], bool)
            rigs = []
            for p in parts:
                rig, box = p.rig, p.box
                if (taken & (place(p.rig.selection.coverage, box[:2], lay.rect) > 0)).any():
                    rig, box = self._build(left, lay.rect, p)
                cov = place(rig.selection.coverage, box[:2], lay.rect)
                left *= (1.0 - cov)[..., None]
                taken |= cov > 0
                rigs.append((rig, box))
            lay.remaining = (key, (rigs, left, encode(left, lay.fmt)))
        return lay.remaining[1]

    # ------------------------------------------------------------------ pose
    def _posed(self, part: Part, item) -> tuple:
        joints = _points(item.get("joints"), f"{part.name}: joints")
        if len(joints) != len(part.bones):
            raise PosecoreError(f"{part.name}: {len(joints)} joints given, the rig has {len(part.bones)}")
        mode = item.get("mode") or DEFAULT_MODE
        if mode not in KEY_MODES:  # the modes that move joints (mode 'cage' is for spec files)
            raise PosecoreError(f"{part.name}: unknown mode {mode!r} (known: {', '.join(KEY_MODES)})")
        return joints, mode

    def op_pose(self, request) -> dict:
        part = self._part(request["part"])
        joints, mode = self._posed(part, request)
        cage = part.rig.pose_cage(joints, mode)
        points = part.rig.weights.deform(cage)
        return {"cage": cage.tolist(), "box": list(points_box(points)),
                "folded": is_folded(part.rig.weights.points, points, part.rig.weights.triangles)}

    def _parts_of(self, lay_key, items) -> list:
        parts = [self._part(i["part"]) for i in items]
        for p in parts:
            if p.layer != str(lay_key):
                raise PosecoreError(f"{p.name} was rigged on another layer")
        return parts

    def op_preview(self, request) -> dict:
        lay = self._layer(request["layer"])
        items = list(request.get("parts") or [])
        parts = self._parts_of(request["layer"], items)
        posed = [self._posed(p, i) for p, i in zip(parts, items)]
        work = union(*(p.need for p in parts), *(p.box for p in parts))
        if not contains(lay.rect, work):
            return {"need": list(clip(grow(work, SLACK), lay.size))}
        rigs, remaining, remaining_stored = self._resolve(lay, parts)
        draft, split = bool(request.get("draft")), bool(request.get("split"))
        step = _step(request.get("step")) if draft and not split else None
        frames = [self._frame(rig, joints, mode, lay.size, draft, p.options, step)
                  for (rig, _), (joints, mode), p in zip(rigs, posed, parts)]
        k = max((f[5] for f in frames), default=1) if step else 1
        boxes = [clip((f[3], f[4], f[2].shape[1] * f[5], f[2].shape[0] * f[5]), lay.size) for f in frames]
        rest = union(*(box for _, box in rigs))
        key = (lay.view, tuple((i["part"], id(p.rig)) for i, p in zip(items, parts)))
        again = key != lay.shown_key or request.get("full")
        shown = {str(i["part"]): (json.dumps([i["joints"], i.get("mode"), f[5]]), box)
                 for i, box, f in zip(items, boxes, frames)}
        moved = [box for k, (pose, box) in shown.items() if again or lay.shown.get(k, (None,))[0] != pose]
        before = [box for k, (pose, box) in lay.shown.items() if again or shown.get(k, (None,))[0] != pose]
        base = clip(union(rest, lay.shown_rest), lay.size) if again else None
        changed = clip(union(*moved, *before, None if split else base), lay.size)
        if not contains(lay.rect, union(changed, base, rest)):
            return {"need": list(clip(grow(union(changed, base, rest, work), SLACK), lay.size))}
        reduced = align(changed, k) if changed is not None and k > 1 else None
        reply = {"cages": [f[0].tolist() for f in frames], "folded": [f[1] for f in frames],
                 "draft": any(f[5] > 1 for f in frames), "nbytes": 0,
                 "rect": list(reduced[0] if reduced else changed) if changed else None,
                 "base_rect": list(base) if split and base else None}
        if step:
            reply["step"] = k
        lay.shown, lay.shown_rest, lay.shown_key = shown, rest, key
        patches = [f[2:] for f in frames if f[2].size]
        arrays = []
        if reduced is not None:  # the whole frame at 1/k (what a zoomed-out view shows)
            below, stored, origin = self._remaining_at(lay, k, remaining)
            arrays.append(compose(reduced[1], below, stored, origin,
                                  [(p, x // k, y // k, 1) for p, x, y, _ in patches], lay.fmt))
        elif changed is not None:
            if split:  # the posed parts alone, over nothing
                arrays.append(compose(changed, None, None, changed, patches, lay.fmt))
            else:
                arrays.append(compose(changed, remaining, remaining_stored, lay.rect, patches, lay.fmt))
        if split and base is not None:  # what the parts left of the layer
            arrays.append(np.ascontiguousarray(crop(remaining_stored, lay.rect, base)))
        refs = self.blocks.write(arrays)
        if changed is not None:
            reply.update(refs.pop(0))
        if refs:
            reply["base"] = refs[0]
        return reply

    def _frame(self, rig, joints, mode, size, draft, options, step=None) -> tuple:
        """``(posed cage, folded, patch pixels, x, y, k)`` of a part's preview frame.

        A draft (while the user drags) of a large part warps a copy of the part at 1/k (k = 2)
        with the same mesh, a quarter of the pixels; ``step``: the application shows the layer
        at 1/step, so the draft is warped at that resolution (at least 1/2 for a large part).
        The frame after the drag is full.
        """
        W, H = size
        warper = options.get("warper") or "mesh"
        large = rig.part.pixels.shape[0] * rig.part.pixels.shape[1] >= DRAFT_PIXELS
        k = max(step or 1, 2 if large else 1) if draft else 1
        if k == 1:
            f = pose_part(rig, joints, mode, warper=warper, canvas=(H, W))
            return f.cage, f.folded, f.patch.pixels, f.patch.x, f.patch.y, 1
        cage = rig.pose_cage(joints, mode)
        points = rig.weights.deform(cage)
        folded = is_folded(rig.weights.points, points, rig.weights.triangles)
        patch = plugins.get("warpers", warper).warp(self._reductions.part(rig, k), rig.weights.points / k,
                                                     points / k, rig.weights.triangles, rig.draw_order,
                                                     (-(-H // k), -(-W // k)))
        return cage, folded, patch.pixels, patch.x * k, patch.y * k, k

    def _remaining_at(self, lay: LayerWindow, k: int, remaining) -> tuple:
        """What the parts left of the window at 1/k: working pixels, stored pixels, origin."""
        cached = lay.reduced.get(k)
        if cached is None or cached[0] != lay.remaining[0]:
            px, origin = reduce(remaining, lay.rect[:2], k)
            cached = lay.reduced[k] = (lay.remaining[0], px, encode(px, lay.fmt), origin)
        return cached[1:]

    def op_animate(self, request, progress) -> dict:
        return op_animate(self, request, progress)

    # ------------------------------------------------------------------ apply
    def op_apply(self, request, progress) -> dict:
        lay = self._layer(request["layer"])
        items = list(request.get("parts") or [])
        if not items:
            raise PosecoreError("no part to pose: rig a part first")
        parts = self._parts_of(request["layer"], items)
        posed = [self._posed(p, i) for p, i in zip(parts, items)]
        names = [str(i.get("name") or p.name) for i, p in zip(items, parts)]
        boxes = [points_box(p.rig.weights.deform(p.rig.pose_cage(j, m))) for p, (j, m) in zip(parts, posed)]
        rest = union(*(p.box for p in parts))
        margin = max(FILL_MARGIN, rest[2], rest[3])
        window = clip(union(rest, *boxes, grow(rest, margin), *(p.need for p in parts)), lay.size)
        if not contains(lay.rect, window):
            return {"need": list(window)}
        rigs = self._resolve(lay, parts)[0]
        origin = np.array(window[:2], np.float64)
        name = str(request.get("name") or "layer")
        document = Document.single(np.ascontiguousarray(crop(lay.pixels, lay.rect, window)),
                                   pixel_format(lay.fmt), name=name)
        spec = _named(lambda: ready_spec(
            [{"name": n, "bones": p.bones - origin, "pose": j - origin, "mode": m}
             for n, p, (j, m) in zip(names, parts, posed)],
            fill=request.get("fill") or None, options=parts[0].options), names)
        selections = [Selection(place(r.selection.coverage, box[:2], window)) for r, box in rigs]
        moved = [shifted(r, -window[0], -window[1], sel, placed_seam(r, box, window))
                 for (r, box), sel in zip(rigs, selections)]
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", PosecoreWarning)
            result = _named(lambda: apply_spec(document, spec, rigs=moved, progress=progress,
                                               selections=selections), names)
        found = list(result.warnings) + [str(w.message) for w in caught
                                         if issubclass(w.category, PosecoreWarning)]
        layers, arrays = [], []
        for out in reversed(result.parts):  # topmost first
            h, w = out.pixels.shape[:2]
            layers.append({"role": "part", "name": out.name, "rect": [out.x + window[0], out.y + window[1], w, h]})
            arrays.append(encode(out.pixels, lay.fmt))
        filled = result.filled[0]
        layers.append({"role": "filled", "name": filled.name, "rect": list(window)})
        arrays.append(encode(filled.pixels, lay.fmt))
        for entry, ref in zip(layers, self.blocks.write(arrays)):
            entry.update(ref)
        return {"layers": layers, "window": list(window), "warnings": _named_all(found, names)}


def _intersect(a, b):
    if a is None or b is None:
        return None
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    return (x0, y0, x1 - x0, y1 - y0) if x1 > x0 and y1 > y0 else None


def _named_all(messages, names) -> list[str]:
    out = []
    for msg in messages:
        for i, n in enumerate(names):
            msg = msg.replace(f"spec parts[{i}] ({n})", n).replace(f"spec parts[{i}]", n)
        out.append(msg)
    return out


def _named(fn, names):
    """Run ``fn``; errors about ``spec parts[i]`` name the part instead (what the user sees)."""
    try:
        return fn()
    except PosecoreError as exc:
        raise PosecoreError(_named_all([str(exc)], names)[0]) from None


def _step(value):
    """A preview request's ``step``: the application's view shows 1/step of the layer's pixels."""
    try:
        step = int(value) if value is not None else None
    except (TypeError, ValueError):
        raise PosecoreError(f"preview step: expected a whole number, got {value!r}") from None
    if step is not None and not 1 <= step <= 64:
        raise PosecoreError(f"preview step {step} is not between 1 and 64")
    return step
