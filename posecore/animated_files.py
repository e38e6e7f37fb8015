"""Writing animations: animated WebP, APNG and GIF, frame sequences, or one ORA layer per frame.

The kind is chosen by the output's name:

==========================  ==================================================================
``out.webp``                animated WebP (lossless, or lossy with ``quality``)
``out.png`` / ``out.apng``  APNG (viewers without APNG show the first frame)
``out.gif``                 GIF (256 colours per frame, 1-bit transparency, delays in 1/100 s)
``frame_%04d.png``          one file per frame, any flat format (``%d``, ``%04d``: the frame
                            number from 0); the source bit depth is kept
``out.ora``                 one layer per frame, bottom first, named ``frame N (42ms) (replace)``
                            (GIMP's animation convention); only the first is visible
==========================  ==================================================================

Animated WebP, APNG and GIF are 8-bit (written by Pillow: OpenImageIO writes none of
them animated).  Every file is written atomically (temporary file in the target
folder, then renamed).  Frames pass through :func:`frame_payload` (resize, convert) and
:func:`finish` (encode, write), so frames rendered anywhere (a Dask worker) give the
same bytes as a serial run.
"""
from __future__ import annotations

import contextlib
import os
import re
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from .data import PixelFormat
from .document import Document, Group, Layer
from .errors import PosecoreError, PosecoreWarning
from .formats import _fsync, _mode_for, format_for, new_temp, release_signals, write_document
from .pixels import from_working

ANIMATED = {"webp": "WEBP", "png": "PNG", "apng": "PNG", "gif": "GIF"}
PATTERN = re.compile(r"%(0?\d*)d")
RGBA8 = PixelFormat("uint8", 4, True)
#: animated single files hold every frame in memory (8-bit RGBA) while encoding
MAX_ANIMATED_BYTES = 2 * 1024**3


@dataclass(frozen=True)
class Output:
    """Where and how an animation is written; :func:`output_for` checks it before any work.

    kind : ``"animated"`` (WebP/APNG/GIF), ``"sequence"`` (one file per frame) or ``"layered"`` (ORA).
    size : ``"WxH"``, ``"W"``/``"Wx"``, ``"xH"`` or ``"N%"`` (aspect kept), or None: the input's.
    quality : WebP only: lossy quality 1-100; None is lossless.
    loop : animated files loop forever (True) or play once.
    """

    path: Path
    kind: str
    size: str | None = None
    quality: int | None = None
    loop: bool = True

    def frame_path(self, index: int) -> Path:
        """The file of frame ``index`` (sequences)."""
        return self.path.with_name(PATTERN.sub(lambda m: f"%{m.group(1)}d" % index, self.path.name, count=1))

    def files(self, count: int) -> list[Path]:
        """Every file the output consists of, for ``count`` frames."""
        return [self.frame_path(i) for i in range(count)] if self.kind == "sequence" else [self.path]


def output_for(path: str | Path, size: str | None = None, quality: int | None = None,
               loop: bool = True) -> Output:
    """Check an animation's output name and options; raise a one-line error when wrong."""
    path = Path(path)
    name = path.name
    folder = path.parent if str(path.parent) else Path(".")
    ext = path.suffix.lower().lstrip(".")
    found = PATTERN.findall(name)
    if "%" in name:
        if len(found) != 1 or name.count("%") != 1:
            raise PosecoreError(f"output {path}: a frame pattern holds one %d or %04d (the frame number), "
                                f"e.g. frame_%04d.png")
        format_for(Output(path, "sequence").frame_path(0), "write")
        kind = "sequence"
    elif ext in ANIMATED:
        kind = "animated"
    elif ext == "ora":
        format_for(path, "write")
        kind = "layered"
    else:
        format_for(path, "write")  # an unknown extension says so first
        raise PosecoreError(f"output {path}: a .{ext} file holds one picture; give a frame pattern such "
                            f"as {path.stem}_%04d.{ext}, or an animation: .webp, .png (APNG), .gif or .ora")
    if not folder.is_dir():
        raise PosecoreError(f"output folder does not exist: {folder}")
    if path.is_dir():
        raise PosecoreError(f"output {path} is a folder, not a file")
    if quality is not None and (ext != "webp" or kind != "animated"):
        raise PosecoreError(f"--quality is for animated .webp outputs only (the output is {name})")
    if quality is not None and not 1 <= quality <= 100:
        raise PosecoreError(f"--quality must be in 1..100, got {quality}")
    if size is not None:
        target_size(size, 100, 100)  # the syntax, before any work
    return Output(path, kind, size, quality, loop)


def target_size(size: str | None, width: int, height: int) -> tuple[int, int]:
    """The output size for ``size`` (see :class:`Output`) and an input of ``width x height``."""
    if size is None:
        return width, height
    text = size.strip().lower()
    m = re.fullmatch(r"(\d+(?:\.\d+)?)%", text)
    if m:
        f = float(m.group(1)) / 100.0
        w, h = round(width * f), round(height * f)
    else:
        m = re.fullmatch(r"(\d*)(?:x(\d*))?", text)
        if not m or not (m.group(1) or m.group(2)):
            raise PosecoreError(f"--size: expected WxH, W, xH or N% (e.g. 640x480, 640, x480, 50%), got {size!r}")
        w = int(m.group(1)) if m.group(1) else None
        h = int(m.group(2)) if m.group(2) else None
        w = w if w is not None else round(width * h / height)
        h = h if h is not None else round(height * w / width)
    if not (1 <= w <= 65536 and 1 <= h <= 65536):
        raise PosecoreError(f"--size {size}: gives {w}x{h} pixels (each side must be 1..65536)")
    return w, h


