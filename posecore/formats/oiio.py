"""Flat image files through OpenImageIO: PNG, TIFF, EXR, JPEG, ...

Alpha.  posecore's stored pixels have **straight** alpha (see
:mod:`posecore.pixels`).  OpenImageIO premultiplies unassociated alpha on read
unless told not to, so every read passes ``oiio:UnassociatedAlpha=1``; a reader
that honours it marks the returned spec with the same attribute.  Data read
without that mark (OpenEXR, TIFF with associated alpha) is premultiplied and is
unpremultiplied here.  Writes store straight alpha, except OpenEXR, whose alpha
is associated by definition and gets premultiplied values.

Depth and channels.  The stored type (``uint8``, ``uint16``, ``half``,
``float``) and channel count (1-4) go into the document's
:class:`~posecore.data.PixelFormat`, so output matches input where the output
format can store it (PNG: 8/16 bit, TIFF: 8/16 bit and float, EXR: half and
float, JPEG: 8 bit without alpha); otherwise the nearest type that loses nothing
is used (a 16-bit image written as EXR becomes float, a float one as PNG 16 bit).

PSD is not read here: the ``psd`` plugin (``plugins/psd``, psd-tools) reads and
writes its layers with their blending.
"""
from __future__ import annotations

import itertools
import os
import warnings
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from ..data import PixelFormat
from ..document import Document, Group, Layer
from ..errors import PosecoreError, PosecoreWarning
from ..pixels import DTYPES, SCALE, StoredCanvas, from_working, stored_strips, to_working, unpremultiply

#: what each writable extension can store; the first entry is the fallback
_WRITE_TYPES = {
    "png": ("uint8", "uint16"),
    "tif": ("uint8", "uint16", "float"),
    "tiff": ("uint8", "uint16", "float"),
    "exr": ("half", "float"),
    "jpg": ("uint8",),
    "jpeg": ("uint8",),
    "bmp": ("uint8",),
    "tga": ("uint8",),
    "webp": ("uint8",),
    "ppm": ("uint8", "uint16"),
    "pgm": ("uint8", "uint16"),
    "hdr": ("float",),
    "dpx": ("uint8", "uint16"),
    "sgi": ("uint8", "uint16"),
    "jxl": ("uint8", "uint16", "float"),
    "jp2": ("uint8", "uint16"),
}
_NO_ALPHA = {"jpg", "jpeg", "hdr", "ppm", "pgm"}
#: PNG's zlib level and row filter (libpng's ``PNG_FILTER_UP``).  libpng's defaults (level 6,
#: every filter tried on every row) spend 2-4x the time for files 6-10% smaller on drawings and
#: photographs alike (a 2896x4096 drawing: 0.59 s -> 0.29 s, 477 -> 516 KB)
PNG_LEVEL, PNG_FILTER = 4, 32
_ASSOCIATED = {"exr"}  # formats whose colour is stored premultiplied by definition


def _dtype_name(typedesc) -> str:
    name = str(typedesc)
    if name in ("uint8", "uint16", "half", "float"):
        return name
    if name == "int8":
        return "uint8"
    if name in ("int16", "uint32", "int32"):
        return "uint16"
    return "float"


def _first_line(text: str, default: str) -> str:
    lines = (text or "").strip().splitlines()
    return lines[0] if lines else default


