"""A PSD's header and layer records, read by hand before psd-tools sees the file.

The sizes a file claims (canvas, every layer, every layer mask) and the bytes its
channels would decode to are checked against posecore's limits here, without
decoding a pixel, so an absurd or malicious file is refused before anything is
allocated for it.  Both layer tables are read: the layer info section, and the
``Lr16``/``Lr32`` tagged block where Photoshop keeps the layers of 16- and 32-bit
documents.  Anything malformed raises :class:`~posecore.errors.PosecoreError`.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

from posecore.errors import PosecoreError

DTYPE = {1: "uint8", 8: "uint8", 16: "uint16", 32: "float"}
MAX_SIDE = {1: 30_000, 2: 300_000}   # the format's own limit, PSD / PSB
MAX_OFFSET = 1 << 24                 # |x|, |y| of a layer: further is no picture
#: tagged blocks whose length is 8 bytes in a PSB
_LONG_KEYS = {b"LMsk", b"Lr16", b"Lr32", b"Layr", b"Mt16", b"Mt32", b"Mtrn", b"Alph", b"FMsk",
              b"lnk2", b"FEid", b"FXid", b"PxSD"}


@dataclass(frozen=True)
class LayerRecord:
    name: str
    x: int
    y: int
    width: int
    height: int
    channels: int          # colour + transparency channels (masks not counted)
    group: bool = False    # a group's record or the end-of-group marker (no paint layer)


@dataclass(frozen=True)
class Header:
    version: int
    width: int
    height: int
    channels: int
    depth: int
    color_mode: int
    layers: tuple          # LayerRecord, in file order (bottom first)

    @property
    def dtype(self) -> str:
        return DTYPE[self.depth]

    @property
    def rows(self) -> list[tuple[int, int, int, str]]:
        """See :func:`header_rows`."""
        return _rows(self)


class _Reader:
    def __init__(self, data: bytes, fail):
        self.data = data
        self.pos = 0
        self.fail = fail

    def take(self, n: int, where: str) -> bytes:
        if n < 0 or self.pos + n > len(self.data):
            raise self.fail(f"it is truncated (in {where})")
        out = self.data[self.pos:self.pos + n]
        self.pos += n
        return out

    def unpack(self, fmt: str, where: str):
        return struct.unpack(">" + fmt, self.take(struct.calcsize(">" + fmt), where))

    def length(self, long: bool, where: str) -> int:
        return self.unpack("Q" if long else "I", where)[0]


def read_header(path: Path, limits) -> Header:
    """The header and layer records of the PSD at ``path``, checked against ``limits``."""
    path = Path(path)

    def fail(message: str) -> PosecoreError:
        return PosecoreError(f"cannot read PSD file {path}: {message}")

    try:
        data = path.read_bytes()
    except OSError as exc:
        raise fail(exc.strerror or str(exc)) from None
    r = _Reader(data, fail)
    sig, version = r.unpack("4sH", "the file header")
    if sig != b"8BPS":
        raise fail("it is not a Photoshop file (no 8BPS signature)")
    if version not in (1, 2):
        raise fail(f"unknown version {version} (1 is PSD, 2 is PSB)")
    r.take(6, "the file header")
    channels, height, width, depth, mode = r.unpack("HIIHH", "the file header")
    if not 1 <= channels <= 56:
        raise fail(f"the header claims {channels} channels (a PSD has 1 to 56)")
    if depth not in DTYPE:
        raise fail(f"the header claims {depth} bits per channel (a PSD has 1, 8, 16 or 32)")
    limits.check_pixels(width, height, f"image {path}")
    if max(width, height) > MAX_SIDE[version]:
        raise fail(f"the header claims {width}x{height} pixels, beyond the format's "
                   f"{MAX_SIDE[version]} pixels a side")
    long = version == 2
    bytes_per = max(depth // 8, 1)
    budget = [width * height * channels * bytes_per]  # the stored composite
    r.take(r.length(False, "the colour mode data"), "the colour mode data")
    r.take(r.length(False, "the image resources"), "the image resources")
    section = r.length(long, "the layer and mask information")
    end = r.pos + section
    if end > len(data):
        raise fail("it is truncated (in the layer and mask information)")
    layers: list[LayerRecord] = []
    if section:
        info_len = r.length(long, "the layer info")
        info_end = r.pos + info_len
        if info_end > end:
            raise fail("the layer info is longer than its section")
        if info_len:
            layers += _layer_info(r, info_end, long, depth, path, limits, budget)
        r.pos = info_end
        if r.pos + 4 <= end:
            r.take(r.length(False, "the global layer mask info"), "the global layer mask info")
        while r.pos + 12 <= end:  # tagged blocks: Photoshop keeps 16/32-bit layers in Lr16/Lr32
            sig, key = r.unpack("4s4s", "the layer tagged blocks")
            if sig not in (b"8BIM", b"8B64"):
                break
            size = r.length(long and key in _LONG_KEYS, "the layer tagged blocks")
            block_end = r.pos + size
            if block_end > end:
                raise fail(f"the {key.decode('latin-1')} block is longer than its section")
            if key in (b"Lr16", b"Lr32") and size:
                layers += _layer_info(r, block_end, long, depth, path, limits, budget)
            r.pos = block_end + (-size % 4 if key in (b"Lr16", b"Lr32") else 0)
            r.pos = min(r.pos, end)
    total = sum(budget)
    if total > limits.max_archive_bytes:
        raise fail(f"its layers would decode to {total} bytes, over the decompressed size cap of "
                   f"{limits.max_archive_bytes} bytes (decompression bomb?; set POSECORE_MAX_ARCHIVE_BYTES "
                   f"to raise it)")
    head = Header(version, width, height, channels, depth, mode, tuple(layers))
    limits.check_memory(width, height, head.rows, f"image {path}")
    return head


def _layer_info(r: _Reader, end: int, long: bool, depth: int, path: Path, limits, budget) -> list:
    (count,) = r.unpack("h", "the layer info")
    count = abs(count)
    where = "the layer records"
    records = []
    claimed = 0
    bytes_per = max(depth // 8, 1)
    for index in range(count):
        top, left, bottom, right, nch = r.unpack("iiiiH", where)
        if nch > 56:
            raise r.fail(f"layer #{index} claims {nch} channels")
        ids = []
        for _ in range(nch):
            cid, size = r.unpack("hQ" if long else "hI", where)
            ids.append(cid)
            claimed += size
        sig, _key, _opacity, _clip, _flags, _ = r.unpack("4s4sBBBB", where)
        if sig != b"8BIM":
            raise r.fail(f"layer #{index} has no blend mode signature (a corrupt layer record)")
        extra = r.length(False, where)
        extra_end = r.pos + extra
        if extra_end > end:
            raise r.fail("it is truncated (in the layer records)")
        mask_len = r.length(False, where)
        mask = r.take(mask_len, where)
        r.take(r.length(False, where), where)  # blending ranges
        (name_len,) = r.unpack("B", where)
        name = r.take(name_len, where).decode("mac_roman", "replace")
        r.pos += -(name_len + 1) % 4
        group = _is_section(r, extra_end, long)
        r.pos = extra_end
        label = f"layer {name!r} of {path}"
        width, height = right - left, bottom - top
        if width < 0 or height < 0:
            raise r.fail(f"layer {name!r} has a negative size ({width}x{height})")
        if max(abs(top), abs(left), abs(bottom), abs(right)) > MAX_OFFSET:
            raise r.fail(f"layer {name!r} lies at ({left}, {top}), absurdly far off the canvas")
        if width and height:
            limits.check_pixels(width, height, label)
        planes = sum(1 for c in ids if c >= -1)
        budget.append(width * height * planes * bytes_per)
        if len(mask) >= 16 and any(c < -1 for c in ids):
            mt, ml, mb, mr = struct.unpack(">iiii", mask[:16])
            mw, mh = mr - ml, mb - mt
            if mw < 0 or mh < 0:
                raise r.fail(f"the mask of layer {name!r} has a negative size ({mw}x{mh})")
            if mw and mh:
                limits.check_pixels(mw, mh, f"the mask of {label}")
            budget.append(mw * mh * bytes_per * sum(1 for c in ids if c < -1))
        records.append(LayerRecord(name, left, top, width, height, planes, group))
    if r.pos + claimed > end:
        raise r.fail(f"it is truncated (the layers' channel data claims {claimed} bytes, "
                     f"{end - r.pos} are there)")
    return records


def _is_section(r: _Reader, end: int, long: bool) -> bool:
    """Whether the record's tagged blocks mark a group (``lsct``/``lsdk`` type 1, 2 or 3)."""
    while r.pos + 12 <= end:
        sig, key = r.unpack("4s4s", "the layer records")
        if sig not in (b"8BIM", b"8B64"):
            return False
        size = r.length(long and key in _LONG_KEYS, "the layer records")
        if key in (b"lsct", b"lsdk") and size >= 4 and r.pos + 4 <= end:
            return struct.unpack(">I", r.data[r.pos:r.pos + 4])[0] in (1, 2, 3)
        r.pos += size
    return False


def header_rows(path: Path, limits) -> list[tuple[int, int, int, str]]:
    """``(width, height, channels, dtype)`` of the canvas, then of every layer (paint layers,
    in file order: bottom first).  A group's records are no layer and are left out, and so
    are 0x0 records (adjustment and empty layers have them: they hold no pixels)."""
    return read_header(path, limits).rows


def _rows(head: "Header") -> list[tuple[int, int, int, str]]:
    rows = [(head.width, head.height, head.channels, head.dtype)]
    rows += [(l.width, l.height, l.channels, head.dtype) for l in head.layers
             if not l.group and l.width and l.height]
    return rows
