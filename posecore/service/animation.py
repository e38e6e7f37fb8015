"""The worker's ``animate`` request: keyframes of rigged parts -> the frames of one window.

An application sets keys on parts it rigged (:meth:`Session.op_rig`); this renders the
animation with posecore's own :mod:`posecore.animate` (FK interpolation, easing, the vacated
area of every frame filled once) on the window of the layer the animation touches, and
answers with every frame's pixels over that window, in the application's format, one after
another in the reply block.  The rest of the layer is the same in every frame: the
application copies its layer and writes the window (GIMP: one layer per frame).
"""
from __future__ import annotations

import warnings

import numpy as np

from ..animate import FILLS, duration_of, fold_messages, frame_times, pose_at, prepare
from ..data import Selection
from ..document import Document
from ..errors import PosecoreError, PosecoreWarning
from .specs import ready_spec
from .windows import (DTYPES, clip, contains, crop, encode, grow, pixel_format, place, placed_seam, points_box,
                      shifted, union)

#: the most bytes of frames one reply may carry
MAX_REPLY_BYTES = 2 << 30


def _keys(part, item) -> list[dict]:
    from .session import _points
    raw = item.get("keys")
    if not isinstance(raw, list) or not raw:
        raise PosecoreError(f"{part.name}: an animation needs keys: [{{\"t\": seconds, \"joints\": ...}}, ...]")
    keys = []
    for i, k in enumerate(raw):
        if not isinstance(k, dict):
            raise PosecoreError(f"{part.name}: key {i} must be an object")
        keys.append({"t": k.get("t"), "pose": _points(k.get("joints"), f"{part.name}: key {i} joints"), "mode": k.get("mode") or "natural",
                     "ease": k.get("ease") or "linear"})
    return keys


def op_animate(session, request, progress) -> dict:
    """Frames of the keyed ``parts`` of ``layer`` at ``fps``; see the module's docstring.

    Request: ``layer``, ``parts`` (``[{"part", "name"?, "keys": [{"t", "joints", "mode"?,
    "ease"?}]}]``), ``fps``, ``loop`` (default true), ``fill`` (the hole-filler), ``name``.
    Reply: ``window`` (x, y, w, h of the layer), ``frames`` (``[{"t", "duration_ms",
    "buffer", "offset", "nbytes"}]``), ``warnings``; or ``need`` (a larger window first).
    """
    from .session import FILL_MARGIN, _named, _named_all
    lay = session._layer(request["layer"])
    items = list(request.get("parts") or [])
    if not items:
        raise PosecoreError("no part to animate: rig a part first")
    parts = session._parts_of(request["layer"], items)
    names = [str(i.get("name") or p.name) for i, p in zip(items, parts)]
    fps = request.get("fps", 12)
    loop = bool(request.get("loop", True))
    if request.get("frames_fill", "union") not in FILLS:
        raise PosecoreError(f"frames_fill must be one of {', '.join(FILLS)}")
    # the spec in layer coordinates first: it validates the keys and gives every frame's pose
    raw = [{"name": n, "bones": p.bones, "pose": p.bones, "keys": _keys(p, i)}
           for n, p, i in zip(names, parts, items)]
    spec = _named(lambda: ready_spec(raw, fill=request.get("fill") or None, options=parts[0].options), names)
    times = _named(lambda: frame_times(duration_of(spec), fps, loop), names)
    boxes = []
    for p, part_spec in zip(parts, spec.parts):
        for t in times:
            joints, mode = pose_at(part_spec, t)
            boxes.append(points_box(p.rig.weights.deform(p.rig.pose_cage(joints, mode))))
    rest = union(*(p.box for p in parts))
    margin = max(FILL_MARGIN, rest[2], rest[3])
    window = clip(union(rest, *boxes, grow(rest, margin), *(p.need for p in parts)), lay.size)
    if not contains(lay.rect, window):
        return {"need": list(window)}
    itemsize = np.dtype(DTYPES[lay.fmt["dtype"]]).itemsize
    total = len(times) * window[2] * window[3] * 4 * itemsize
    if total > MAX_REPLY_BYTES:
        raise PosecoreError(f"the animation's {len(times)} frames of {window[2]}x{window[3]} pixels need "
                            f"{total >> 20} MB: fewer frames (a lower fps or a shorter animation) or a smaller part")
    rigs = session._resolve(lay, parts)[0]
    origin = np.array(window[:2], np.float64)
    local = ready_spec([dict(r, bones=r["bones"] - origin, pose=r["pose"] - origin,
                             keys=[dict(k, pose=np.asarray(k["pose"], np.float64) - origin) for k in r["keys"]])
                        for r in raw], fill=request.get("fill") or None, options=parts[0].options)
    selections = [Selection(place(r.selection.coverage, box[:2], window)) for r, box in rigs]
    moved = [shifted(r, -window[0], -window[1], sel, placed_seam(r, box, window))
             for (r, box), sel in zip(rigs, selections)]
    document = Document.single(np.ascontiguousarray(crop(lay.pixels, lay.rect, window)),
                               pixel_format(lay.fmt), name=str(request.get("name") or "layer"))
    report = progress or (lambda f, m: None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", PosecoreWarning)
        anim = prepare(document, local, fps, loop=loop, fill=request.get("frames_fill", "union"),
                       rigs=moved, progress=lambda f, m: report(0.5 * f, m))
        arrays, frames, folded = [], [], []
        for frame in anim.frames():
            report(0.5 + 0.5 * frame.index / len(anim), f"frame {frame.index + 1} of {len(anim)}")
            arrays.append(encode(frame.composite, lay.fmt))
            frames.append({"t": frame.t, "duration_ms": frame.duration_ms})
            folded.append((frame.index, frame.folded))
    found = list(anim.messages) + fold_messages(local, folded)
    found += [str(w.message) for w in caught if issubclass(w.category, PosecoreWarning)]
    for entry, ref in zip(frames, session.blocks.write(arrays)):
        entry.update(ref)
    return {"window": list(window), "frames": frames, "warnings": _named_all(found, names)}
