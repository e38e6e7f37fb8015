"""Malformed OpenRaster files: each is refused by the real command with exit 2 and one clear line.

Every case runs ``posecore pose bad.ora -s spec.json -o out.png`` and checks the
exit status, the exact start of the message, that it is one line without a
traceback, that the input is untouched and that no output was written.  A
control case runs the same command on the well-formed archive the bad ones are
made from.
"""
from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
import warnings
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

from posecore.plugins import registry

from test_formats import png_encode

pytestmark = pytest.mark.needs_format("ora")

W, H = 120, 80
STORED, DEFLATED = zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED


def bar_png() -> bytes:
    px = np.zeros((H, W, 4), np.uint8)
    px[30:50, 20:100] = (200, 80, 20, 255)
    return png_encode(px)


def stack_xml(layer='<layer name="bar" src="data/bar.png" x="0" y="0"/>', w=W, h=H, extra="") -> bytes:
    return (f'<?xml version="1.0" encoding="UTF-8"?>{extra}<image version="0.0.5" w="{w}" h="{h}">'
            f'<stack>{layer}</stack></image>').encode()


def good_members() -> list:
    return [("mimetype", b"image/openraster", STORED), ("stack.xml", stack_xml(), DEFLATED),
            ("data/bar.png", bar_png(), STORED)]


def replace_member(members, name, data=None, compress=None):
    out = []
    for n, d, c in members:
        if n == name:
            if data is None and compress is None:
                continue  # drop it
            out.append((n, d if data is None else data, c if compress is None else compress))
        else:
            out.append((n, d, c))
    return out


def build(path: Path, members) -> Path:
    with warnings.catch_warnings(), zipfile.ZipFile(path, "w") as zf:
        warnings.simplefilter("ignore", UserWarning)  # "Duplicate name" is the point of one case
        for name, data, compress in members:
            zf.writestr(zipfile.ZipInfo(name, (2020, 1, 1, 0, 0, 0)), data, compress_type=compress)
    return path


def corrupt_png() -> bytes:
    data = bytearray(bar_png())
    start = data.index(b"IDAT") + 4
    for i in range(start + 2, min(start + 40, len(data) - 16)):
        data[i] ^= 0x5A  # garble the deflate stream (the CRC is left wrong too)
    return bytes(data)


def huge_header_png(w=100_000, h=100_000) -> bytes:
    data = bytearray(bar_png())
    data[16:24] = struct.pack(">II", w, h)
    crc = zlib.crc32(bytes(data[12:29]))
    data[29:33] = struct.pack(">I", crc)
    return bytes(data)


BILLION_LAUGHS = ('<?xml version="1.0"?><!DOCTYPE image [<!ENTITY a "aaaaaaaaaa">'
                  '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;"><!ENTITY c "&b;&b;&b;&b;&b;&b;&b;&b;&b;&b;">'
                  '<!ENTITY d "&c;&c;&c;&c;&c;&c;&c;&c;&c;&c;">]>'
                  f'<image w="{W}" h="{H}"><stack><layer name="&d;" src="data/bar.png"/></stack></image>').encode()
XXE = ('<?xml version="1.0"?><!DOCTYPE image [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
       f'<image w="{W}" h="{H}"><stack><layer name="&x;" src="data/bar.png"/></stack></image>').encode()


def lying_sizes(path: Path) -> None:
    """A member whose headers claim 100 bytes while it inflates to 5 MB."""
    build(path, good_members() + [("posecore/blob", b"\0" * 5_000_000, DEFLATED)])
    data = bytearray(path.read_bytes())
    with zipfile.ZipFile(path) as zf:
        info = zf.getinfo("posecore/blob")
    # local header: uncompressed size at +22; central directory entry: at +24
    struct.pack_into("<I", data, info.header_offset + 22, 100)
    pos = data.find(b"PK\x01\x02")
    while pos >= 0:
        name_len = struct.unpack_from("<H", data, pos + 28)[0]
        if data[pos + 46:pos + 46 + name_len] == b"posecore/blob":
            struct.pack_into("<I", data, pos + 24, 100)
        pos = data.find(b"PK\x01\x02", pos + 4)
    path.write_bytes(bytes(data))