def resize(pixels: np.ndarray, width: int, height: int) -> np.ndarray:
    """Premultiplied pixels resampled to ``width x height`` (area-averaged when shrinking)."""
    h, w = pixels.shape[:2]
    if (w, h) == (width, height):
        return pixels
    from skimage.transform import resize as sk_resize
    shrink = width < w or height < h
    out = sk_resize(pixels, (height, width, pixels.shape[2]), order=1, anti_aliasing=shrink,
                    preserve_range=True, mode="edge")
    return np.clip(out, 0.0, 1.0).astype(np.float32)


# --------------------------------------------------------------------------- frames -> files

@dataclass(frozen=True)
class FrameDocument(Document):
    """One frame as a one-layer document: canvas-sized pixels already in [0, 1], so its
    composite is its pixels (what :meth:`Document.composite` would compute, without the copies)."""

    def composite(self) -> np.ndarray:
        return self.root.children[0].pixels


def frame_payload(output: Output, index: int, composite: np.ndarray, pixel_format: PixelFormat):
    """One frame on its way out: written now (sequences, returns None), or what :func:`finish`
    needs (8-bit straight RGBA for animated files, working pixels for ORA)."""
    h, w = composite.shape[:2]
    pixels = resize(composite, *target_size(output.size, w, h))
    if output.kind == "sequence":
        frame = FrameDocument.single(pixels, pixel_format, name=f"frame {index}")
        write_document(output.frame_path(index), frame)
        return None
    if output.kind == "animated":
        return from_working(pixels, RGBA8)
    return pixels


def finish(output: Output, payloads: Sequence, fps: float, pixel_format: PixelFormat,
           durations_ms: Sequence[int]) -> None:
    """Write the animation from every frame's :func:`frame_payload`, in order."""
    if output.kind == "sequence":
        return
    if output.kind == "layered":
        layers = []
        for i, (pixels, ms) in enumerate(zip(payloads, durations_ms)):
            layers.append(Layer(f"frame {i + 1} ({ms}ms) (replace)", pixels, visible=(i == 0)))
        h, w = payloads[0].shape[:2]
        write_document(output.path, Document(w, h, Group(children=tuple(reversed(layers))), pixel_format))
        return
    if pixel_format.dtype != "uint8":
        warnings.warn(f"{output.path.name}: animated .{output.path.suffix.lower().lstrip('.')} stores 8 bits per "
                      f"channel; the {pixel_format.dtype} source is reduced (a frame pattern or .ora keeps it)",
                      PosecoreWarning, stacklevel=2)
    total = sum(p.nbytes for p in payloads)
    if total > MAX_ANIMATED_BYTES:
        raise PosecoreError(f"output {output.path}: {len(payloads)} frames take {total / 2**30:.1f} GiB "
                            f"to encode, over {MAX_ANIMATED_BYTES / 2**30:.0f} GiB (write a frame pattern, "
                            f"e.g. frame_%04d.png, or use --size)")
    with atomic(output.path) as tmp:
        encode(tmp, output, payloads, fps, durations_ms)


def encode(path: Path, output: Output, frames: Sequence[np.ndarray], fps: float,
           durations_ms: Sequence[int]) -> None:
    """Encode 8-bit RGBA frames into an animated WebP, APNG or GIF file with Pillow."""
    from PIL import Image
    from .animate import frame_durations
    ext = output.path.suffix.lower().lstrip(".")
    images = [Image.fromarray(np.ascontiguousarray(f), "RGBA") for f in frames]
    options: dict = {"save_all": True, "append_images": images[1:], "duration": list(durations_ms)}
    if ext == "gif":  # GIF counts in centiseconds: keep the total right
        options.update(duration=[10 * d for d in frame_durations(len(frames), fps, 100)],
                       disposal=2, optimize=False)
        if output.loop:
            options["loop"] = 0
    else:
        options["loop"] = 0 if output.loop else 1
    if ext == "webp":
        options.update(lossless=output.quality is None, quality=output.quality or 80, method=4)
    try:
        images[0].save(path, format=ANIMATED[ext], **options)
    except (OSError, ValueError) as exc:
        raise PosecoreError(f"cannot write {output.path}: {exc}") from None


@contextlib.contextmanager
def atomic(path: Path):
    """A temporary file in ``path``'s folder, renamed over ``path`` when the block succeeds."""
    folder = path.parent if str(path.parent) else Path(".")
    tmp, held = new_temp(path, folder, f".{path.name}.")
    try:
        release_signals(held)  # a signal held since the temp file was made unwinds here: removed below
        yield Path(tmp)
        _fsync(tmp)
        os.chmod(tmp, _mode_for(path))
        os.replace(tmp, path)
    except OSError as exc:
        raise PosecoreError(f"cannot write {path}: {exc.strerror or exc}") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)


@dataclass(frozen=True)
class AnimateOptions:
    """How a job animates: the engine's ``fps``, ``fill`` and ``loop``; the output's ``size``, ``quality``."""

    fps: float = 24.0
    fill: str = "union"
    size: str | None = None
    quality: int | None = None
    loop: bool = True

    def output(self, path: str | Path) -> Output:
        return output_for(path, self.size, self.quality, self.loop)

