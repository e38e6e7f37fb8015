"""Flat images through OpenImageIO: depth, channels and straight alpha survive round trips.

Expected values never come from posecore itself: files are written with plain
OpenImageIO calls (or by hand, for PNG and PSD) and read back the same way.
"""
from __future__ import annotations

import os
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from posecore.data import PixelFormat
from posecore.errors import PosecoreError
from posecore.formats import read_document, write_document
from posecore.formats.oiio import read_stored
from posecore.limits import Limits

RNG = np.random.default_rng(1234)
INT_MAX = {"uint8": 255, "uint16": 65535}
NP = {"uint8": np.uint8, "uint16": np.uint16, "half": np.float16, "float": np.float32}


# ----------------------------------------------------------------------------- helpers

def stored(h, w, channels, dtype, alpha_floor=1):
    """Random stored pixels; alpha (last channel of 2/4) never below ``alpha_floor`` LSB."""
    if dtype in INT_MAX:
        v = RNG.integers(0, INT_MAX[dtype] + 1, (h, w, channels)).astype(NP[dtype])
        if channels in (2, 4):
            v[..., -1] = np.maximum(v[..., -1], alpha_floor)
    else:
        v = RNG.random((h, w, channels)).astype(NP[dtype])
        if channels in (2, 4):
            v[..., -1] = np.maximum(v[..., -1], 0.05)
    return v


def oiio_write(path: Path, values: np.ndarray, associated=False):
    h, w, c = values.shape
    dtype = {np.dtype(v): k for k, v in NP.items()}[values.dtype]
    spec = oiio.ImageSpec(w, h, c, dtype)
    if c in (2, 4):
        spec.alpha_channel = c - 1
        if not associated:
            spec.attribute("oiio:UnassociatedAlpha", 1)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec), out.geterror()
    assert out.write_image(np.ascontiguousarray(values)), out.geterror()
    out.close()


def oiio_read(path: Path):
    """Raw values as stored (unassociated where the format says so), dtype and channels."""
    cfg = oiio.ImageSpec()
    cfg.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), cfg)
    assert inp is not None, oiio.geterror()
    spec = inp.spec()
    values = np.asarray(inp.read_image(0, 0, 0, spec.nchannels, spec.format))
    inp.close()
    if values.ndim == 2:
        values = values[..., None]
    return values, str(spec.format), spec.nchannels


def png_decode(data: bytes) -> np.ndarray:
    """A minimal PNG decoder (8/16 bit, grey/GA/RGB/RGBA, no interlace): no OpenImageIO involved."""
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, ihdr = 8, b"", None
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    w, h, depth, colour, _, _, interlace = ihdr
    assert interlace == 0
    channels = {0: 1, 4: 2, 2: 3, 6: 4}[colour]
    bpp = channels * depth // 8
    stride = w * bpp
    raw = zlib.decompress(idat)
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else b if pb <= pc else c
                line[i] = (line[i] + pred) & 255
        rows.append(bytes(line))
        prev = line
    dt = ">u2" if depth == 16 else "u1"
    return np.frombuffer(b"".join(rows), dt).reshape(h, w, channels).astype(
        np.uint16 if depth == 16 else np.uint8)


def png_encode(values: np.ndarray) -> bytes:
    """A minimal PNG encoder (filter 0): a file no OpenImageIO wrote."""
    h, w, c = values.shape
    depth = 16 if values.dtype == np.uint16 else 8
    colour = {1: 0, 2: 4, 3: 2, 4: 6}[c]
    dt = ">u2" if depth == 16 else "u1"
    raw = b"".join(b"\x00" + values[y].astype(dt).tobytes() for y in range(h))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def exact_where_opaque_enough(got, want, channels):
    """Integer round trips are exact; colour under alpha 0 is not kept (premultiplied working)."""
    if channels in (2, 4):
        np.testing.assert_array_equal(got[..., -1], want[..., -1])
        seen = want[..., -1] > 0
        np.testing.assert_array_equal(got[seen], want[seen])
    else:
        np.testing.assert_array_equal(got, want)


# ----------------------------------------------------------------------------- round trips

CASES = [("png", d, c) for d in ("uint8", "uint16") for c in (1, 2, 3, 4)] + \
        [("tif", d, c) for d in ("uint8", "uint16", "float") for c in (1, 3, 4)] + \
        [("exr", d, c) for d in ("half", "float") for c in (1, 3, 4)]


