"""The GIMP 3 plug-in (plugins/gimp) in the real GIMP 3, non-interactively.

One GIMP session runs every scenario (tests/gimp/gimp_pose_batch.py); the tests then check
what it dumped against posecore's CLI on the same sample spec.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from posecore.document import place

from gimp_harness import HERE, REPO, read_raw_layer, write_lasso_mask

pytestmark = pytest.mark.gimp

SAMPLES = REPO / "posecore" / "samples"
TOL = 1 / 255 + 1e-6
# An 8-bit GIMP image has an 8-bit selection: posecore's 1/16-step lasso coverage rounds to
# 1/255 steps before the engine sees it, which can move a pixel of the result by a bit over 1/255.
TOL_8BIT = 2 / 255 + 1e-6
#: the sample on a 4096 x 4096 canvas (16.8 MP), the picture at this offset
BIG_CANVAS = [4096, 4096, 1700, 1900]


def _cli(args, cwd):
    exe = Path(sys.executable).with_name("posecore")
    out = subprocess.run([str(exe), *args], capture_output=True, text=True, cwd=cwd,
                         stdin=subprocess.DEVNULL, timeout=600)
    assert out.returncode == 0, out.stderr
    return out


@pytest.fixture(scope="session")
def sample():
    import posecore
    spec = posecore.load_spec(SAMPLES / "man_01.pose.json")
    doc = posecore.read_document(SAMPLES / "man_01.png")
    return spec, doc


@pytest.fixture(scope="session")
def run(gimp, sample):
    """Every scenario in one GIMP session; returns (results, work folder)."""
    spec, doc = sample
    part = spec.parts[0]
    work = gimp.work
    shutil.copy(SAMPLES / "man_01.png", work / "man_01.png")
    # the GIMP selection = posecore's own coverage of the sample's lasso (alpha of a PNG)
    write_lasso_mask(work / "mask.png", part, doc.top_visible_layer().pixels)
    rest = [list(p) for p in part.bones]
    target = [list(p) for p in part.pose]
    job = {"image": "man_01.png", "mask": "mask.png", "scenarios": [
        {"name": "two-paths", "rest": rest, "target": target, "mode": part.mode, "save_ora": "gimp.ora",
         "precision": "u16"},
        {"name": "two-strokes", "rest": rest, "target": target, "two_strokes": True, "mode": part.mode,
         "precision": "u16"},
        {"name": "in-place", "rest": rest, "target": target, "mode": part.mode, "output": "in-place"},
        {"name": "bad-path", "rest": rest, "target": target[:-1], "mode": part.mode},
        # the same arm on a small and a big canvas (diffusion: the exemplar fill looks at more of
        # the canvas when the picture's edges do not clip its search window, so it may differ)
        {"name": "small-canvas", "rest": rest, "target": target, "mode": part.mode, "precision": "u16",
         "fill": "diffusion"},
        {"name": "big-canvas", "rest": rest, "target": target, "mode": part.mode, "precision": "u16",
         "fill": "diffusion", "canvas": BIG_CANVAS},
    ]}
    results = gimp.batch(HERE / "gimp_pose_batch.py", job)
    for name, rec in results.items():
        assert not isinstance(rec, dict) or "exception" not in rec, f"scenario {name} raised in GIMP:\n{rec['exception']}"
    return results, work


@pytest.fixture(scope="session")
def cli_reference(tmp_path_factory, sample):
    """posecore's CLI on the sample spec (flat composite), and the same spec through the
    public API for the layers (the CLI writes layers only to layered formats)."""
    import posecore
    spec, doc = sample
    out = tmp_path_factory.mktemp("cli")
    _cli(["pose", str(SAMPLES / "man_01.png"), "-s", str(SAMPLES / "man_01.pose.json"),
          "-o", str(out / "ref.png")], out)
    flat = posecore.read_document(out / "ref.png").composite()
    return flat, posecore.apply_spec(doc, spec).document


def _canvas_composite(work, entries, width, height):
    import posecore
    layers = [posecore.Layer(e["name"], read_raw_layer(work, e), e["x"], e["y"], visible=e["visible"])
              for e in entries]
    return posecore.Document(width, height, posecore.Group(children=tuple(layers))).composite()


def test_new_layers_are_named_and_stacked(run):
    results, _ = run
    rec = results["two-paths"]
    assert rec["status"] == "success", rec["error"]
    assert rec["procedure"] == "plug-in-posecore-pose"
    names = [e["name"] for e in rec["after"]]
    assert names == ["Background (posed)", "Background (filled)", "Background"]
    vis = {e["name"]: e["visible"] for e in rec["after"]}
    assert vis == {"Background (posed)": True, "Background (filled)": True, "Background": False}
    assert rec["returned"] == ["2"]  # the procedure's one return value: the layers it made


def test_original_layer_pixels_untouched(run):
    results, _ = run
    rec = results["two-paths"]
    assert rec["after"][-1]["sha1"] == rec["before"][0]["sha1"]
    assert rec["n_paths"][0] == rec["n_paths"][1] == 2


def test_result_equals_cli_output(run, cli_reference, sample):
    results, work = run
    _, doc = sample
    flat, layered = cli_reference
    rec = results["two-paths"]
    got = _canvas_composite(work, rec["after"], doc.width, doc.height)
    diff = np.abs(got - flat).max()
    assert diff <= TOL, f"GIMP result differs from the CLI by {diff * 255:.2f}/255"
    # the arm really moved: the result is not the input
    assert np.abs(got - doc.composite()).max() > 0.5
    # layer by layer: [posed part, filled, original], as posecore's own layered output
    ref_layers = [layer for layer, *_ in layered.layers()]
    assert len(ref_layers) == len(rec["after"]) == 3
    assert ref_layers[1].name == "Background (filled)" or ref_layers[1].name.endswith(" (filled)")
    for e, ref in zip(rec["after"], ref_layers):
        mine = place(read_raw_layer(work, e), e["x"], e["y"], doc.width, doc.height)
        diff = np.abs(mine - layered.canvas_pixels(ref)).max()
        assert diff <= TOL, f"{e['name']} differs from posecore's {ref.name!r} by {diff * 255:.2f}/255"


def test_one_path_with_two_strokes_gives_the_same_result(run):
    results, work = run
    a, b = results["two-paths"], results["two-strokes"]
    assert b["status"] == "success", b["error"]
    assert [e["name"] for e in b["after"]] == [e["name"] for e in a["after"]]
    for ea, eb in zip(a["after"], b["after"]):
        assert (ea["x"], ea["y"], ea["width"], ea["height"]) == (eb["x"], eb["y"], eb["width"], eb["height"])
        assert np.abs(read_raw_layer(work, ea) - read_raw_layer(work, eb)).max() <= 1e-6


def test_in_place_replaces_the_layer_pixels(run, cli_reference, sample):
    results, work = run
    _, doc = sample
    flat, _ = cli_reference
    rec = results["in-place"]
    assert rec["status"] == "success", rec["error"]
    assert [e["name"] for e in rec["after"]] == ["Background"]
    assert rec["after"][0]["sha1"] != rec["before"][0]["sha1"]
    got = _canvas_composite(work, rec["after"], doc.width, doc.height)
    diff = np.abs(got - flat).max()
    assert diff <= TOL_8BIT, f"in-place result differs from the CLI by {diff * 255:.2f}/255"


def test_bad_path_gives_clear_error_and_leaves_image_unchanged(run):
    results, _ = run
    rec = results["bad-path"]
    assert rec["status"] == "execution-error"
    msg = rec["error"]
    assert msg.startswith("posecore: error:"), msg
    assert "\n" not in msg.strip() and "Traceback" not in msg
    assert "3 anchors" in msg and "have 4" in msg, msg
    assert [(e["name"], e["sha1"], e["visible"]) for e in rec["after"]] == \
        [(e["name"], e["sha1"], e["visible"]) for e in rec["before"]]
    assert rec["dirty"] is False


def test_gimp_ora_reads_back_in_posecore(run, sample):
    import posecore
    if "ora" not in posecore.registry().names("image_formats"):
        pytest.skip("posecore cannot read ORA yet (plugins/ora not installed/ready)")
    results, work = run
    _, doc = sample
    rec = results["two-paths"]
    ora = posecore.read_document(work / rec["ora"])
    assert (ora.width, ora.height) == (doc.width, doc.height)
    got = [(layer.name, visible) for layer, _, _, visible in ora.layers()]
    assert got == [(e["name"], e["visible"]) for e in rec["after"]]
    for e in rec["after"]:
        layer = ora.find_layer(e["name"])
        mine = place(read_raw_layer(work, e), e["x"], e["y"], doc.width, doc.height)
        assert np.abs(ora.canvas_pixels(layer) - mine).max() <= TOL, e["name"]


def test_dialog_choices_and_menu_entry(run):
    import posecore
    results, _ = run
    choices = results["choices"]
    assert choices["fill"] == list(posecore.registry().names("hole_fillers"))
    assert choices["mode"] == ["natural", "translate"]
    assert choices["output"] == ["new-layers", "in-place"]
    assert results["menu"] == ["<Image>/Filters/Distorts", "_Pose..."]


def test_plugin_installed_by_posecore_install(gimp):
    plugin = Path(gimp.plugin_file)
    assert plugin.name == "posecore_pose.py" and plugin.parent.name == "posecore_pose"
    host = gimp.work / plugin.relative_to("/mnt/work")
    cfg = json.loads((host.parent / "posecore.json").read_text())
    assert cfg["python"] == "/opt/posecore-venv/bin/python"
    # the service's standard-library client and the shared joint-chain module travel with it
    assert (host.parent / "posecore_client.py").is_file()
    assert (host.parent / "posecore_chain.py").is_file()
    assert cfg["choices"]["fills"] == cfg["choices"]["fills"] and "default_fill" in cfg["choices"]


def test_a_big_canvas_costs_what_the_picture_costs(run):
    """Only windows travel: the same arm on a 16.8 MP canvas sends as many pixels as on 0.4 MP."""
    results, work = run
    small, big = results["small-canvas"], results["big-canvas"]
    assert big["status"] == "success", big["error"]
    area = lambda reads: sum(w * h for _, _, w, h in reads)
    assert small["reads"] and big["reads"]
    # on the small picture the windows are clipped by its edges; on the big canvas they are whole
    assert area(big["reads"]) <= 1.6 * area(small["reads"]), (small["reads"], big["reads"])
    assert area(big["reads"]) < 0.05 * BIG_CANVAS[0] * BIG_CANVAS[1]
    print(f"\nGIMP: {area(small['reads']) / 1e6:.2f} MP sent for the 0.4 MP picture in "
          f"{small['seconds']:.1f} s, {area(big['reads']) / 1e6:.2f} MP for the 16.8 MP canvas in "
          f"{big['seconds']:.1f} s")
    # and the result is the same picture
    for a, b in zip(small["after"], big["after"]):
        assert a["name"] == b["name"] and a["visible"] == b["visible"]
        assert np.abs(_on_canvas(work, a) - _on_canvas(work, b)).max() <= TOL, a["name"]


def _on_canvas(work, e, size=(585, 700)):
    return place(read_raw_layer(work, e), e["x"], e["y"], *size)