class _Input:
    """An open OpenImageIO input asking for unassociated alpha, with posecore's errors."""

    def __init__(self, path: Path, limits):
        self.path = path
        self.limits = limits
        cfg = oiio.ImageSpec()
        cfg.attribute("oiio:UnassociatedAlpha", 1)
        self.inp = oiio.ImageInput.open(str(path), cfg)
        if self.inp is None:
            msg = _first_line(oiio.geterror(), "unknown format or corrupt file")
            raise PosecoreError(f"cannot read image {path}: {msg}")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.inp.close()

    def read(self, subimage: int = 0, what: str | None = None):
        """``(values, fmt, spec)`` of one subimage: native depth, straight alpha, 1-4 channels."""
        what = what or f"image {self.path}"
        if not self.inp.seek_subimage(subimage, 0):
            raise PosecoreError(f"cannot read {what}: {_first_line(self.inp.geterror(), 'no such subimage')}")
        spec = self.inp.spec()
        self.limits.check_pixels(spec.width, spec.height, what)
        if spec.nchannels < 1:
            raise PosecoreError(f"cannot read {what}: it has no channels")
        dtype = _dtype_name(spec.format)
        nch = spec.nchannels
        self.limits.check_memory(spec.width, spec.height, [(spec.width, spec.height, nch, dtype)], what,
                                flat=True)
        if _is_cmyk(spec):
            return self.read_cmyk(subimage, spec, dtype, what)
        alpha_index = spec.alpha_channel if 0 <= spec.alpha_channel < nch else -1
        if alpha_index < 0 and nch in (2, 4):
            alpha_index = nch - 1  # grey+alpha, RGBA without a channel name saying so
        alpha = alpha_index >= 0
        colour = [c for c in range(nch) if c != alpha_index][:3]
        if len(colour) == 2:
            colour = colour[:1]  # two colour channels make no colour model: keep the first
        values = self.pixels(subimage, spec, dtype, what)
        if values.ndim == 2:
            values = values[..., None]
        keep = colour + ([alpha_index] if alpha else [])
        if keep != list(range(values.shape[2])):
            values = values[..., keep]
        fmt = PixelFormat(dtype, len(keep), bool(alpha))
        associated = alpha and spec.get_int_attribute("oiio:UnassociatedAlpha", 0) != 1
        if associated:
            values = _unassociate(values, fmt)
        return np.ascontiguousarray(values), fmt, spec

    def pixels(self, subimage, spec, dtype, what) -> np.ndarray:
        values = self.inp.read_image(subimage, 0, 0, spec.nchannels, dtype)
        err = self.inp.geterror()
        if values is None or err:
            raise PosecoreError(f"cannot read {what}: {_first_line(err or oiio.geterror(), 'corrupt pixel data')}")
        values = np.asarray(values)
        if dtype in ("half", "float") and not np.isfinite(values).all():
            bad = int(np.count_nonzero(~np.isfinite(values)))
            raise PosecoreError(f"cannot read {what}: {bad} of its samples {'are' if bad != 1 else 'is'} "
                                f"NaN or infinite (posecore needs finite values)")
        return values

    def read_cmyk(self, subimage, spec, dtype, what):
        """CMYK(+alpha) -> RGB(+alpha) by the naive formula (no colour profile), with a warning."""
        values = self.pixels(subimage, spec, dtype, what)
        scale = np.float32(SCALE[dtype])
        v = values.reshape(spec.height, spec.width, spec.nchannels).astype(np.float32) / scale
        k = 1.0 - v[..., 3:4]
        rgb = (1.0 - v[..., :3]) * k
        alpha = spec.nchannels >= 5
        out = np.concatenate([rgb, v[..., 4:5]], axis=2) if alpha else rgb
        if dtype in ("uint8", "uint16"):
            out = np.rint(np.clip(out, 0.0, 1.0) * scale)
        warnings.warn(f"{what} is CMYK: converted to RGB without its colour profile "
                      f"(colours may shift)", PosecoreWarning, stacklevel=2)
        fmt = PixelFormat(dtype, 4 if alpha else 3, alpha)
        return np.ascontiguousarray(out.astype(DTYPES[dtype])), fmt, spec


def _is_cmyk(spec) -> bool:
    names = tuple(str(n).upper() for n in spec.channelnames[:4])
    return spec.nchannels >= 4 and (names == ("C", "M", "Y", "K")
                                    or spec.get_int_attribute("tiff:PhotometricInterpretation", 0) == 5)


