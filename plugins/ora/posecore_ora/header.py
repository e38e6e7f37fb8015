"""The sizes an OpenRaster file claims, from ``stack.xml`` and each layer PNG's IHDR alone.

Enough for the memory budget before any layer is decoded: the CLI calls
:func:`header_rows` before loading the numerical stack, and the reader calls
:func:`layer_rows` before decoding.  What is malformed is left to the full reader,
which names it.
"""
from __future__ import annotations

import struct
import zipfile
import zlib
from pathlib import Path, PurePosixPath

import defusedxml.ElementTree as SafeET

from posecore.errors import PosecoreError

MAX_STACK_XML = 64 * 1024 * 1024
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: channels of each PNG colour type (grey, RGB, palette, grey+alpha, RGBA)
PNG_CHANNELS = {0: 1, 2: 3, 3: 4, 4: 2, 6: 4}
_ZIP_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, NotImplementedError,
               RuntimeError, KeyError)


def png_row(head: bytes):
    """``(width, height, channels, dtype)`` from a PNG's first 26 bytes, or ``None``."""
    if len(head) < 26 or head[:8] != PNG_SIGNATURE or head[12:16] != b"IHDR":
        return None
    width, height = struct.unpack(">II", head[16:24])
    return width, height, PNG_CHANNELS.get(head[25], 4), "uint16" if head[24] == 16 else "uint8"


def layer_rows(zf: zipfile.ZipFile, root, limits) -> list:
    """The rows of every ``<layer>`` under ``root`` whose PNG header reads (and is within the
    pixel cap: a layer over it is refused by name by the reader)."""
    rows = []
    for el in root.iter("layer"):
        src = el.get("src") or ""
        member = "/".join(p for p in PurePosixPath(src).parts if p != ".")
        if ".." in PurePosixPath(src).parts or src.startswith("/") or "\\" in src:
            continue
        try:
            with zf.open(member) as f:
                row = png_row(f.read(26))
        except _ZIP_ERRORS:
            continue
        if row and row[0] and row[1] and row[0] * row[1] <= limits.max_pixels:
            rows.append(row)
    return rows


def check_memory(path: Path, width: int, height: int, rows, limits) -> None:
    try:
        limits.check_memory(width, height, rows, "it")
    except PosecoreError as exc:
        raise PosecoreError(f"cannot read OpenRaster file {path}: {exc}") from None


def header_rows(path: Path, limits) -> list:
    """Check the memory budget from the headers; the rows (canvas first), or ``[]`` when the
    file is too malformed to tell (the full reader then says why)."""
    try:
        with zipfile.ZipFile(path) as zf:
            info = zf.getinfo("stack.xml")
            if info.file_size > MAX_STACK_XML:
                return []
            image = SafeET.fromstring(zf.read(info))
            width, height = int(image.get("w", "")), int(image.get("h", ""))
            stacks = [c for c in image if c.tag == "stack"]
            if width <= 0 or height <= 0 or width * height > limits.max_pixels or len(stacks) != 1:
                return []
            rows = layer_rows(zf, stacks[0], limits)
    except PosecoreError:
        raise
    except Exception:  # anything malformed: the full reader names it
        return []
    check_memory(path, width, height, rows, limits)
    return [(width, height, 4, "uint8"), *rows]
