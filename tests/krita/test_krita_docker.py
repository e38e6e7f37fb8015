"""The Pose docker in the real Krita (Debian's krita 5, kritarunner, offscreen).

No fake ``krita`` module here: each test starts Krita, which imports the plugin as installed
by ``posecore install krita`` into a throw-away resource folder.
"""
from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from krita_harness import REPO, posecore_cli, venv_site

pytestmark = [pytest.mark.krita, pytest.mark.slow]

SAMPLE = REPO / "posecore" / "samples" / "kid_01.png"
SPEC = REPO / "posecore" / "samples" / "kid_01.pose.json"
DTYPES = {"U8": np.uint8, "U16": np.uint16, "F32": np.float32}
FORMATS = {"U8": "uint8", "U16": "uint16", "F32": "float"}


def _working(stored, depth):
    from posecore.data import PixelFormat
    from posecore.pixels import to_working
    return to_working(stored, PixelFormat(FORMATS[depth], 4, True))


def test_kritarunner_runs_the_installed_plugin_with_posecore(krita):
    res = krita.run("probe", {})
    assert res["krita"].startswith("5."), res
    assert res["python"].startswith(f"{sys.version_info[0]}.{sys.version_info[1]}."), res
    assert res["posecore_ok"], res["message"]
    config = json.loads((krita.pykrita / "posecore_krita" / "config.json").read_text())
    assert venv_site() in config["site_packages"]
    assert (krita.pykrita / "posecore_krita.desktop").is_file()
    assert "enable_posecore_krita=true" in (krita.config / "kritarc").read_text()


def test_missing_dependencies_show_a_message_not_a_traceback(krita, artifacts):
    res = krita.run("missing_dependencies", {"dir": str(krita.root), "configs": {
        "missing": {"python_version": f"{sys.version_info[0]}.{sys.version_info[1]}",
                    "site_packages": [str(krita.root / "no-such-env")]},
        "other_python": {"python_version": "3.9", "site_packages": [venv_site()]},
    }})
    for case, got in res.items():
        if case == "ok":
            continue
        assert got["ok"] is False, case
        assert not got["has_canvas"], case
        text = got["message"]
        assert "Traceback" not in text and "posecore install krita" in text, (case, text)
        shutil.copy(got["shot"], artifacts / f"missing-{case}.png")
    assert "numpy" in res["missing"]["message"] or "posecore" in res["missing"]["message"]
    assert "3.9" in res["other_python"]["message"]


@pytest.mark.parametrize("depth", ["U8", "U16", "F32"])
def test_pose_both_arms_in_krita_matches_the_cli(krita, artifacts, depth, tmp_path):
    out = tmp_path / "out"
    shot = artifacts / f"docker-{depth}.png"
    res = krita.run("pose_document", {"depth": depth, "sample": str(SAMPLE), "spec": str(SPEC),
                                      "out": str(out), "screenshot": str(shot)})
    assert res["depth"] == depth

    # the docker built both rigs and showed cages and a preview
    assert res["parts_top_first"] == ["right arm", "left arm"]
    assert all(n and n >= 8 for n in res["cages"]), res["cages"]
    assert res["preview"]
    assert shot.stat().st_size > 10_000
    # FK: the dragged bone turned about its parent, carrying the chain rigidly
    assert res["fk"]["moved"] > 20 and res["fk"]["max_error"] < 1e-6, res["fk"]
    ik = res["ik"]  # Shift-drag: 2-bone IK
    assert ik["root"] < 1e-9 and ik["tip_error"] < 1e-6 and ik["length_error"] < 1e-6, ik
    assert ik["elbow_moved"] > 0.5, ik
    # the fill strategies come from posecore's registry
    from posecore import plugins
    assert res["fills"] == list(plugins.registry().names("hole_fillers"))

    # new layers above the source, source hidden and bit-identical
    names = [(n, v) for n, v, _ in res["nodes_after"] if n != "Selection Mask"]
    assert names == [("right arm", True), ("left arm", True), ("kid (filled)", True), ("kid", False)], names
    assert res["source_same"] and not res["source_visible"]
    assert res["progress_last"] == [1.0, "done"]  # posecore's progress reached the docker
    assert {v["depth"] for v in res["layers"].values()} == {depth}

    # the same spec through the CLI
    spec = json.loads((out / "spec.json").read_text())
    assert [p["name"] for p in spec["parts"]] == ["left arm", "right arm"]
    expected_spec = json.loads(SPEC.read_text())
    for got, want in zip(spec["parts"], expected_spec["parts"]):
        assert got["mode"] == want["mode"]
        assert np.allclose(got["bones"], want["bones"], atol=1e-6)
        assert np.allclose(got["pose"], want["pose"], atol=1e-6)
    cli_png = out / "cli.png"
    r = posecore_cli("pose", str(SAMPLE), "-s", str(out / "spec.json"), "-o", str(cli_png), cwd=out)
    assert r.returncode == 0, r.stderr
    import posecore
    cli = posecore.read_document(cli_png).composite()
    krita_composite = _working(np.load(res["projection"]), depth)
    # Krita flattens the stored layers itself: at 8 bits each layer was rounded (<= 0.5/255)
    # and Krita's own 8-bit blend rounds once more, so its composite may be 1.5/255 off the
    # CLI's float composite; the layers themselves are held to 1/255 below
    tolerance = 1.5 / 255 if depth == "U8" else 1 / 255
    assert np.abs(krita_composite - cli).max() <= tolerance + 1e-6
    # the result moved the arms (not an unposed copy)
    source = posecore.read_document(SAMPLE).composite()
    assert (np.abs(cli - source).max(axis=2) > 0.1).sum() > 1000

    # layer by layer, against the CLI's layered output when its ORA writer keeps layers
    cli_ora = out / "cli.ora"
    r = posecore_cli("pose", str(SAMPLE), "-s", str(out / "spec.json"), "-o", str(cli_ora), cwd=out)
    assert r.returncode == 0, r.stderr
    layered = posecore.read_document(cli_ora)
    compared = 0
    for name, info in res["layers"].items():
        ref = layered.find_layer(name)
        if ref is None and name.endswith(" (filled)"):  # named after the source layer: kid vs the file's
            ref = next((l for l, *_ in layered.layers() if l.name.endswith(" (filled)")), None)
        if ref is None:
            continue
        mine = _working(np.load(info["path"]), depth)
        theirs = layered.canvas_pixels(ref)
        assert np.abs(mine - theirs).max() <= 1 / 255 + 1e-6, name
        compared += 1
    if len(list(layered.layers())) > 1:
        assert compared == 3, "the CLI's layered output lacks some of the docker's layers"

    # the rig survived closing the docker, re-applied to the same pixels, replacing the layers
    assert all(res["restored_same"].values()), res["restored_same"]
    assert res["restored_ready"]
    assert res["reapply"]["ids"] == 3
    again = [(n, v) for n, v, _ in res["reapply"]["nodes"] if n != "Selection Mask"]
    assert again == names
    assert all(res["reapply_same"].values()), res["reapply_same"]
    # Revert removes exactly the new layers and shows the untouched source
    rev = res["reverted"]
    assert [n for n in rev["nodes"] if n[0] != "Selection Mask"] == \
        [n for n in res["nodes_before"] if n[0] != "Selection Mask"], rev
    assert rev["source_visible"] and rev["source_same"]
    if depth == "U8":
        docs = REPO / "docs"
        if docs.is_dir():
            shutil.copy(shot, docs / "krita-docker.png")
