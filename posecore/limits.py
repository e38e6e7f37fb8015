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

# ---- the estimate's constants, in one place (bytes per pixel; measured, see below)
#: the pose pipeline's peak per canvas pixel for one part (selection, cage weights,
#: warp maps, fill and compositing buffers; measured ~195 B/px on a 1-part pose)
PIPELINE_BYTES_PER_CANVAS_PIXEL = 195
#: what each further part adds per canvas pixel (its coverage, cut-out and posed copy)
EXTRA_PART_BYTES_PER_CANVAS_PIXEL = 40
#: a decoded layer held as working pixels: float32 RGBA, premultiplied
WORKING_BYTES_PER_LAYER_PIXEL = 16
#: the bytes of one stored sample, for the decoder's buffer (one layer at a time)
STORED_BYTES_PER_SAMPLE = {"uint8": 1, "uint16": 2, "half": 2, "float": 4}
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


def estimate_peak_bytes(width: int, height: int, layers=(), parts: int = 1) -> int:
    """The peak memory a pose of ``parts`` parts on a ``width`` x ``height`` canvas needs.

    ``layers`` are ``(width, height, channels, dtype)`` of every layer the file will
    decode (a flat image: one, the canvas itself).  The sum of the decoded layers, the
    decoder's biggest buffer of stored samples, and the pipeline's per-canvas-pixel peak.
    """
    canvas = int(width) * int(height)
    decoded = sum(int(w) * int(h) for w, h, _, _ in layers) * WORKING_BYTES_PER_LAYER_PIXEL
    buffer = max((int(w) * int(h) * int(c) * STORED_BYTES_PER_SAMPLE.get(d, 4)
                  for w, h, c, d in layers), default=0)
    pipeline = canvas * (PIPELINE_BYTES_PER_CANVAS_PIXEL
                         + max(int(parts) - 1, 0) * EXTRA_PART_BYTES_PER_CANVAS_PIXEL)
    return decoded + buffer + pipeline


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

    def check_pixels(self, width: int, height: int, what: str = "image") -> None:
        if width <= 0 or height <= 0:
            raise PosecoreError(f"{what} has zero size ({width}x{height})")
        if width * height > self.max_pixels:
            raise PosecoreError(
                f"{what} is {width}x{height} = {width * height} pixels, over the pixel cap of "
                f"{self.max_pixels} (set POSECORE_MAX_PIXELS to raise it)")

    def check_memory(self, width: int, height: int, layers=(), what: str = "image") -> None:
        """Refuse a job whose :func:`estimate_peak_bytes` is over ``max_memory``."""
        need = estimate_peak_bytes(width, height, layers, self.parts)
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