@pytest.mark.parametrize("ext,dtype,channels", CASES, ids=[f"{e}-{d}-{c}" for e, d, c in CASES])
def test_round_trip_keeps_depth_channels_and_values(tmp_path, ext, dtype, channels):
    want = stored(9, 13, channels, dtype)
    if ext == "exr" and channels == 4:
        # EXR alpha is associated by definition: the file holds premultiplied colour
        want[..., :3] = (want[..., :3].astype(np.float32) * want[..., 3:4].astype(np.float32)).astype(want.dtype)
    src = tmp_path / f"in.{ext}"
    oiio_write(src, want, associated=(ext == "exr"))
    before = src.read_bytes()
    doc = read_document(src)
    assert doc.pixel_format == PixelFormat(dtype, channels, channels in (2, 4))
    out = tmp_path / f"out.{ext}"
    write_document(out, doc)
    assert src.read_bytes() == before  # the input is never modified
    got, got_type, got_channels = oiio_read(out)
    assert (got_type, got_channels) == (dtype, channels)
    if dtype in INT_MAX:
        exact_where_opaque_enough(got, want, channels)
    else:
        rtol = 2e-3 if dtype == "half" else 1e-6
        np.testing.assert_allclose(got.astype(np.float32), want.astype(np.float32), rtol=rtol, atol=1e-3 if dtype == "half" else 1e-7)


def test_half_transparent_16_bit_png_stays_straight(tmp_path):
    """OpenImageIO premultiplies unassociated alpha on read unless told not to."""
    want = np.zeros((4, 5, 4), np.uint16)
    want[...] = (50000, 30000, 10000, 32768)
    want[0, 0] = (65535, 1, 40000, 1)         # nearly transparent: colour must survive too
    src = tmp_path / "half.png"
    src.write_bytes(png_encode(want))          # written by hand: no OpenImageIO assumption
    stored_values, fmt = read_stored(src, Limits())
    assert fmt == PixelFormat("uint16", 4, True)
    np.testing.assert_array_equal(stored_values, want)
    doc = read_document(src)
    px = doc.root.children[0].pixels            # working = premultiplied, once
    np.testing.assert_allclose(px[1, 1], [50000 / 65535 * 32768 / 65535, 30000 / 65535 * 32768 / 65535,
                                          10000 / 65535 * 32768 / 65535, 32768 / 65535], rtol=1e-5)
    out = tmp_path / "out.png"
    write_document(out, doc)
    np.testing.assert_array_equal(png_decode(out.read_bytes()), want)


def test_straight_alpha_survives_8_bit_png_too(tmp_path):
    want = np.zeros((3, 3, 4), np.uint8)
    want[...] = (200, 100, 50, 128)
    src = tmp_path / "a.png"
    src.write_bytes(png_encode(want))
    out = tmp_path / "b.png"
    write_document(out, read_document(src))
    np.testing.assert_array_equal(png_decode(out.read_bytes()), want)


def test_jpeg_round_trip_is_8_bit_rgb_and_close(tmp_path):
    yy, xx = np.mgrid[0:32, 0:48]
    want = np.stack([xx * 5, yy * 7, (xx + yy) * 3], axis=2).clip(0, 255).astype(np.uint8)
    src = tmp_path / "in.jpg"
    oiio_write(src, want)
    first, _, _ = oiio_read(src)
    doc = read_document(src)
    assert doc.pixel_format == PixelFormat("uint8", 3, False)
    out = tmp_path / "out.jpg"
    write_document(out, doc)
    got, dtype, channels = oiio_read(out)
    assert (dtype, channels) == ("uint8", 3)
    assert np.abs(got.astype(int) - first.astype(int)).mean() < 2.0


def test_grey_jpeg_stays_grey(tmp_path):
    want = np.tile(np.arange(0, 250, 10, dtype=np.uint8), (8, 1))[..., None]
    src = tmp_path / "g.jpg"
    oiio_write(src, want)
    doc = read_document(src)
    assert doc.pixel_format == PixelFormat("uint8", 1, False)
    out = tmp_path / "g2.jpg"
    write_document(out, doc)
    assert oiio_read(out)[1:] == ("uint8", 1)


