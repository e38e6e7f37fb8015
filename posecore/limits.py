"""Resource limits, each configurable through an environment variable.

=====================  ===============================  ==================================
limit                  environment variable             default
=====================  ===============================  ==================================
pixels per image       ``POSECORE_MAX_PIXELS``          100 000 000
decompressed archive   ``POSECORE_MAX_ARCHIVE_BYTES``   2 GiB
parts per spec         ``POSECORE_MAX_PARTS``           64
joints per part        ``POSECORE_MAX_JOINTS``          64
points per lasso       ``POSECORE_MAX_LASSO_POINTS``    100 000
size of a spec file    ``POSECORE_MAX_SPEC_BYTES``      16 MiB
memory of one job      ``POSECORE_MAX_MEMORY``          half the memory available at start
=====================  ===============================  ==================================

The memory budget is checked against :func:`estimate_peak_bytes`, the one estimate
of what a job will need, made from the file's header(s) before any pixel is decoded:
every reader (OpenImageIO's spec, a PNG's IHDR, an ORA's stack.xml and layer IHDRs,
a PSD's header and layer records) calls :meth:`Limits.check_memory` first.
"""
from __future__ import annotations

import os
import stat
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from .errors import PosecoreError

_ENV = {
    "max_pixels": "POSECORE_MAX_PIXELS",
    "max_archive_bytes": "POSECORE_MAX_ARCHIVE_BYTES",
    "max_parts": "POSECORE_MAX_PARTS",
    "max_joints": "POSECORE_MAX_JOINTS",
    "max_lasso_points": "POSECORE_MAX_LASSO_POINTS",
    "max_spec_bytes": "POSECORE_MAX_SPEC_BYTES",
    "max_memory": "POSECORE_MAX_MEMORY",
}

# ---- the estimate's constants, in one place (fitted to the measured peak RSS of CLI poses of
# 0.9-35 MP canvases beyond that of posing a tiny image; tests/test_memory_estimate.py checks them)
#: a flat image is kept as the file stores it: its decoded samples, the written copy and the
#: encoder's buffer, this many times the stored bytes (measured ~1.65x for 8-bit RGBA PNG)
STORED_COPIES = 2.0
#: the pose pipeline's peak per pixel of its work window (selection, cage weights, warp maps,
#: fill and compositing buffers on the window :func:`work_box` bounds; measured 180-190 B/px)
WINDOW_BYTES_PER_PIXEL = 220
#: a decoded layer of a layered file (ORA, PSD) held as working pixels: float32 RGBA
WORKING_BYTES_PER_LAYER_PIXEL = 16
#: the bytes of one stored sample, for the decoder's buffer (one layer at a time)
STORED_BYTES_PER_SAMPLE = {"uint8": 1, "uint16": 2, "half": 2, "float": 4}
#: context the estimate adds around the parts (the compose window's fill margin, rounded up)
WORK_MARGIN = 80
#: the default budget: this share of the memory available when posecore starts
DEFAULT_MEMORY_SHARE = 0.5
MB = 1024 * 1024


def available_memory() -> int:
    """Bytes of memory available now (``MemAvailable``), within an address-space limit."""
    avail = None
    try:
        with open("/proc/meminfo", encoding="ascii") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError):
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            avail = 8 * 1024**3
    try:
        import resource
        soft = resource.getrlimit(resource.RLIMIT_AS)[0]
        if soft != resource.RLIM_INFINITY:
            avail = min(avail, soft)
    except (ImportError, OSError, ValueError):
        pass
    return avail


def default_max_memory() -> int:
    return max(int(available_memory() * DEFAULT_MEMORY_SHARE), 64 * MB)


def estimate_peak_bytes(width: int, height: int, layers=(), parts: int = 1, *,
                        work: tuple[int, int, int, int] | None = None, flat: bool = False) -> int:
    """The peak memory a pose of ``parts`` parts on a ``width`` x ``height`` canvas needs, beyond
    what posecore needs to run at all (the interpreter and its libraries, ~250 MB, not counted).

    ``layers`` are ``(width, height, channels, dtype)`` of every layer the file will
    decode (a flat image: one, the canvas itself).  ``work`` ``(x0, y0, x1, y1)`` bounds what
    posing reads and writes (:func:`work_box`; None: the whole canvas).  The sum of the decoded
    layers (a ``flat`` image kept in its own dtype, :data:`STORED_COPIES` times; the layers of a
    layered file as working pixels plus the decoder's biggest buffer) and the pipeline's peak on
    its work window.  The parts cost what their window costs (``parts``: for the message).
    """
    canvas = int(width) * int(height)
    stored = [int(w) * int(h) * int(c) * STORED_BYTES_PER_SAMPLE.get(d, 4) for w, h, c, d in layers]
    if flat:
        decoded = int(sum(stored) * STORED_COPIES)
    else:
        decoded = sum(int(w) * int(h) for w, h, _, _ in layers) * WORKING_BYTES_PER_LAYER_PIXEL \
            + max(stored, default=0)
    window = canvas
    if work is not None:
        x0, y0, x1, y1 = work
        window = max(min(x1, width) - max(x0, 0), 0) * max(min(y1, height) - max(y0, 0), 0)
    return decoded + window * WINDOW_BYTES_PER_PIXEL


