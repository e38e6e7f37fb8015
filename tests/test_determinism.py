"""Determinism (issue 7): the same input and spec give byte-identical output, twice in one
run and across processes (with different hash seeds)."""
from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import pytest

from posecore.cli import main

from helpers import require
from test_bad_input import GOOD, bar, run_cli, write_spec

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "posecore" / "samples"


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def require_ora() -> None:
    """Skip without the ORA plugin; fail under CI (see conftest.py)."""
    from posecore.plugins import registry
    if "ora" not in registry().families["image_formats"]:
        require("the 'ora' image format (plugins/ora) is not registered")


def bar_case(d: Path, fill: str):
    bar(d)
    spec = json.loads(json.dumps(GOOD))
    spec["fill"] = fill
    write_spec(d, spec)
    return "in.png", "spec.json"


def sample_case(d: Path, fill: str = "auto"):
    shutil.copy(SAMPLES / "man_01.png", d / "in.png")
    spec = json.loads((SAMPLES / "man_01.pose.json").read_text())
    spec["fill"] = fill
    write_spec(d, spec)
    return "in.png", "spec.json"


def run_in_process(d: Path, src, spec, out, monkeypatch, capsys) -> str:
    monkeypatch.chdir(d)
    code = main(["pose", src, "-s", spec, "-o", out])
    err = capsys.readouterr().err
    assert code == 0, err
    assert "Traceback" not in err
    return digest(d / out)


@pytest.mark.parametrize("fill", ["auto", "diffusion", "exemplar", "none"])
def test_twice_in_one_run(tmp_path, monkeypatch, capsys, fill):
    src, spec = bar_case(tmp_path, fill)
    a = run_in_process(tmp_path, src, spec, "a.png", monkeypatch, capsys)
    b = run_in_process(tmp_path, src, spec, "b.png", monkeypatch, capsys)
    assert a == b
    assert a != digest(tmp_path / "in.png")  # it posed something


@pytest.mark.parametrize("ext", ["png", "exr", "tif", "jpg"])
def test_no_clock_in_the_output(tmp_path, ext):
    """Nothing time-dependent is written: flat outputs carry no DateTime stamp.

    (Two runs in the same second would hide a stamp from a byte comparison, so this
    looks for it directly.)"""
    import OpenImageIO as oiio
    import posecore
    from posecore.data import PixelFormat
    from posecore.document import Document
    from test_bad_input import bar_pixels
    doc = Document.single(bar_pixels().astype("float32") / 255, PixelFormat("uint8", 4, True))
    posecore.write_document(tmp_path / f"out.{ext}", doc)
    inp = oiio.ImageInput.open(str(tmp_path / f"out.{ext}"))
    stamp = inp.spec().getattribute("DateTime")
    inp.close()
    assert stamp is None, stamp


@pytest.mark.parametrize("ext", ["png", "jpg", "ora"])
def test_sample_twice_in_one_run(tmp_path, monkeypatch, capsys, ext):
    if ext == "ora":
        require_ora()
    src, spec = sample_case(tmp_path)
    a = run_in_process(tmp_path, src, spec, f"a.{ext}", monkeypatch, capsys)
    b = run_in_process(tmp_path, src, spec, f"b.{ext}", monkeypatch, capsys)
    assert a == b


@pytest.mark.parametrize("ext", ["png", "ora"])
def test_across_processes(tmp_path, ext):
    """Fresh processes with different hash seeds, and one run from another folder with
    absolute paths: one result."""
    if ext == "ora":
        require_ora()
    src, spec = sample_case(tmp_path, fill="exemplar")
    digests = []
    for seed in ("1", "987654"):
        out = f"p{seed}.{ext}"
        proc = run_cli(["pose", src, "-s", spec, "-o", out], tmp_path, {"PYTHONHASHSEED": seed})
        assert proc.returncode == 0, proc.stderr
        assert "Traceback" not in proc.stderr
        digests.append(digest(tmp_path / out))
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    proc = run_cli(["pose", str(tmp_path / src), "-s", str(tmp_path / spec), "-o",
                    str(elsewhere / f"out.{ext}")], elsewhere)
    assert proc.returncode == 0, proc.stderr
    digests.append(digest(elsewhere / f"out.{ext}"))
    assert len(set(digests)) == 1, digests


def test_layered_input_round_trip_is_deterministic(tmp_path, monkeypatch, capsys):
    """Posing a posecore .ora output again (it carries the rig) is deterministic too."""
    require_ora()
    src, spec = bar_case(tmp_path, "auto")
    run_in_process(tmp_path, src, spec, "first.ora", monkeypatch, capsys)
    a = run_in_process(tmp_path, "first.ora", spec, "a.ora", monkeypatch, capsys)
    b = run_in_process(tmp_path, "first.ora", spec, "b.ora", monkeypatch, capsys)
    assert a == b
