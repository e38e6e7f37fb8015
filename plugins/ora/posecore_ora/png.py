"""PNG layers of an OpenRaster file: their size from the IHDR, and decoding and encoding
through OpenImageIO in memory (a memfd), never through TMPDIR."""
from __future__ import annotations

import os
import struct

import numpy as np
import OpenImageIO as oiio

from posecore.data import PixelFormat
from posecore.errors import PosecoreError

from .header import PNG_SIGNATURE


def _first_line(text) -> str:
    text = str(text).strip()
    return text.splitlines()[0] if text else ""


def png_size(data: bytes) -> tuple[int | None, int | None]:
    """Width and height from a PNG's IHDR, or ``(None, None)`` when it is no PNG."""
    if len(data) < 24 or data[:8] != PNG_SIGNATURE or data[12:16] != b"IHDR":
        return None, None
    return struct.unpack(">II", data[16:24])


def decode_png(data: bytes, fail) -> tuple[np.ndarray, PixelFormat]:
    """PNG bytes -> stored pixels (native 8/16 bit, straight alpha) and their format.

    The bytes are decoded from a memory file (a memfd), never from TMPDIR, so a
    full or read-only temp folder cannot fail the read."""
    fd = os.memfd_create("posecore-ora", os.MFD_CLOEXEC)
    try:
        _write_all(fd, data)
        cfg = oiio.ImageSpec()
        cfg.attribute("oiio:UnassociatedAlpha", 1)
        inp = oiio.ImageInput.open(f"/proc/self/fd/{fd}", cfg)
        if inp is None:
            raise fail(_first_line(oiio.geterror()) or "unreadable PNG")
        try:
            spec = inp.spec()
            dtype = "uint16" if str(spec.format) == "uint16" else "uint8"
            nch = min(spec.nchannels, 4)
            values = inp.read_image(0, 0, 0, nch, dtype)
            err = inp.geterror()
            if values is None or err:
                raise fail(_first_line(err or oiio.geterror()) or "unreadable pixel data")
        finally:
            inp.close()
    finally:
        os.close(fd)
    values = np.asarray(values)
    if values.ndim == 2:
        values = values[..., None]
    alpha = spec.alpha_channel >= 0 or nch in (2, 4)
    return values, PixelFormat(dtype, nch, alpha)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view):]


def encode_png(values: np.ndarray) -> bytes:
    """Stored pixels (uint8/uint16, straight alpha, RGBA) -> PNG bytes (encoded in memory)."""
    from posecore.formats.oiio import encode
    values = np.ascontiguousarray(values)
    h, w, c = values.shape
    spec = oiio.ImageSpec(w, h, c, "uint16" if values.dtype == np.uint16 else "uint8")
    if c in (2, 4):
        spec.alpha_channel = c - 1
    spec.attribute("oiio:UnassociatedAlpha", 1)
    try:
        return encode("png", spec, values, "a layer")
    except PosecoreError as exc:
        raise PosecoreError(str(exc).replace("cannot write a layer", "cannot encode a layer as PNG")) from None


