"""Resource limits (issue 7): pixel cap, decompressed-size cap for archives, caps on
parts and joints.  Each is configurable through its environment variable and has a
message of its own naming that variable; a value just at the cap works."""
from __future__ import annotations

import copy
import zlib
from pathlib import Path

import numpy as np
import pytest

from posecore import Limits, PosecoreError, load_spec
from posecore.cli import main

from test_bad_input import (GOOD, H, W, bar, bar_pixels, png_bytes, run_cli, snapshot,
                            write_png, write_spec)

ENV_VARS = ("POSECORE_MAX_PIXELS", "POSECORE_MAX_ARCHIVE_BYTES", "POSECORE_MAX_PARTS",
            "POSECORE_MAX_JOINTS")


@pytest.fixture(autouse=True)
def clean_env(monkeypatch):
    for var in ENV_VARS:
        monkeypatch.delenv(var, raising=False)


def pose(d: Path, capsys, src="in.png", out="out.png", spec="spec.json"):
    """In-process CLI run in folder ``d``: (exit code, stderr lines)."""
    import os
    old = os.getcwd()
    os.chdir(d)
    try:
        code = main(["pose", src, "-s", spec, "-o", out])
    finally:
        os.chdir(old)
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, err.splitlines()


def two_part_spec(n_parts=3):
    part = GOOD["parts"][0]
    parts = []
    for i in range(n_parts):
        p = copy.deepcopy(part)
        p["name"] = f"p{i}"
        p["pose"] = copy.deepcopy(p["bones"])  # unmoved: cheap
        parts.append(p)
    return {"version": 1, "parts": parts}


# --------------------------------------------------------------------------- the Limits object

def test_defaults_and_each_variable(monkeypatch):
    import posecore.limits
    # the memory default follows the machine's available memory, which moves between two reads
    monkeypatch.setattr(posecore.limits, "available_memory", lambda: 8 << 30)
    assert Limits.from_env({}) == Limits()
    assert Limits().max_memory == int((8 << 30) * posecore.limits.DEFAULT_MEMORY_SHARE)
    lim = Limits.from_env({"POSECORE_MAX_PIXELS": "10", "POSECORE_MAX_ARCHIVE_BYTES": "20",
                           "POSECORE_MAX_PARTS": "3", "POSECORE_MAX_JOINTS": "4"})
    assert (lim.max_pixels, lim.max_archive_bytes, lim.max_parts, lim.max_joints) == (10, 20, 3, 4)
    assert Limits.from_env({"POSECORE_MAX_PARTS": ""}) == Limits()  # empty = default


@pytest.mark.parametrize("var", ENV_VARS)
@pytest.mark.parametrize("raw, message", [
    ("many", "{var} must be a whole number, got 'many'"),
    ("1.5", "{var} must be a whole number, got '1.5'"),
    ("0", "{var} must be positive, got 0"),
    ("-3", "{var} must be positive, got -3"),
])
def test_bad_limit_values(var, raw, message):
    with pytest.raises(PosecoreError) as exc:
        Limits.from_env({var: raw})
    assert str(exc.value) == message.format(var=var)


# --------------------------------------------------------------------------- pixels

def test_pixel_cap_on_the_input(tmp_path, capsys, monkeypatch):
    bar(tmp_path)
    write_spec(tmp_path, GOOD)
    monkeypatch.setenv("POSECORE_MAX_PIXELS", str(W * H - 1))
    assert pose(tmp_path, capsys) == (2, [
        f"posecore: error: image in.png is {W}x{H} = {W * H} pixels, over the pixel cap of "
        f"{W * H - 1} (set POSECORE_MAX_PIXELS to raise it)"])
    assert not (tmp_path / "out.png").exists()
    monkeypatch.setenv("POSECORE_MAX_PIXELS", str(W * H))  # at the cap: fine
    assert pose(tmp_path, capsys) == (0, [])
    assert (tmp_path / "out.png").is_file()


def test_pixel_cap_on_other_formats(tmp_path, capsys, monkeypatch):
    """Formats whose header posecore does not parse itself: the cap applies right after opening."""
    import OpenImageIO as oiio
    a = bar_pixels()
    out = oiio.ImageOutput.create(str(tmp_path / "in.tif"))
    spec = oiio.ImageSpec(W, H, 4, "uint8")
    spec.alpha_channel = 3
    assert out.open(str(tmp_path / "in.tif"), spec) and out.write_image(a)
    out.close()
    write_spec(tmp_path, GOOD)
    monkeypatch.setenv("POSECORE_MAX_PIXELS", "1000")
    assert pose(tmp_path, capsys, src="in.tif") == (2, [
        f"posecore: error: image in.tif is {W}x{H} = {W * H} pixels, over the pixel cap of 1000 "
        f"(set POSECORE_MAX_PIXELS to raise it)"])


