"""The command line: pose, demo, plugins; one-line errors; inputs untouched; depth kept."""
import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from helpers import SAMPLES


def posecore(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "posecore", *map(str, args)], capture_output=True,
                          text=True, cwd=cwd, env={**os.environ, "POSECORE_DEBUG": ""})


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_pose_writes_the_output_and_leaves_the_input_alone(tmp_path):
    src = SAMPLES / "man_01.png"
    before = digest(src)
    out = tmp_path / "out.png"
    run = posecore("pose", src, "-s", SAMPLES / "man_01.pose.json", "-o", out)
    assert run.returncode == 0, run.stderr
    assert "Traceback" not in run.stderr
    assert digest(src) == before
    assert out.is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["out.png"]  # no temp files left behind


def test_sixteen_bit_input_gives_sixteen_bit_output(tmp_path):
    img = oiio.ImageInput.open(str(SAMPLES / "man_01.png"))
    pixels = img.read_image("uint8"); img.close()
    src = tmp_path / "in16.png"
    o = oiio.ImageOutput.create(str(src))
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], 4, "uint16")
    spec.attribute("oiio:UnassociatedAlpha", 1)
    o.open(str(src), spec); o.write_image(pixels.astype(np.uint16) * 257); o.close()
    out = tmp_path / "out16.png"
    run = posecore("pose", src, "-s", SAMPLES / "man_01.pose.json", "-o", out)
    assert run.returncode == 0, run.stderr
    check = oiio.ImageInput.open(str(out))
    assert str(check.spec().format) == "uint16" and check.spec().nchannels == 4
    check.close()


def test_demo_writes_its_pictures(tmp_path):
    run = posecore("demo", "-o", tmp_path / "demo")
    assert run.returncode == 0, run.stderr
    for name in ("before.png", "after.png", "cage.png", "weights.png"):
        assert (tmp_path / "demo" / name).stat().st_size > 10_000


def test_plugins_lists_every_family_with_its_plugin():
    run = posecore("plugins")
    assert run.returncode == 0
    for family in ("selection sources", "cage generators", "weight solvers", "warpers",
                   "hole fillers", "image formats"):
        assert f"{family}:" in run.stdout
    assert "harmonic-grid" in run.stdout and "solvers" in run.stdout


def test_bad_spec_is_one_line_exit_2(tmp_path):
    spec = json.loads((SAMPLES / "man_01.pose.json").read_text())
    spec["parts"][0]["pose"] = spec["parts"][0]["pose"][:2]
    (tmp_path / "bad.json").write_text(json.dumps(spec))
    run = posecore("pose", SAMPLES / "man_01.png", "-s", tmp_path / "bad.json", "-o", tmp_path / "o.png")
    assert run.returncode == 2
    assert run.stderr == "posecore: error: spec parts[0].pose: 2 joints, but bones has 4\n"
    assert not (tmp_path / "o.png").exists()


def test_missing_input_and_usage_errors_are_one_line(tmp_path):
    for args in (("pose", tmp_path / "nope.png", "-s", SAMPLES / "man_01.pose.json", "-o", tmp_path / "o.png"),
                 ("pose", SAMPLES / "man_01.png"),
                 ("frobnicate",)):
        run = posecore(*args)
        assert run.returncode == 2, args
        lines = run.stderr.splitlines()
        assert len(lines) == 1 and lines[0].startswith("posecore: error: "), run.stderr


@pytest.mark.parametrize("how", ["module", "command"])
def test_a_reader_that_went_away_gets_no_error(how):
    """``posecore plugins | head -1`` after head has quit: no message, no traceback, the exit
    status of a command ended by SIGPIPE (not an internal error's 1)."""
    import shutil
    read, write = os.pipe()
    os.close(read)  # the reader is gone before anything is written
    command = shutil.which("posecore", path=str(Path(sys.executable).parent))
    argv = [sys.executable, "-m", "posecore"] if how == "module" or command is None else [command]
    try:
        proc = subprocess.run(argv + ["plugins"], stdout=write, stderr=subprocess.PIPE, text=True,
                              timeout=120)
    finally:
        os.close(write)
    assert proc.stderr == ""
    assert proc.returncode == 141
