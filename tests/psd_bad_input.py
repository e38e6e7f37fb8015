"""The PSD rows of the bad-input catalogue (tests/test_bad_input.py adds them to CASES).

Every file is written by hand (``psd_encode`` and byte edits), so each row is the
exact malformation it names; the big claims are refused from the header and layer
records before psd-tools allocates anything.
"""
from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

from psd_samples import drop_shadow_block, psd_encode

W, H = 120, 80
PSD_CMD = ["pose", "in.psd", "-s", "spec.json", "-o", "out.png"]


def bar_layers():
    paper = np.zeros((H, W, 4), np.uint8)
    paper[...] = (240, 230, 200, 255)
    figure = np.zeros((H, W, 4), np.uint8)
    figure[H * 3 // 8:H * 5 // 8, W // 6:W * 5 // 6] = (200, 80, 30, 255)
    composite = paper.copy()
    composite[figure[..., 3] > 0] = figure[figure[..., 3] > 0]
    return composite, [("Backdrop", 0, 0, paper), ("Figure", 0, 0, figure)]


def good_psd(**kw) -> bytes:
    composite, layers = bar_layers()
    return psd_encode(W, H, composite, layers, **kw)


def records(data: bytes):
    """(name, start of its record) of every layer of a ``psd_encode`` file, and where the
    channel data begins (the colour mode data and the image resources are empty there)."""
    pos, out = 44, []          # header 26 + three empty section lengths + layer info length
    for _ in range(abs(struct.unpack(">h", data[42:44])[0])):
        start = pos
        count = struct.unpack(">H", data[pos + 16:pos + 18])[0]
        pos += 18 + 6 * count + 12
        extra = struct.unpack(">I", data[pos:pos + 4])[0]
        pos += 4
        name = data[pos + 9:pos + 9 + data[pos + 8]].decode("latin-1")
        out.append((name, start))
        pos += extra
    return out, pos


def record_offset(data: bytes, name: str) -> int:
    return dict(records(data)[0])[name]


def with_rect(data: bytes, name: str, top, left, bottom, right) -> bytes:
    i = record_offset(data, name)
    return data[:i] + struct.pack(">iiii", top, left, bottom, right) + data[i + 16:]


def header_field(data: bytes, offset: int, fmt: str, value) -> bytes:
    size = struct.calcsize(">" + fmt)
    return data[:offset] + struct.pack(">" + fmt, value) + data[offset + size:]


def bomb() -> bytes:
    """Ten 8000x8000 layers whose ZIP channel data inflates 4000-fold: 2.5 GB from 2.6 MB."""
    side = 8000
    plane = zlib.compress(b"\x00" * (side * side), 9)
    records, channels = b"", b""
    for i in range(10):
        rec = struct.pack(">iiiiH", 0, 0, side, side, 4)
        for cid in (0, 1, 2, -1):
            rec += struct.pack(">hI", cid, len(plane) + 2)
        name = f"bomb {i}".encode()
        pname = bytes([len(name)]) + name
        pname += b"\x00" * (-len(pname) % 4)
        extra = struct.pack(">II", 0, 0) + pname
        rec += b"8BIMnorm" + struct.pack(">BBBB", 255, 0, 0, 0) + struct.pack(">I", len(extra)) + extra
        records += rec
        channels += (struct.pack(">H", 2) + plane) * 4
    info = struct.pack(">h", -10) + records + channels
    info += b"\x00" * (len(info) % 2)
    section = struct.pack(">I", len(info)) + info + struct.pack(">I", 0)
    composite = np.zeros((H, W, 4), np.uint8)
    out = b"8BPS" + struct.pack(">H", 1) + b"\x00" * 6 + struct.pack(">HIIHH", 4, H, W, 8, 3)
    out += struct.pack(">II", 0, 0) + struct.pack(">I", len(section)) + section
    out += struct.pack(">H", 0) + b"".join(composite[..., c].tobytes() for c in range(4))
    return out


def psd_cases(Case, E, GOOD, write_spec, output_ok) -> list:
    def row(make_bytes, spec=GOOD, argv=PSD_CMD):
        def make(d: Path):
            (d / "in.psd").write_bytes(make_bytes())
            write_spec(d, spec)
            return list(argv)
        return make

    named = {**GOOD, "parts": [{**GOOD["parts"][0], "layer": "Figure"}]}
    pre = E + "cannot read PSD file in.psd: "

    def truncated():
        data = good_psd()
        return data[:len(data) // 2]

    def posed_over_backdrop(d: Path):
        out = output_ok(d)
        assert (out[2, 2, :3] == (240, 230, 200)).all(), "the backdrop is gone"
        assert out[40, 100, 0] != 200 or out[40, 100, 1] != 80, "the pose changed nothing"

    return [
        Case("psd-works", "psd", "a PSD (layers Backdrop, Figure); the part names layer Figure (works: the "
             "backdrop stays)", "", row(good_psd, named), code=0, changes=("out.png",), check=posed_over_backdrop),
        Case("psd-not-psd", "psd", "in.psd is a text file", pre + "it is not a Photoshop file (no 8BPS signature)",
             row(lambda: b"hello, not a picture\n")),
        Case("psd-truncated-header", "psd", "in.psd cut off inside its 26-byte header",
             pre + "it is truncated (in the file header)", row(lambda: good_psd()[:20])),
        Case("psd-truncated-layers", "psd", "in.psd cut off in the middle of its layers",
             pre + "it is truncated (in the layer and mask information)", row(truncated)),
        Case("psd-bad-version", "psd", "a header with version 3 (1 is PSD, 2 is PSB)",
             pre + "unknown version 3 (1 is PSD, 2 is PSB)", row(lambda: header_field(good_psd(), 4, "H", 3))),
        Case("psd-bad-depth", "psd", "a header claiming 7 bits per channel",
             pre + "the header claims 7 bits per channel (a PSD has 1, 8, 16 or 32)",
             row(lambda: header_field(good_psd(), 22, "H", 7))),
        Case("psd-huge-canvas", "psd", "a header claiming a 100000x100000 canvas",
             E + "image in.psd is 100000x100000 = 10000000000 pixels, over the pixel cap of 100000000 "
                 "(set POSECORE_MAX_PIXELS to raise it)",
             row(lambda: header_field(header_field(good_psd(), 14, "I", 100_000), 18, "I", 100_000))),
        Case("psd-huge-layer", "psd", "a layer record claiming 30000x30000 pixels",
             E + "layer 'Figure' of in.psd is 30000x30000 = 900000000 pixels, over the pixel cap of 100000000 "
                 "(set POSECORE_MAX_PIXELS to raise it)",
             row(lambda: with_rect(good_psd(), "Figure", 0, 0, 30_000, 30_000))),
        Case("psd-negative-layer", "psd", "a layer record whose bottom is above its top",
             pre + "layer 'Figure' has a negative size (120x-80)",
             row(lambda: with_rect(good_psd(), "Figure", 80, 0, 0, 120))),
        Case("psd-far-layer", "psd", "a layer record placed 2^30 pixels off the canvas",
             pre + "layer 'Figure' lies at (1073741824, 0), absurdly far off the canvas",
             row(lambda: with_rect(good_psd(), "Figure", 0, 1 << 30, 80, (1 << 30) + 120))),
        Case("psd-bomb", "psd", "a 2.6 MB PSD whose ten 8000x8000 ZIP layers would inflate to 2.5 GB",
             pre + "its layers would decode to 2560038400 bytes, over the decompressed size cap of 2147483648 "
                   "bytes (decompression bomb?; set POSECORE_MAX_ARCHIVE_BYTES to raise it)", row(bomb)),
        Case("psd-cmyk", "psd", "a CMYK PSD", pre + "its colour mode is CMYK; posecore reads RGB and greyscale PSDs",
             row(lambda: header_field(good_psd(), 24, "H", 4))),
        Case("psd-adjustment-layer", "psd", "a visible adjustment layer (Invert) above the figure",
             pre + "layer 'Invert 1' is an adjustment layer, which posecore cannot composite; merge or hide it",
             row(lambda: psd_encode(W, H, bar_layers()[0], bar_layers()[1] + [("Invert 1", 0, 0, np.zeros((0, 0, 4), np.uint8))],
                                    tagged={"Invert 1": {b"nvrt": b""}}))),
        Case("psd-layer-effects", "psd", "the Figure layer has a drop shadow (a layer style) switched on",
             pre + "layer 'Figure' has layer effects (styles), which posecore cannot composite; rasterize the "
                   "layer style or hide the effects",
             row(lambda: good_psd(tagged={"Figure": {b"lfx2": drop_shadow_block()}}))),
        Case("psd-dissolve", "psd", "a layer in the blend mode dissolve",
             pre + "layer 'Figure' uses the blend mode 'dissolve', which posecore cannot composite",
             row(lambda: good_psd(blend={"Figure": b"diss"}))),
        Case("psd-corrupt-pixels", "psd", "a layer whose ZIP channel data is not ZIP data",
             pre + "layer 'Figure' has corrupt pixel data (ZIP decode failed (error: Error -3 while decompressing "
                   "data: unknown compression method))",
             row(lambda: corrupt_zip())),
    ]


def corrupt_zip() -> bytes:
    """The Figure layer's first channel marked ZIP-compressed, holding raw bytes."""
    data = good_psd()
    _, start = records(data)
    start += 4 * (2 + W * H)   # past Backdrop's four raw channels
    return data[:start] + struct.pack(">H", 2) + data[start + 2:]
