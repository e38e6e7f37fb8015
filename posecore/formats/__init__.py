"""Reading and writing files through the registered image formats.

A format is chosen by the file's extension; formats from plugins take
precedence over the built-in OpenImageIO one.  Every write is atomic: the
file is written under a temporary name in the target folder, then renamed over
the target, so a failure leaves any previous file intact and no partial file.
"""
from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

from .. import plugins
from ..document import Document
from ..errors import PosecoreError
from ..limits import Limits
from ..pixels import to_straight_float


def format_for(path: str | Path, purpose: str = "read"):
    ext = Path(path).suffix.lower().lstrip(".")
    if not ext:
        raise PosecoreError(f"cannot tell the image format of {str(path)!r}: it has no extension")
    reg = plugins.registry().families["image_formats"]
    candidates = [e for e in reg.values() if ext in getattr(e.strategy, "extensions", ())]
    candidates.sort(key=lambda e: e.plugin == "formats")  # plugins first, built-in last
    for entry in candidates:
        if getattr(entry.strategy, f"can_{purpose}", True):
            return entry.strategy
    known = sorted({x for e in reg.values() for x in getattr(e.strategy, "extensions", ())})
    what = "read" if purpose == "read" else "write"
    raise PosecoreError(f"unsupported image format '.{ext}' for {str(path)!r}: cannot {what} it (known: {', '.join(known)})")


def read_document(path: str | Path, limits: Limits | None = None) -> Document:
    """Read an image file (flat or layered) into a :class:`Document`."""
    path = Path(path)
    limits = limits or Limits.from_env()
    if not path.exists():
        raise PosecoreError(f"input file not found: {path}")
    if path.is_dir():
        raise PosecoreError(f"input is a folder, not an image: {path}")
    fmt = format_for(path, "read")
    return fmt.read(path, limits)


def write_document(path: str | Path, document: Document) -> None:
    """Write a document atomically (temp file in the target folder + rename)."""
    path = Path(path)
    fmt = format_for(path, "write")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise PosecoreError(f"output folder does not exist: {folder}")
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=folder)
    os.close(fd)
    try:
        fmt.write(Path(tmp), document)
        os.chmod(tmp, _mode_for(path))
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise


def _mode_for(path: Path) -> int:
    """The permissions a new file would get (or the replaced file's own)."""
    try:
        return os.stat(path).st_mode & 0o7777
    except FileNotFoundError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


def read_straight(path: str | Path, limits: Limits | None = None) -> tuple[np.ndarray, object]:
    """A flat image as straight float32 (H, W, C) plus its pixel format (for masks)."""
    from .oiio import read_stored
    values, fmt = read_stored(Path(path), limits or Limits.from_env())
    return to_straight_float(values, fmt), fmt
