"""A cheap look at an input's header before posecore loads its numerical stack.

:func:`preflight` applies the pixel cap and the memory budget to what the file's
header claims (a PNG's IHDR, an ORA's stack.xml and layer IHDRs, a PSD's header
and layer records, OpenImageIO's spec for the rest), importing only the header
readers, so a refused bomb costs tens of MB.  The readers check the same again
when they decode; anything the header alone cannot tell is left to them.
"""
from __future__ import annotations

import importlib
from pathlib import Path

from .limits import Limits

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: channels of each PNG colour type (grey, RGB, palette, grey+alpha, RGBA)
PNG_CHANNELS = {0: 1, 2: 3, 3: 4, 4: 2, 6: 4}
#: the header readers of the layered formats posecore ships as plugins
PLUGIN_HEADERS = {"ora": ("posecore_ora.header", "header_rows"),
                  "psd": ("posecore_psd.header", "header_rows"),
                  "psb": ("posecore_psd.header", "header_rows")}


def check_png(path: Path, head: bytes, limits: Limits) -> None:
    """Pixel cap and memory budget from a PNG's first 26 bytes (nothing when it is no PNG)."""
    if len(head) >= 26 and head[:8] == PNG_SIGNATURE and head[12:16] == b"IHDR":
        width, height = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
        limits.check_pixels(width, height, f"image {path}")
        channels = PNG_CHANNELS.get(head[25], 4)
        dtype = "uint16" if head[24] == 16 else "uint8"
        limits.check_memory(width, height, [(width, height, channels, dtype)], f"image {path}", flat=True)


def preflight(path: Path, limits: Limits) -> None:
    """Refuse ``path`` from its header when it is over a cap (nothing happens otherwise)."""
    path = Path(path)
    if not path.is_file():
        return  # the reader's own message (missing, a folder, a FIFO)
    ext = path.suffix.lower().lstrip(".")
    try:
        with open(path, "rb") as f:
            head = f.read(26)
    except OSError:
        return
    if head[:8] == PNG_SIGNATURE:
        check_png(path, head, limits)
    elif ext in PLUGIN_HEADERS:
        module, name = PLUGIN_HEADERS[ext]
        try:
            reader = getattr(importlib.import_module(module), name)
        except ImportError:
            return  # the plugin is not installed: the registry will say so
        reader(path, limits)
