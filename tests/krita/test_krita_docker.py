"""The Pose docker's session in the real Krita (Debian's krita 5, kritarunner, offscreen).

No fake ``krita`` module: each test starts Krita, which imports the plugin as installed by
``posecore install krita`` into a throw-away resource folder; the engine runs in posecore's
worker process (the plugin imports no numpy).  The on-canvas GUI is ``test_krita_gui.py``.
"""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from krita_harness import REPO, posecore_cli, venv_site

pytestmark = [pytest.mark.krita, pytest.mark.slow]

SAMPLE = REPO / "posecore" / "samples" / "kid_01.png"
SPEC = REPO / "posecore" / "samples" / "kid_01.pose.json"
DTYPES = {"U8": np.uint8, "U16": np.uint16, "F32": np.float32}
FORMATS = {"U8": "uint8", "U16": "uint16", "F32": "float"}


def _working(raw: bytes, depth, size):
    from posecore.data import PixelFormat
    from posecore.pixels import to_working
    w, h = size
    stored = np.frombuffer(raw, DTYPES[depth]).reshape(h, w, 4)
    if depth in ("U8", "U16"):
        stored = stored[..., [2, 1, 0, 3]]
    return to_working(np.ascontiguousarray(stored), PixelFormat(FORMATS[depth], 4, True))


def test_the_plugin_starts_posecores_worker_without_importing_it(krita):
    res = krita.run("probe", {})
    assert res["krita"].startswith("5."), res
    assert res["error"] == "", res
    from posecore import plugins
    assert res["fills"] == list(plugins.registry().names("hole_fillers"))
    assert res["heavy_before"] == [] and res["heavy_after"] == [], res
    config = json.loads((krita.pykrita / "posecore_krita" / "config.json").read_text())
    assert config["python"] == sys.executable
    assert (krita.pykrita / "posecore_krita" / "posecore_client.py").is_file()
    assert "enable_posecore_krita=true" in (krita.config / "kritarc").read_text()


def test_a_missing_engine_gives_a_message_not_a_traceback(krita):
    res = krita.run("missing_python", {"dir": str(krita.root), "configs": {
        "gone": {"python": str(krita.root / "no-such-env" / "bin" / "python")},
        "none": {},
    }})
    for case in ("gone", "none"):
        got = res[case]
        assert got["ok"] is False, case
        assert "Traceback" not in got["message"] and "posecore install krita" in got["message"], got


def test_install_zip_for_krita_import_python_plugin(tmp_path):
    out = tmp_path / "posecore_krita.zip"
    r = subprocess.run([sys.executable, "-m", "posecore", "install", "krita", "--zip", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "Import Python Plugin from File" in r.stdout
    names = zipfile.ZipFile(out).namelist()
    assert "posecore_krita.desktop" in names  # Krita's importer wants the .desktop at the top
    for name in ("__init__.py", "posecore_client.py", "config.json", "docker.py", "overlay.py"):
        assert f"posecore_krita/{name}" in names, names
    config = json.loads(zipfile.ZipFile(out).read("posecore_krita/config.json"))
    assert config["python"] == sys.executable
    # the plugin's own code imports only the standard library and Qt (any Krita 5 Python, 3.8+)
    for name in names:
        if name.endswith(".py"):
            src = zipfile.ZipFile(out).read(name).decode()
            for heavy in ("import numpy", "import scipy", "from posecore ", "import posecore\n"):
                assert heavy not in src, (name, heavy)
    bad = subprocess.run([sys.executable, "-m", "posecore", "install", "krita", "--zip",
                          str(tmp_path / "no" / "such" / "dir" / "x.zip")], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.startswith("posecore: error:") and "Traceback" not in bad.stderr


def _masks(tmp_path, spec):
    from PIL import Image, ImageDraw
    paths = []
    for i, part in enumerate(spec["parts"]):
        im = Image.new("L", (794, 1123), 0)
        ImageDraw.Draw(im).polygon([tuple(p) for p in part["selection"][0]["polygon"]], fill=255)
        paths.append(tmp_path / f"mask-{i}.png")
        im.save(paths[-1])
    return paths


@pytest.mark.parametrize("depth", ["U8", "U16", "F32"])
def test_pose_both_arms_in_krita_matches_the_cli(krita, depth, tmp_path):
    spec = json.loads(SPEC.read_text())
    masks = _masks(tmp_path, spec)
    out = tmp_path / "out"
    res = krita.run("pose_document", {"depth": depth, "sample": str(SAMPLE), "spec": str(SPEC),
                                      "out": str(out), "masks": [str(m) for m in masks],
                                      "site": venv_site()})
    size = res["size"]
    assert res["modes"] == {p["name"]: p["mode"] for p in spec["parts"]}
    names = [(n, v) for n, v, _ in res["nodes"] if n != "Selection Mask"]
    assert names == [("kid (posed)", True), ("kid", False)], names  # one group above the hidden source
    assert res["source_same"] and {v["depth"] for v in res["layers"].values()} == {depth}
    assert list(res["layers"]) == ["kid (filled)", "kid: left arm", "kid: right arm"]  # bottom first
    # the CLI on the same spec, with the selections Krita had
    cli_spec = {"version": 1, "parts": [
        {"name": p["name"], "mode": res["modes"][p["name"]], "selection": [{"op": "add", "mask": str(m)}],
         "bones": res["bones"][p["name"]], "pose": res["poses"][p["name"]]}
        for p, m in zip(spec["parts"], masks)]}
    (out / "cli-spec.json").write_text(json.dumps(cli_spec))
    r = posecore_cli("pose", str(SAMPLE), "-s", str(out / "cli-spec.json"), "-o", str(out / "cli.png"), cwd=out)
    assert r.returncode == 0, r.stderr
    import posecore
    cli = posecore.read_document(out / "cli.png").composite()
    mine = _working(Path(res["projection"]).read_bytes(), depth, size)
    tolerance = 1.5 / 255 if depth == "U8" else 1 / 255  # Krita's own 8-bit blend rounds once more
    assert np.abs(mine - cli).max() <= tolerance + 1e-6
    source = posecore.read_document(SAMPLE).composite()
    assert (np.abs(cli - source).max(axis=2) > 0.1).sum() > 1000  # the arms really moved
    rev = res["reverted"]
    assert [n[0] for n in rev["nodes"] if n[0] != "Selection Mask"] == ["kid"]
    assert rev["source_visible"] and rev["source_same"]



def test_apply_reads_the_same_windows_on_a_4k_canvas(krita, tmp_path):
    """Only the windows the part needs travel: the same pixels are read on a 1K and a 4K canvas
    (times reported in artifacts/krita/apply-scale.json, not asserted)."""
    from krita_harness import ARTIFACTS
    spec = json.loads(SPEC.read_text())
    mask = _masks(tmp_path, spec)[0]
    res = krita.run("apply_scale", {"sample": str(SAMPLE), "spec": str(SPEC), "mask": str(mask),
                                    "sizes": [1200, 4096], "site": venv_site()})
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    (ARTIFACTS / "apply-scale.json").write_text(json.dumps(res, indent=1))
    small, large = res["1200"], res["4096"]
    assert "Applied" in small["message"] and "Applied" in large["message"], res
    assert small["pixels_read"] == large["pixels_read"] > 0, res
    assert large["pixels_read"] < 0.05 * 4096 * 4096, res  # a window, not the canvas