def work_box(spec) -> tuple[int, int, int, int] | None:
    """``(x0, y0, x1, y1)`` bounding what posing ``spec`` can read or write, from the spec alone
    (a :class:`~posecore.Spec`, or the spec file's JSON before it is validated, so that the
    budget can be checked before any library or pixel is loaded); None when it cannot be told (a
    part selected by a mask, the layer's alpha or a wand: anywhere on the canvas; a malformed spec).

    A part's rest box is its lassos' box; it lies within ``r`` px of its rest chain (``r``: the
    lasso point farthest from it), so posed it lies within ``r`` of the posed joints (and cage).
    The union of all, grown by :data:`WORK_MARGIN`."""
    from .geometry import distance_to_segments
    boxes = []
    try:
        for adds, bones, posed in _parts(spec):
            if not adds or any(source != "polygon" for source, _ in adds):
                return None
            pts = np.concatenate([np.asarray(p, np.float64).reshape(-1, 2) for _, p in adds])
            if len(bones) > 1:
                reach = float(distance_to_segments(pts, bones[:-1], bones[1:])[0].max())
            else:
                reach = float(np.hypot(*(pts - bones[0]).T).max())
            boxes.append((*pts.min(axis=0), *pts.max(axis=0)))
            boxes.append((*(posed.min(axis=0) - reach), *(posed.max(axis=0) + reach)))
    except (TypeError, ValueError, KeyError, IndexError, AttributeError, OverflowError):
        return None
    b = np.asarray(boxes, np.float64)
    if not len(b) or not np.isfinite(b).all():
        return None
    return (int(np.floor(b[:, 0].min())) - WORK_MARGIN, int(np.floor(b[:, 1].min())) - WORK_MARGIN,
            int(np.ceil(b[:, 2].max())) + WORK_MARGIN, int(np.ceil(b[:, 3].max())) + WORK_MARGIN)


def _parts(spec):
    """Per part of a spec (validated, or its raw JSON): ``(adds, bones, posed)``, ``adds`` the
    ``(source, params)`` of its ``add`` steps, ``posed`` the pose's joints and cage points."""
    raw = isinstance(spec, dict)
    for part in (spec["parts"] if raw else spec.parts):
        if raw:
            adds = [next((k, v) for k, v in step.items() if k != "op")
                    for step in part["selection"] if step.get("op", "add") == "add"]
            bones, pose, cage = part["bones"], part.get("pose", part["bones"]), part.get("cage")
        else:
            adds = [(step.source, step.params) for step in part.selection if step.op == "add"]
            bones, pose, cage = part.bones, part.pose, part.cage
        posed = np.asarray(pose, np.float64).reshape(-1, 2)
        if cage is not None:
            posed = np.concatenate([posed, np.asarray(cage, np.float64).reshape(-1, 2)])
        yield adds, np.asarray(bones, np.float64).reshape(-1, 2), posed


@dataclass(frozen=True)
class Limits:
    max_pixels: int = 100_000_000
    max_archive_bytes: int = 2 * 1024**3
    max_parts: int = 64
    max_joints: int = 64
    max_lasso_points: int = 100_000
    max_spec_bytes: int = 16 * MB
    max_memory: int = field(default_factory=default_max_memory)
    #: how many parts the job poses (set from the spec by the caller; no variable)
    parts: int = 1
    #: what posing can touch (:func:`work_box`, set from the spec by the caller; None: the canvas)
    work: tuple[int, int, int, int] | None = None

    @classmethod
    def from_env(cls, environ=None) -> "Limits":
        environ = os.environ if environ is None else environ
        values = {}
        for name, var in _ENV.items():
            raw = environ.get(var)
            if raw is None or raw == "":
                continue
            try:
                value = int(raw)
            except ValueError:
                raise PosecoreError(f"{var} must be a whole number, got {raw!r}") from None
            if value <= 0:
                raise PosecoreError(f"{var} must be positive, got {value}")
            values[name] = value
        return replace(cls(), **values)

    def for_parts(self, parts: int) -> "Limits":
        return replace(self, parts=max(int(parts), 1))

    def for_spec(self, spec) -> "Limits":
        """The limits for posing ``spec`` (a Spec, its raw JSON, or None: unknown): its parts
        and its :func:`work_box`."""
        try:
            parts = len(spec["parts"] if isinstance(spec, dict) else spec.parts)
        except (TypeError, KeyError, AttributeError):
            return self
        return replace(self, parts=max(parts, 1), work=work_box(spec))

    def check_pixels(self, width: int, height: int, what: str = "image") -> None:
        if width <= 0 or height <= 0:
            raise PosecoreError(f"{what} has zero size ({width}x{height})")
        if width * height > self.max_pixels:
            raise PosecoreError(
                f"{what} is {width}x{height} = {width * height} pixels, over the pixel cap of "
                f"{self.max_pixels} (set POSECORE_MAX_PIXELS to raise it)")

    def check_memory(self, width: int, height: int, layers=(), what: str = "image",
                     flat: bool = False) -> None:
        """Refuse a job whose :func:`estimate_peak_bytes` is over ``max_memory`` (``flat``: a
        flat image, kept in its stored dtype)."""
        need = estimate_peak_bytes(width, height, layers, self.parts, work=self.work, flat=flat)
        if need > self.max_memory:
            parts = f", {self.parts} parts" if self.parts > 1 else ""
            raise PosecoreError(
                f"{what} would need about {-(-need // MB)} MB to pose ({width}x{height} canvas, "
                f"{len(layers)} layer{'s' if len(layers) != 1 else ''}{parts}), over the memory budget "
                f"of {self.max_memory // MB} MB (set POSECORE_MAX_MEMORY, in bytes, to raise it)")


def check_regular_file(path: Path, what: str) -> None:
    """Refuse what is not a regular file (a FIFO, a device, a socket) before opening it:
    reading one could block forever or never end."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return  # the reader's own "not found" / "cannot read" message
    if not stat.S_ISREG(mode):
        kind = "a named pipe (FIFO)" if stat.S_ISFIFO(mode) else \
            "a folder" if stat.S_ISDIR(mode) else "a device or socket"
        raise PosecoreError(f"{what} {path} is {kind}, not a regular file")