def _unassociate(values: np.ndarray, fmt: PixelFormat) -> np.ndarray:
    """Premultiplied stored pixels -> straight, same type."""
    scale = np.float32(SCALE[fmt.dtype])
    v = values.astype(np.float32) / scale
    a = v[..., -1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        v[..., :-1] = np.where(a > 0, v[..., :-1] / np.where(a > 0, a, 1), 0)
    if fmt.dtype in ("uint8", "uint16"):
        return np.rint(np.clip(v, 0, 1) * scale).astype(DTYPES[fmt.dtype])
    return v.astype(DTYPES[fmt.dtype])


def read_stored(path: Path, limits) -> tuple[np.ndarray, PixelFormat]:
    """Stored pixels (native depth, straight alpha, 1-4 channels) and their format.

    For a multi-image file (a multi-page TIFF) this is the first image.
    """
    with _Input(Path(path), limits) as inp:
        values, fmt, _ = inp.read(0)
    return values, fmt


class OIIOFormat:
    """Flat images through OpenImageIO: the composite is written."""

    name = "oiio"
    extensions = ("png", "tif", "tiff", "exr", "jpg", "jpeg", "bmp", "tga", "webp",
                  "ppm", "pgm", "hdr", "dpx", "sgi", "jxl", "jp2")
    can_read = True
    can_write = True

    def read(self, path: Path, limits) -> Document:
        path = Path(path)
        with _Input(path, limits) as inp:
            values, fmt, _ = inp.read(0)
            composite = Layer(path.stem, StoredCanvas(values, fmt))  # converted window by window
        return Document(composite.pixels.shape[1], composite.pixels.shape[0],
                        Group(children=(composite,)), fmt)

    def write(self, path: Path, document: Document) -> None:
        write_flat(path, document.composite(), document.pixel_format)

    def verify(self, path: Path) -> str | None:
        """Why the written file does not open as an image (``None``: it does)."""
        ext = Path(path).suffix.lower().lstrip(".")
        inp = oiio.ImageInput.create(ext)
        if inp is None or not inp.open(str(path)):
            return f"the written file does not open ({_first_line(oiio.geterror(), 'unreadable')})"
        inp.close()
        return None


def output_format(ext: str, fmt: PixelFormat) -> PixelFormat:
    """The pixel format ``fmt`` becomes in a file with extension ``ext``."""
    ext = ext.lower().lstrip(".")
    types = _WRITE_TYPES.get(ext, ("uint8", "uint16", "half", "float"))
    dtype = fmt.dtype
    if dtype not in types:
        # the nearest type that loses nothing: more bits, or float for anything deep
        order = {"uint8": ("uint8", "uint16", "half", "float"),
                 "uint16": ("uint16", "float", "half", "uint8"),
                 "half": ("half", "float", "uint16", "uint8"),
                 "float": ("float", "half", "uint16", "uint8")}[dtype]
        dtype = next(t for t in order if t in types)
    channels, alpha = fmt.channels, fmt.alpha
    if ext in _NO_ALPHA and alpha:
        channels, alpha = (1 if channels <= 2 else 3), False
    if ext == "hdr":
        channels = 3
    return PixelFormat(dtype, channels, alpha)


def write_flat(path: Path, pixels: np.ndarray, fmt: PixelFormat) -> None:
    """Write working pixels to a flat file in ``fmt`` (format from the extension)."""
    path = Path(path)
    ext = path.suffix.lower().lstrip(".")
    fmt = output_format(ext, fmt)
    h, w = pixels.shape[:2]
    if ext in _ASSOCIATED and fmt.alpha:
        strips = iter([(0, h, _associated(pixels, fmt))])
    else:  # strip by strip: a canvas read by windows is never copied whole
        strips = stored_strips(pixels, fmt)
    first = next(strips, None)
    if first is None:  # no rows: the encoder says what it thinks of that
        first = (0, 0, from_working(np.zeros((0, w, 4), np.float32), fmt))
    strips = itertools.chain([first], strips)
    channels = first[2].shape[2]
    spec = oiio.ImageSpec(w, h, channels, fmt.dtype)
    spec.attribute("DateTime", "")  # no clock in the file: same input, same bytes
    if fmt.alpha:
        spec.alpha_channel = channels - 1
        if ext not in _ASSOCIATED:
            spec.attribute("oiio:UnassociatedAlpha", 1)
    if ext in ("jpg", "jpeg"):
        spec.attribute("Compression", "jpeg:95")
    if ext == "png":  # lossless either way; see PNG_LEVEL
        spec.attribute("png:compressionLevel", PNG_LEVEL)
        spec.attribute("png:filter", PNG_FILTER)
    if ext in _NO_MEMORY_FILE:
        _encode(path, ext, spec, strips, path)
        return
    data = encode(ext, spec, strips, path)
    with open(path, "wb") as f:  # a full disk is an OSError here, not an encoder's silent failure
        f.write(data)


#: encoders that cannot write to a memory file (OpenJPEG writes nothing there)
_NO_MEMORY_FILE = {"jp2"}
#: what OpenImageIO's TIFF writer reports on every write (its Exif directory), harmlessly
_HARMLESS = ("TIFFWriteCustomDirectory() of the Exif data",)


def encode(ext: str, spec, strips, what) -> bytes:
    """The bytes of stored values (an array, or its ``(y0, y1, rows)`` strips top to bottom)
    encoded as ``ext``, encoded in memory (a memfd).

    A full disk therefore never reaches the encoder (libjpeg ends the process on a
    failed write, libwebp spins); the caller writes the bytes with Python, which
    raises on a short write.
    """
    fd = os.memfd_create("posecore-encode", os.MFD_CLOEXEC)
    try:
        _encode(f"/proc/self/fd/{fd}", ext, spec, strips, what)
        size = os.fstat(fd).st_size
        chunks, pos = [], 0
        while pos < size:
            chunk = os.pread(fd, min(size - pos, 1 << 30), pos)
            if not chunk:
                break
            chunks.append(chunk)
            pos += len(chunk)
        return b"".join(chunks)
    finally:
        os.close(fd)


def _encode(target, ext: str, spec, strips, what) -> None:
    out = oiio.ImageOutput.create(ext)
    if out is None:
        raise PosecoreError(f"cannot write {what}: {_first_line(oiio.geterror(), 'unknown format')}")
    # closed in the finally whatever unwinds (a signal landing as open() returns, too): an
    # output left open is finished by its destructor later, outside quiet_native_stderr, and
    # libpng prints "No IDATs written into file" after posecore's one error line
    try:
        if not out.open(str(target), spec):
            raise PosecoreError(f"cannot write {what}: {_first_line(out.geterror(), 'cannot open for writing')}")
        if isinstance(strips, np.ndarray):
            strips = [(0, spec.height, strips)]
        ok = True
        for y0, y1, rows in strips:
            rows = np.ascontiguousarray(rows)
            whole = (y0, y1) == (0, spec.height)
            ok = out.write_image(rows) if whole else out.write_scanlines(y0, y1, 0, rows)
            if not ok:
                break
    finally:
        closed = out.close()
    err = "\n".join(line for line in out.geterror().splitlines()
                    if not any(h in line for h in _HARMLESS))
    if not ok or not closed or err.strip():
        raise PosecoreError(f"cannot write {what}: {_first_line(err, 'write failed')}")


def _associated(pixels: np.ndarray, fmt: PixelFormat) -> np.ndarray:
    """Working pixels -> premultiplied stored values (float formats only: EXR)."""
    if fmt.channels in (1, 2):
        colour = pixels[..., :3].mean(axis=2, keepdims=True)
    else:
        colour = pixels[..., :3]
    v = np.concatenate([colour, pixels[..., 3:4]], axis=2)
    return v.astype(DTYPES[fmt.dtype])