def test_pixel_cap_on_a_mask(tmp_path, capsys, monkeypatch):
    bar(tmp_path)
    write_png(tmp_path / "mask.png", np.full((H, W, 1), 255, np.uint8))
    spec = copy.deepcopy(GOOD)
    spec["parts"][0]["selection"] = [{"op": "add", "mask": "mask.png"}]
    write_spec(tmp_path, spec)
    monkeypatch.chdir(tmp_path)
    # the input is read with the same cap, so give the mask alone a bigger header
    big = png_bytes(4000, 4000, zlib.compress(b"\x00" * 10), colour=0)
    (tmp_path / "mask.png").write_bytes(big)
    monkeypatch.setenv("POSECORE_MAX_PIXELS", "1000000")
    code = main(["pose", "in.png", "-s", "spec.json", "-o", "out.png"])
    err = capsys.readouterr().err
    assert (code, err) == (2, "posecore: error: spec parts[0].selection[0].mask: image mask.png is 4000x4000 = 16000000 pixels, over "
                              "the pixel cap of 1000000 (set POSECORE_MAX_PIXELS to raise it)\n")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["in.png", "mask.png", "spec.json"]


def test_huge_header_refused_before_any_allocation(tmp_path):
    """A 100-byte PNG claiming 100000x100000 (40 GB of RGBA): refused by the cap, quickly
    and without trying to allocate (an allocation would end in 'out of memory' instead)."""
    (tmp_path / "in.png").write_bytes(png_bytes(100_000, 100_000, zlib.compress(b"\x00" * 64)))
    write_spec(tmp_path, GOOD)
    before = snapshot(tmp_path)
    proc = run_cli(["pose", "in.png", "-s", "spec.json", "-o", "out.png"], tmp_path,
                   timeout=60)
    assert proc.returncode == 2
    assert proc.stderr == ("posecore: error: image in.png is 100000x100000 = 10000000000 pixels, "
                           "over the pixel cap of 100000000 (set POSECORE_MAX_PIXELS to raise it)\n")
    assert snapshot(tmp_path) == before


def test_huge_header_with_the_cap_raised_still_fails_cleanly(tmp_path):
    """Raised past the decoder's own sanity limit (pixel cap and memory budget), the lie in the
    header is still caught: one line."""
    (tmp_path / "in.png").write_bytes(png_bytes(100_000, 100_000, zlib.compress(b"\x00" * 64)))
    write_spec(tmp_path, GOOD)
    proc = run_cli(["pose", "in.png", "-s", "spec.json", "-o", "out.png"], tmp_path,
                   {"POSECORE_MAX_PIXELS": str(10**11), "POSECORE_MAX_MEMORY": str(10**16)}, timeout=60)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1
    assert proc.stderr.startswith("posecore: error: cannot read image in.png: "), proc.stderr


# --------------------------------------------------------------------------- parts and joints

def test_parts_cap(tmp_path, capsys, monkeypatch):
    bar(tmp_path)
    write_spec(tmp_path, two_part_spec(3))
    monkeypatch.setenv("POSECORE_MAX_PARTS", "2")
    assert pose(tmp_path, capsys) == (2, [
        "posecore: error: spec parts: 3 parts, over the cap of 2 (set POSECORE_MAX_PARTS to raise it)"])
    monkeypatch.setenv("POSECORE_MAX_PARTS", "3")
    assert pose(tmp_path, capsys) == (0, [])


def test_parts_cap_default():
    spec = two_part_spec(1)
    spec["parts"] = spec["parts"] * 65
    with pytest.raises(PosecoreError) as exc:
        load_spec(spec, limits=Limits())
    assert str(exc.value) == "spec parts: 65 parts, over the cap of 64 (set POSECORE_MAX_PARTS to raise it)"
    spec["parts"] = spec["parts"][:64]
    assert len(load_spec(spec, limits=Limits()).parts) == 64


