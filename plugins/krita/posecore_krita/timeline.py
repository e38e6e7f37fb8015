"""Krita's timeline: pose keys at the current frame, and the rendered animation as an animated
paint layer.

Keys are the rigged parts' poses at a frame of Krita's timeline (``Document.currentTime()``, at
the document's frame rate), kept with the rig.  Rendering asks the worker's ``animate`` request
(posecore's own FK interpolation, easing and one fill for all frames) for every frame's pixels
over the window the animation touches; each frame is the source layer with that window written
in, saved as a PNG by Qt into a temporary folder, and imported by Krita's own frame import
(``Document.importAnimation``) as one animated paint layer.  The folder is removed at once.
"""
from __future__ import annotations

import os
import shutil
import tempfile

from .errors import UserError
from .qt import FORMAT_ARGB32, FORMAT_RGBA64, QImage, QPainter, SOURCE_MODE

ANIMATED_SUFFIX = " (animated)"


def frame_time(doc) -> tuple[int, float]:
    """The current frame of the timeline and its time in seconds."""
    fps = doc.framesPerSecond() or 24
    frame = int(doc.currentTime())
    return frame, frame / float(fps)


def set_key(parts, t: float) -> int:
    """A key at ``t`` for every rigged part (replacing one at the same time); how many parts."""
    n = 0
    for p in parts:
        if not p.ready:
            continue
        keys = [k for k in p.keys if abs(k["t"] - t) > 1e-9]
        keys.append({"t": t, "joints": [list(j) for j in p.pose], "mode": p.mode})
        p.keys = sorted(keys, key=lambda k: k["t"])
        n += 1
    return n


def requests(parts) -> list:
    """The worker's ``animate`` parts: every rigged part with keys, bottom first."""
    out = [{"part": p.key, "name": p.name, "keys": p.keys} for p in reversed(parts) if p.ready and p.keys]
    if not out or max(len(p["keys"]) for p in out) < 2:
        raise UserError("Set at least two keys: pose the parts, press 'Set key', move the time "
                        "slider, pose again and press 'Set key' again.")
    return out


def check_format(fmt: dict) -> None:
    if fmt["dtype"] not in ("uint8", "uint16"):
        raise UserError("Rendering an animation needs an 8 or 16-bit layer (Image > Convert Image Color Space).")


def _image(data: bytes, w: int, h: int, fmt: dict) -> QImage:
    check_format(fmt)
    if fmt["dtype"] == "uint8":
        return QImage(data, w, h, 4 * w, FORMAT_ARGB32).copy()
    return QImage(data, w, h, 8 * w, FORMAT_RGBA64).rgbSwapped()


def add_animation(doc, source, fmt: dict, reply: dict):
    """The frames of the worker's ``animate`` reply as one animated layer above ``source``.

    Returns ``(node, frame count)``; the source is hidden.  No file is left behind.
    """
    W, H = doc.width(), doc.height()
    base = _image(bytes(source.pixelData(0, 0, W, H)), W, H, fmt)
    x, y, w, h = reply["window"]
    folder = tempfile.mkdtemp(prefix="posecore-krita-frames-")
    try:
        files = []
        for i, frame in enumerate(reply["frames"]):
            img = base.copy()
            p = QPainter(img)
            p.setCompositionMode(SOURCE_MODE)
            p.drawImage(x, y, _image(frame["pixels"], w, h, fmt))
            p.end()
            path = os.path.join(folder, f"frame_{i:04d}.png")
            if not img.save(path, "PNG"):
                raise UserError(f"could not write the frame {path}")
            files.append(path)
        before = {n.uniqueId().toString() for n in doc.topLevelNodes()}
        doc.setActiveNode(source)
        if not doc.importAnimation(files, 0, 1):
            raise UserError("Krita refused to import the frames.")
        doc.waitForDone()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    made = [n for n in doc.topLevelNodes() if n.uniqueId().toString() not in before]
    if not made:
        raise UserError("Krita imported the frames but no new layer appeared.")
    node = made[-1]
    node.setName(source.name() + ANIMATED_SUFFIX)
    source.setVisible(False)
    doc.setFullClipRangeStartTime(0)
    doc.setFullClipRangeEndTime(len(files) - 1)
    doc.refreshProjection()
    return node, len(files)