PREFIX = "posecore: error: cannot read OpenRaster file "

# id -> (how to make the file, expected message after "<path>: ", extra environment)
CASES = {
    "not a zip": (lambda p: p.write_bytes(b"GIF89a this is no zip at all" * 10),
                  "it is not a zip archive", {}),
    "empty file": (lambda p: p.write_bytes(b""), "it is not a zip archive", {}),
    "mimetype missing": (lambda p: build(p, replace_member(good_members(), "mimetype")),
                         "the 'mimetype' entry is missing", {}),
    "mimetype wrong": (lambda p: build(p, replace_member(good_members(), "mimetype", b"image/png")),
                       "its mimetype is 'image/png', not 'image/openraster'", {}),
    "mimetype not first": (lambda p: build(p, good_members()[1:] + good_members()[:1]),
                           "'mimetype' is not the first entry of the archive", {}),
    "stack.xml missing": (lambda p: build(p, replace_member(good_members(), "stack.xml")),
                          "stack.xml is missing", {}),
    "stack.xml malformed": (lambda p: build(p, replace_member(good_members(), "stack.xml", b"<image w='1'><stack>")),
                            "stack.xml is malformed XML (", {}),
    "stack.xml not utf-8": (lambda p: build(p, replace_member(good_members(), "stack.xml", b"\xff\xfe<\x00i\x00")),
                            "stack.xml is malformed", {}),
    "stack.xml wrong root": (lambda p: build(p, replace_member(good_members(), "stack.xml", b"<svg/>")),
                             "stack.xml: the root element is <svg>, expected <image>", {}),
    "stack.xml no root stack": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                                   f'<image w="{W}" h="{H}"/>'.encode())),
                                "stack.xml must hold exactly one root <stack>, found 0", {}),
    "xml entity expansion": (lambda p: build(p, replace_member(good_members(), "stack.xml", BILLION_LAUGHS)),
                             "stack.xml declares XML entities, which are not allowed", {}),
    "xml external entity": (lambda p: build(p, replace_member(good_members(), "stack.xml", XXE)),
                            "stack.xml declares XML entities, which are not allowed", {}),
    "src outside (..)": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                            stack_xml('<layer name="bar" src="../bar.png"/>'))),
                         "layer 'bar': src '../bar.png' points outside the archive", {}),
    "src outside (absolute)": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                                  stack_xml('<layer name="bar" src="/etc/passwd"/>'))),
                               "layer 'bar': src '/etc/passwd' points outside the archive", {}),
    "src outside (drive)": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                               stack_xml('<layer name="bar" src="C:\\x.png"/>'))),
                            "layer 'bar': src 'C:\\\\x.png' points outside the archive", {}),
    "src missing": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                       stack_xml('<layer name="bar" src="data/gone.png"/>'))),
                    "layer 'bar': src 'data/gone.png' is missing from the archive", {}),
    "src attribute missing": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                                 stack_xml('<layer name="bar"/>'))),
                              "stack.xml: layer 'bar' has no 'src' attribute", {}),
    "layer not png": (lambda p: build(p, replace_member(good_members(), "data/bar.png", b"GIF89a" + b"\0" * 64)),
                      "layer 'bar' (data/bar.png) is not a PNG image", {}),
    "corrupt layer png": (lambda p: build(p, replace_member(good_members(), "data/bar.png", corrupt_png())),
                          "layer 'bar' (data/bar.png) is corrupt: ", {}),
    "truncated layer png": (lambda p: build(p, replace_member(good_members(), "data/bar.png", bar_png()[:60])),
                            "layer 'bar' (data/bar.png) is corrupt: ", {}),
    "zip bomb": (lambda p: build(p, good_members() + [("posecore/blob", b"\0" * 30_000_000, DEFLATED)]),
                 "it would inflate to ", {"POSECORE_MAX_ARCHIVE_BYTES": "10000000"}),
    "zip bomb with lying sizes": (lying_sizes, "posecore/blob is corrupt in the archive (", {}),
    "absurd canvas size": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                              stack_xml(w=200_000, h=200_000))),
                           "the canvas is 200000x200000 = 40000000000 pixels, over the pixel cap of ", {}),
    "negative canvas size": (lambda p: build(p, replace_member(good_members(), "stack.xml", stack_xml(w=-5))),
                             f"stack.xml gives the canvas a size of -5x{H}", {}),
    "canvas size not a number": (lambda p: build(p, replace_member(good_members(), "stack.xml", stack_xml(w="big"))),
                                 "stack.xml: <image> has w='big', expected a whole number", {}),
    "absurd layer size": (lambda p: build(p, replace_member(good_members(), "data/bar.png", huge_header_png())),
                          "layer 'bar' (data/bar.png) is 100000x100000 = 10000000000 pixels, over the pixel cap of ", {}),
    "absurd offset": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                         stack_xml('<layer name="bar" src="data/bar.png" x="99999999"/>'))),
                      "stack.xml: layer 'bar' has an absurd x=99999999 (limit +-1048576)", {}),
    "offset not a number": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                               stack_xml('<layer name="bar" src="data/bar.png" y="1.5e3"/>'))),
                            "stack.xml: layer 'bar' has y='1.5e3', expected a whole number", {}),
    "opacity not a number": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                                stack_xml('<layer name="bar" src="data/bar.png" opacity="nan"/>'))),
                             "stack.xml: layer 'bar' has opacity='nan', expected a number in [0, 1]", {}),
    "duplicate entry": (lambda p: build(p, good_members() + [("data/bar.png", bar_png(), STORED)]),
                        "the archive holds 'data/bar.png' twice", {}),
    "nesting too deep": (lambda p: build(p, replace_member(good_members(), "stack.xml",
                                                            stack_xml("<stack>" * 80 + "</stack>" * 80))),
                         "stack.xml: stacks nested deeper than 64", {}),
}


