"""Flat image files through OpenImageIO: PNG, TIFF, EXR, JPEG, PSD (composite), ...

Alpha is read and written **unassociated** (straight), as PNG stores it:
OpenImageIO would otherwise premultiply on read (``oiio:UnassociatedAlpha``).
The stored bit depth and channel count are kept in the document's
:class:`~posecore.data.PixelFormat`, so output matches input.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from ..data import PixelFormat
from ..document import Document
from ..errors import PosecoreError
from ..pixels import DTYPES, from_working, to_working

_TYPE_NAMES = {"uint8": "uint8", "uint16": "uint16", "half": "half", "float": "float"}


def _dtype_name(typedesc) -> str:
    name = str(typedesc)
    if name in ("uint8", "uint16", "half", "float"):
        return name
    if name in ("int8",):
        return "uint8"
    if name in ("int16", "uint32", "int32"):
        return "uint16"
    return "float"


def read_stored(path: Path, limits) -> tuple[np.ndarray, PixelFormat]:
    """Stored pixels (native depth, straight alpha) and their format."""
    cfg = oiio.ImageSpec()
    cfg.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), cfg)
    if inp is None:
        msg = oiio.geterror().strip().splitlines()
        raise PosecoreError(f"cannot read image {path}: {msg[0] if msg else 'unknown format or corrupt file'}")
    try:
        spec = inp.spec()
        limits.check_pixels(spec.width, spec.height, f"image {path}")
        if spec.nchannels < 1:
            raise PosecoreError(f"cannot read image {path}: it has no channels")
        dtype = _dtype_name(spec.format)
        nch = min(spec.nchannels, 4)
        alpha = spec.alpha_channel >= 0 and spec.alpha_channel < nch
        if not alpha and nch in (2, 4):
            alpha = True
        values = inp.read_image(0, 0, 0, nch, _TYPE_NAMES[dtype])
        if values is None:
            msg = oiio.geterror().strip().splitlines()
            raise PosecoreError(f"cannot read image {path}: {msg[0] if msg else 'corrupt pixel data'}")
        err = inp.geterror()
        if err:
            raise PosecoreError(f"cannot read image {path}: {err.strip().splitlines()[0]}")
    finally:
        inp.close()
    values = np.asarray(values)
    if values.ndim == 2:
        values = values[..., None]
    return values, PixelFormat(dtype, nch, bool(alpha))


class OIIOFormat:
    """Flat images through OpenImageIO: the composite is written."""

    name = "oiio"
    extensions = ("png", "tif", "tiff", "exr", "jpg", "jpeg", "psd", "bmp", "tga", "webp",
                  "ppm", "pgm", "hdr", "dpx", "sgi", "jxl", "jp2")
    can_read = True
    can_write = True

    def read(self, path: Path, limits) -> Document:
        values, fmt = read_stored(path, limits)
        return Document.single(to_working(values, fmt), fmt, name=path.stem)

    def write(self, path: Path, document: Document) -> None:
        write_flat(path, document.composite(), document.pixel_format)


def write_flat(path: Path, pixels: np.ndarray, fmt: PixelFormat) -> None:
    """Write working pixels to a flat file in ``fmt`` (format from the extension)."""
    ext = path.suffix.lower()
    if ext in (".jpg", ".jpeg") and fmt.dtype != "uint8":
        fmt = PixelFormat("uint8", fmt.channels, fmt.alpha)
    if ext in (".jpg", ".jpeg") and fmt.alpha:
        fmt = PixelFormat(fmt.dtype, 1 if fmt.channels <= 2 else 3, False)
    if ext == ".png" and fmt.dtype in ("half", "float"):
        fmt = PixelFormat("uint16", fmt.channels, fmt.alpha)
    values = np.ascontiguousarray(from_working(pixels, fmt))
    h, w = values.shape[:2]
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise PosecoreError(f"cannot write {path}: {oiio.geterror().strip() or 'unknown format'}")
    spec = oiio.ImageSpec(w, h, values.shape[2], _TYPE_NAMES[fmt.dtype])
    if fmt.alpha:
        spec.alpha_channel = values.shape[2] - 1
        spec.attribute("oiio:UnassociatedAlpha", 1)
    if not out.open(str(path), spec):
        raise PosecoreError(f"cannot write {path}: {out.geterror().strip()}")
    try:
        if not out.write_image(values):
            raise PosecoreError(f"cannot write {path}: {out.geterror().strip()}")
    finally:
        out.close()