def test_sixteen_bit_png_to_exr_keeps_precision(tmp_path):
    want = stored(6, 7, 3, "uint16")
    src = tmp_path / "in.png"
    oiio_write(src, want)
    out = tmp_path / "out.exr"
    write_document(out, read_document(src))
    got, dtype, channels = oiio_read(out)
    assert (dtype, channels) == ("float", 3)  # half would lose 16-bit steps
    np.testing.assert_array_equal(np.rint(got * 65535).astype(np.uint16), want)


def test_exr_alpha_is_associated_on_write(tmp_path):
    src = tmp_path / "in.png"
    oiio_write(src, np.array([[[65535, 0, 0, 32768]]], np.uint16))
    out = tmp_path / "out.exr"
    write_document(out, read_document(src))
    got, dtype, _ = oiio_read(out)
    assert dtype == "uint16" or dtype == "float"
    np.testing.assert_allclose(got[0, 0], [0.5, 0, 0, 0.5], atol=1e-4)


def test_unreadable_image_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + b"junk" * 10)
    with pytest.raises(PosecoreError, match=r"^cannot read image .*bad\.png: "):
        read_document(bad)


# ----------------------------------------------------------------------------- the CLI

def identity_spec(tmp_path: Path) -> Path:
    """A spec that poses the right half of the bar without moving it."""
    import json
    spec = {"version": 1, "parts": [{
        "name": "bar",
        "selection": [{"op": "add", "polygon": [[60, 20], [115, 20], [115, 60], [60, 60]]}],
        "bones": [[62, 40], [85, 40], [110, 40]],
        "pose": [[62, 40], [85, 40], [110, 40]]}]}
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec))
    return path


def bar(dtype, channels):
    h, w = 80, 120
    top = INT_MAX.get(dtype, 1)
    v = np.zeros((h, w, channels), NP[dtype])
    v[30:50, 20:100, :min(channels, 3)] = np.array([0.8, 0.3, 0.1][:min(channels, 3)]) * top \
        if channels >= 3 else 0.6 * top
    if channels in (2, 4):
        v[..., -1] = 0
        v[30:50, 20:100, -1] = top
        v[28:30, 20:100, -1] = top // 2 if dtype in INT_MAX else 0.5   # a half-transparent edge
        v[28:30, 20:100, 0] = 0.9 * top
    else:
        v[:30] = v[50:] = 0.9 * top   # opaque paper
    return v


@pytest.mark.parametrize("ext,dtype,channels", [("png", "uint16", 4), ("png", "uint8", 2),
                                                 ("tif", "float", 4), ("exr", "half", 3)])
def test_cli_identity_pose_keeps_depth_and_pixels(tmp_path, ext, dtype, channels):
    src = tmp_path / f"in.{ext}"
    want = bar(dtype, channels)
    oiio_write(src, want, associated=(ext == "exr"))
    before = src.read_bytes()
    out = tmp_path / f"out.{ext}"
    run = subprocess.run([sys.executable, "-m", "posecore", "pose", str(src), "-s", str(identity_spec(tmp_path)),
                          "-o", str(out)], capture_output=True, text=True,
                         env={**os.environ, "POSECORE_DEBUG": ""})
    assert run.returncode == 0, run.stderr
    assert src.read_bytes() == before
    got, got_dtype, got_channels = oiio_read(out)
    assert (got_dtype, got_channels) == (dtype, channels)
    # an unmoved part is put back exactly (disjoint-over); allow 1 LSB of float rounding.
    # Colour under zero alpha is invisible and not compared.
    seen = want[..., -1] > 0 if channels in (2, 4) else np.ones(want.shape[:2], bool)
    if dtype in INT_MAX:
        diff = np.abs(got.astype(np.int64) - want.astype(np.int64))
        assert diff[..., -1].max() <= 1
        assert diff[seen].max() <= 1
    else:
        np.testing.assert_allclose(got[seen].astype(np.float32), want[seen].astype(np.float32), atol=2e-3)
    if channels in (2, 4):
        half = want[..., -1] == (INT_MAX[dtype] // 2 if dtype in INT_MAX else 0.5)
        assert half.any() and (got[..., -1][half] == want[..., -1][half]).all()  # still straight, still half