def spec_file(folder: Path) -> Path:
    spec = {"version": 1, "parts": [{
        "name": "right half",
        "selection": [{"op": "add", "polygon": [[58, 25], [110, 25], [110, 55], [58, 55]]}],
        "bones": [[60, 40], [80, 40], [98, 40]],
        "pose": [[60, 40], [76, 52], [86, 68]]}]}
    path = folder / "spec.json"
    path.write_text(json.dumps(spec))
    return path


def pose(folder: Path, src: Path, env=None):
    out = folder / "out.png"
    run = subprocess.run([sys.executable, "-m", "posecore", "pose", str(src), "-s", str(spec_file(folder)),
                          "-o", str(out)], capture_output=True, text=True, timeout=600,
                         env={**os.environ, "POSECORE_DEBUG": "", **(env or {})})
    return run, out


def test_the_well_formed_archive_poses(tmp_path):
    src = build(tmp_path / "good.ora", good_members())
    run, out = pose(tmp_path, src)
    assert run.returncode == 0, run.stderr
    assert out.is_file()


@pytest.mark.parametrize("case", list(CASES))
def test_malformed_ora_is_refused_with_one_clear_line(tmp_path, case):
    make, message, env = CASES[case]
    src = tmp_path / "bad.ora"
    make(src)
    before = src.read_bytes()
    run, out = pose(tmp_path, src, env)
    lines = run.stderr.strip().splitlines()
    assert run.returncode == 2, run.stderr
    assert len(lines) == 1 and "Traceback" not in run.stderr, run.stderr
    assert lines[0].startswith(f"{PREFIX}{src}: {message}"), lines[0]
    assert src.read_bytes() == before
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.ora", "spec.json"]
