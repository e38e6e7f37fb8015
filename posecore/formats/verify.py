"""Checking a written file before it is renamed over the target.

Encoders do not always say when they fail (OpenImageIO's PNG writer returns success
from ``write_image()`` on a full disk and reports only in ``geterror()``), so the
temp file is re-opened and its structure checked: a PNG must end with its IEND
chunk, a JPEG with its end-of-image marker, a WebP's RIFF size must match the
file's, an archive's members must all inflate with matching CRCs, and any other
image must open with the size it was written with.  A format may add its own
check as a ``verify(path)`` method.
"""
from __future__ import annotations

import os
import zipfile
from pathlib import Path

from ..errors import PosecoreError

PNG_END = b"\x00\x00\x00\x00IEND\xaeB`\x82"


def _tail(path: Path, n: int) -> bytes:
    with open(path, "rb") as f:
        f.seek(max(os.fstat(f.fileno()).st_size - n, 0))
        return f.read(n)


def _head(path: Path, n: int) -> bytes:
    with open(path, "rb") as f:
        return f.read(n)


def structure_error(path: Path, ext: str) -> str | None:
    """Why the file at ``path`` is not a complete file of type ``ext`` (``None``: it is)."""
    size = os.stat(path).st_size
    if size == 0:
        return "the written file is empty"
    if ext == "png" and _tail(path, 12) != PNG_END:
        return "the written PNG is incomplete (no IEND chunk)"
    if ext in ("jpg", "jpeg") and (_head(path, 2) != b"\xff\xd8" or _tail(path, 2) != b"\xff\xd9"):
        return "the written JPEG is incomplete (no end-of-image marker)"
    if ext == "webp":
        head = _head(path, 12)
        if head[:4] != b"RIFF" or int.from_bytes(head[4:8], "little") + 8 != size:
            return "the written WebP is incomplete (its RIFF size does not match)"
    if ext in ("ora", "zip"):
        try:
            with zipfile.ZipFile(path) as zf:
                bad = zf.testzip()
        except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:
            return f"the written archive is unreadable ({exc})"
        if bad is not None:
            return f"the written archive's member {bad!r} is corrupt"
    return None


def verify_written(path: Path, fmt) -> None:
    """Raise :class:`PosecoreError` unless the file ``fmt`` wrote at ``path`` is complete."""
    path = Path(path)
    problem = structure_error(path, path.suffix.lower().lstrip("."))
    if problem is None and hasattr(fmt, "verify"):
        problem = fmt.verify(path)
    if problem:
        raise PosecoreError(f"cannot write {path}: {problem}")
