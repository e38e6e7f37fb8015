"""Fuzzing PSD input (issue 15): mutated PSDs through ``posecore pose x.psd`` (in process).

Mutations start from two valid files — one posecore wrote (groups, blend modes, a
rig resource) and one written by hand — and change bytes (flips, cuts, insertions)
or fields that matter (header sizes, depth, channel counts, colour mode, layer
rectangles, 0x0 layers as adjustment and empty layers have, channel lengths and
compression).  Every run must exit 0 with an image of the file's size, or 2 with
exactly one ``posecore: error:`` line; the input is never modified and no stray file
is left.  Runs keep the default pixel cap and use a small memory budget
(``POSECORE_MAX_MEMORY``), so a mutated size claim is refused by the budget from the
header, as a user's would be.  A few mutations also go through a real ``posecore``
process, with its peak memory measured.
"""
from __future__ import annotations

import json
import os
import struct
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import posecore
from posecore.data import PixelFormat
from posecore.document import Document, Group, Layer
from posecore.plugins import registry

from psd_samples import psd_encode
from test_fuzz import COUNTS, assert_both_outcomes, count, fuzz, fuzz_report, run_main  # noqa: F401

pytestmark = pytest.mark.skipif("psd" not in registry().families["image_formats"] and not os.environ.get("CI"),
                                reason="the 'psd' image format (plugins/psd) is not registered")
FW, FH = 64, 48
BUDGET = 256 * 1024 * 1024  # the memory budget of the fuzzed runs
NAME = "PSD files (mutated)"
SPEC = {"version": 1, "parts": [{
    "name": "bar", "layer": "ink",
    "selection": [{"op": "add", "polygon": [[30, 14], [58, 14], [58, 34], [30, 34]]}],
    "bones": [[32, 24], [43, 24], [54, 24]], "pose": [[32, 24], [42, 28], [50, 34]]}]}


def working(values):
    v = values.astype(np.float32) / 255
    v[..., :3] *= v[..., 3:4]
    return v


@pytest.fixture(scope="module")
def psd_bases(tmp_path_factory) -> dict:
    d = tmp_path_factory.mktemp("psd")
    ink = np.zeros((FH, FW, 4), np.uint8)
    ink[18:30, 10:56] = (200, 80, 30, 255)
    paper = np.full((FH, FW, 4), 255, np.uint8)
    tone = np.zeros((10, 12, 4), np.uint8)
    tone[...] = (20, 90, 200, 150)
    doc = Document(FW, FH, Group(children=(
        Group("figure", (Layer("ink", working(ink)), Layer("tone", working(tone), 3, 4, composite_op="svg:multiply")),
              isolation="auto"),
        Layer("paper", working(paper)))), PixelFormat("uint8", 4, True),
        attachments={"posecore/note.txt": b"hello"})
    posecore.write_document(d / "posecore.psd", doc)
    hand = psd_encode(FW, FH, paper, [("paper", 0, 0, paper), ("ink", 0, 0, ink), ("tone", 3, 4, tone)],
                      blend={"tone": b"scrn"}, opacity={"tone": 128})
    return {"folder": d, "blobs": [(d / "posecore.psd").read_bytes(), hand]}


def layer_records(data: bytes):
    """Offsets of the layer records' rectangles and channel tables (best effort, for mutations)."""
    out = []
    pos = 26
    for _ in range(2):  # colour mode data, image resources
        if pos + 4 > len(data):
            return out
        pos += 4 + struct.unpack(">I", data[pos:pos + 4])[0]
    pos += 8  # section length, layer info length
    if pos + 2 > len(data):
        return out
    count_ = abs(struct.unpack(">h", data[pos:pos + 2])[0])
    pos += 2
    for _ in range(count_):
        if pos + 18 > len(data):
            break
        n = struct.unpack(">H", data[pos + 16:pos + 18])[0]
        out.append((pos, pos + 18, n))
        pos += 18 + 6 * n + 12
        if pos + 4 > len(data):
            break
        pos += 4 + struct.unpack(">I", data[pos:pos + 4])[0]
    return out