def test_joints_cap(tmp_path, capsys, monkeypatch):
    bar(tmp_path)
    spec = copy.deepcopy(GOOD)
    spec["parts"][0]["bones"] = [[62, 40], [74, 40], [86, 40], [98, 40]]
    spec["parts"][0]["pose"] = [[62, 40], [74, 42], [86, 44], [98, 46]]
    write_spec(tmp_path, spec)
    monkeypatch.setenv("POSECORE_MAX_JOINTS", "3")
    assert pose(tmp_path, capsys) == (2, [
        "posecore: error: spec parts[0].bones: 4 joints, over the cap of 3 (set POSECORE_MAX_JOINTS to raise it)"])
    monkeypatch.setenv("POSECORE_MAX_JOINTS", "4")
    assert pose(tmp_path, capsys) == (0, [])


def test_joints_cap_default():
    spec = copy.deepcopy(GOOD)
    chain = [[10 + i, 40 + (i % 2)] for i in range(65)]
    spec["parts"][0]["bones"] = chain
    spec["parts"][0]["pose"] = chain
    with pytest.raises(PosecoreError) as exc:
        load_spec(spec, limits=Limits())
    assert str(exc.value) == ("spec parts[0].bones: 65 joints, over the cap of 64 "
                              "(set POSECORE_MAX_JOINTS to raise it)")


# --------------------------------------------------------------------------- archives

def write_ora(path: Path):
    import posecore
    from posecore.data import PixelFormat
    from posecore.document import Document
    doc = Document.single(bar_pixels().astype(np.float32) / 255, PixelFormat("uint8", 4, True), "ink")
    posecore.write_document(path, doc)


@pytest.mark.needs_format("ora")
def test_archive_cap(tmp_path, capsys, monkeypatch):
    import zipfile
    write_ora(tmp_path / "in.ora")
    write_spec(tmp_path, GOOD)
    total = sum(i.file_size for i in zipfile.ZipFile(tmp_path / "in.ora").infolist())
    monkeypatch.setenv("POSECORE_MAX_ARCHIVE_BYTES", str(total - 1))
    assert pose(tmp_path, capsys, src="in.ora") == (2, [
        f"posecore: error: cannot read OpenRaster file in.ora: it would inflate to {total} bytes, over "
        f"the decompressed size cap of {total - 1} bytes (zip bomb?; set POSECORE_MAX_ARCHIVE_BYTES to "
        f"raise it)"])
    monkeypatch.setenv("POSECORE_MAX_ARCHIVE_BYTES", str(total))
    assert pose(tmp_path, capsys, src="in.ora") == (0, [])


@pytest.mark.needs_format("ora")
def test_archive_zip_bomb(tmp_path, capsys):
    """A 10 MB layer of zeros squeezed into a few kB, under a 1 MB cap."""
    import zipfile
    write_ora(tmp_path / "small.ora")
    src = zipfile.ZipFile(tmp_path / "small.ora")
    with zipfile.ZipFile(tmp_path / "in.ora", "w") as zf:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "data/layer0000.png":
                data += b"\x00" * 10_000_000  # trailing junk after IEND, compresses to nothing
            zf.writestr(info.filename, data,
                        zipfile.ZIP_STORED if info.filename == "mimetype" else zipfile.ZIP_DEFLATED)
    assert (tmp_path / "in.ora").stat().st_size < 100_000
    write_spec(tmp_path, GOOD)
    proc = run_cli(["pose", "in.ora", "-s", "spec.json", "-o", "out.png"], tmp_path,
                   {"POSECORE_MAX_ARCHIVE_BYTES": "1000000"})
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith("posecore: error: cannot read OpenRaster file in.ora: it would inflate to ")
    assert proc.stderr.endswith("over the decompressed size cap of 1000000 bytes (zip bomb?; set "
                                "POSECORE_MAX_ARCHIVE_BYTES to raise it)\n")


def test_each_limit_has_its_own_message(tmp_path, capsys, monkeypatch):
    """The four caps are told apart by their messages: each names its own variable."""
    messages = []
    for limits, spec in [
        (Limits(max_parts=1), two_part_spec(2)),
        (Limits(max_joints=2), GOOD),
    ]:
        with pytest.raises(PosecoreError) as exc:
            load_spec(spec, limits=limits)
        messages.append(str(exc.value))
    with pytest.raises(PosecoreError) as exc:
        Limits(max_pixels=10).check_pixels(W, H)
    messages.append(str(exc.value))
    variables = ["POSECORE_MAX_PARTS", "POSECORE_MAX_JOINTS", "POSECORE_MAX_PIXELS"]
    for message, var in zip(messages, variables):
        assert var in message
        assert all(other not in message for other in variables if other != var)
    assert len(set(messages)) == 3