@st.composite
def psd_mutations(draw, bases):
    data = bytearray(draw(st.sampled_from(bases["blobs"])))
    kind = draw(st.sampled_from(["bytes", "header", "record", "record", "channels", "empty"]))
    big = st.integers(-2**31, 2**31 - 1)
    if kind == "header":
        field = draw(st.sampled_from([(4, "H"), (12, "H"), (14, "I"), (18, "I"), (22, "H"), (24, "H")]))
        value = draw(st.integers(0, 2**16 - 1) if field[1] == "H" else
                     st.integers(0, 2**32 - 1) | st.integers(0, 5000))
        data[field[0]:field[0] + struct.calcsize(field[1])] = struct.pack(">" + field[1], value)
        return bytes(data)
    records = layer_records(bytes(data))
    if kind == "empty" and records:  # a 0x0 record (its channel data left as it was)
        rect, _, _ = draw(st.sampled_from(records))
        y, x = draw(st.integers(-50, 100)), draw(st.integers(-50, 100))
        data[rect:rect + 16] = struct.pack(">iiii", y, x, y, x)
        return bytes(data)
    if kind in ("record", "channels") and records:
        rect, table, n = draw(st.sampled_from(records))
        if kind == "record":
            i = draw(st.integers(0, 3))
            value = draw(big | st.integers(-100, 200))
            data[rect + 4 * i:rect + 4 * i + 4] = struct.pack(">i", value)
        elif n:
            k = draw(st.integers(0, n - 1))
            if draw(st.booleans()):
                data[table + 6 * k:table + 6 * k + 2] = struct.pack(">h", draw(st.integers(-5, 60)))
            else:
                data[table + 6 * k + 2:table + 6 * k + 6] = struct.pack(">I", draw(st.integers(0, 2**32 - 1)))
        return bytes(data)
    for _ in range(draw(st.integers(1, 6))):
        how = draw(st.sampled_from(["flip", "truncate", "insert", "compression"]))
        pos = draw(st.integers(0, len(data) - 1))
        if how == "flip":
            data[pos] ^= draw(st.integers(1, 255))
        elif how == "truncate":
            del data[pos:]
            if not data:
                break
        elif how == "compression" and pos + 2 <= len(data):
            data[pos:pos + 2] = struct.pack(">H", draw(st.integers(0, 4)))
        else:
            data[pos:pos] = draw(st.binary(min_size=1, max_size=8))
    return bytes(data)


@fuzz(400)
@given(data=st.data())
def test_mutated_psd_files(data, psd_bases, capfd, monkeypatch):
    monkeypatch.setenv("POSECORE_MAX_MEMORY", str(BUDGET))
    monkeypatch.setenv("POSECORE_MAX_ARCHIVE_BYTES", "20000000")
    blob = data.draw(psd_mutations(psd_bases))
    with tempfile.TemporaryDirectory(dir=psd_bases["folder"]) as t:
        d = Path(t)
        (d / "in.psd").write_bytes(blob)
        (d / "spec.json").write_text(json.dumps(SPEC))
        code, _ = run_main(["pose", str(d / "in.psd"), "-s", str(d / "spec.json"), "-o", str(d / "out.png")], capfd)
        assert (d / "in.psd").read_bytes() == blob
        assert sorted(p.name for p in d.iterdir()) == sorted(
            ["in.psd", "spec.json"] + (["out.png"] if code == 0 else []))
        if code == 0:
            import OpenImageIO as oiio
            inp = oiio.ImageInput.open(str(d / "out.png"))
            doc = posecore.read_document(d / "in.psd")
            assert (inp.spec().width, inp.spec().height) == (doc.width, doc.height)
            inp.close()
    count(NAME, code == 0)


def test_psd_bases_work(psd_bases, capfd, tmp_path):
    """The unmutated files pose (so the mutations start from something accepted)."""
    (tmp_path / "spec.json").write_text(json.dumps(SPEC))
    for i, blob in enumerate(psd_bases["blobs"]):
        (tmp_path / f"in{i}.psd").write_bytes(blob)
        code, lines = run_main(["pose", str(tmp_path / f"in{i}.psd"), "-s", str(tmp_path / "spec.json"),
                                "-o", str(tmp_path / f"out{i}.psd")], capfd)
        assert code == 0 and lines == []


def test_psd_cases_ran():
    if COUNTS[NAME]["run"] == 0:
        pytest.skip("run together with test_mutated_psd_files")
    assert_both_outcomes(NAME, 200)


@fuzz(8)
@given(data=st.data())
def test_mutated_psd_through_a_real_process(data, psd_bases):
    """A few through the command in a fresh process: one line, and the peak memory of a
    refusal stays small (the header is refused before the numerical stack loads)."""
    from test_reliability import peak_of_cli
    blob = data.draw(psd_mutations(psd_bases))
    with tempfile.TemporaryDirectory(dir=psd_bases["folder"]) as t:
        d = Path(t)
        (d / "in.psd").write_bytes(blob)
        (d / "spec.json").write_text(json.dumps(SPEC))
        rc, err, peak = peak_of_cli(["pose", "in.psd", "-s", "spec.json", "-o", "out.png"], d,
                                    {"POSECORE_MAX_MEMORY": str(BUDGET)})
        assert "Traceback" not in err and rc in (0, 2), err
        if rc == 2:
            assert err.count("\n") == 1 and err.startswith("posecore: error: "), err
            assert not (d / "out.png").exists()
        assert (d / "in.psd").read_bytes() == blob
        assert peak <= BUDGET // (1024 * 1024) + 300, f"peak {peak} MB"
    count(NAME + " (subprocess)", rc == 0)
