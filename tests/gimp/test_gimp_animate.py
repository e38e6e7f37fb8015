"""Filters > Animation > Pose Animation in the real GIMP 3: key poses drawn as paths become one
layer per frame (GIMP's animation convention), equal to posecore animate on the same keys."""
from __future__ import annotations

import re
import shutil
import sys

import numpy as np
import pytest

from gimp_harness import HERE, REPO, read_raw_layer, write_lasso_mask

sys.path.insert(0, str(REPO / "plugins" / "gimp" / "posecore_pose"))
from timeline import keys_for  # noqa: E402

pytestmark = pytest.mark.gimp

SAMPLES = REPO / "posecore" / "samples"
# 8-bit selection in GIMP vs posecore's 1/16-step lasso coverage (as in test_gimp_plugin)
TOL_8BIT = 2 / 255 + 1e-6
FPS, DURATION = 6.0, 1.0


@pytest.fixture(scope="module")
def man():
    import posecore
    spec = posecore.load_spec(SAMPLES / "man_01.pose.json")
    return spec, posecore.read_document(SAMPLES / "man_01.png")


@pytest.fixture(scope="module")
def run(gimp, man):
    spec, doc = man
    part = spec.parts[0]
    work = gimp.work
    shutil.copy(SAMPLES / "man_01.png", work / "man_01.png")
    write_lasso_mask(work / "mask.png", part, doc.top_visible_layer().pixels)
    rest = [list(p) for p in part.bones]
    key = [list(p) for p in part.pose]
    job = {"image": "man_01.png", "mask": "mask.png", "scenarios": [
        {"name": "wave", "paths": [["Unnamed", rest], ["Unnamed #1", key]], "duration": DURATION,
         "fps": FPS, "loop": True, "ease": "linear", "mode": part.mode, "fill": "diffusion",
         "precision": "u16"},
        {"name": "no-key", "paths": [["bones", rest]], "name_rest": True},
    ]}
    results = gimp.batch(HERE / "gimp_animate_batch.py", job)
    for name, rec in results.items():
        assert "exception" not in rec, f"scenario {name} raised in GIMP:\n{rec['exception']}"
    return results, work, rest, key


def test_frames_are_layers_named_by_gimps_animation_convention(run):
    results, *_ = run
    rec = results["wave"]
    assert rec["status"] == "success", rec["error"]
    assert rec["menu"][0].startswith("<Image>/Filters/Animation")
    assert rec["n_frames"] == len(rec["frames"]) == round(DURATION * FPS)
    # GIMP lists the top layer first; the first frame is the bottom one
    names = [e["name"] for e in reversed(rec["frames"])]
    ms = []
    for i, name in enumerate(names):
        m = re.fullmatch(rf"Frame {i + 1} \((\d+)ms\) \(replace\)", name)
        assert m, name
        ms.append(int(m.group(1)))
    assert sum(ms) == round(DURATION * 1000) and max(ms) - min(ms) <= 1
    assert all(e["visible"] for e in rec["frames"])


def test_frames_equal_posecore_animate_on_the_same_keys(run, man):
    from dataclasses import replace
    from posecore import animate
    from posecore.spec import Key
    results, work, rest, key = run
    spec, doc = man
    keys = keys_for([rest, key], DURATION, True, spec.parts[0].mode, "linear")
    keyed = replace(spec, fill="diffusion", parts=(replace(spec.parts[0], keys=tuple(
        Key(k["t"], tuple(map(tuple, k["joints"])), k["mode"], k["ease"]) for k in keys)),))
    ref = list(animate.prepare(doc, keyed, FPS).frames())
    frames = list(reversed(results["wave"]["frames"]))
    assert len(frames) == len(ref)
    moved = []
    for got, want in zip(frames, ref):
        pixels = read_raw_layer(work, got)
        assert pixels.shape[:2] == want.composite.shape[:2]
        diff = np.abs(pixels - want.composite).max(axis=2)
        assert (diff > TOL_8BIT).mean() < 2e-4, f"{got['name']}: {(diff > TOL_8BIT).sum()} pixels differ"
        moved.append(int((np.abs(pixels - doc.composite()).max(axis=2) > 0.1).sum()))
    # starts at rest (only the part's soft edge over the once-filled background differs), then moves
    assert moved[0] * 10 < max(moved) and max(moved) > 1000, moved


def test_the_source_image_is_left_as_it_was(run):
    results, *_ = run
    rec = results["wave"]
    assert [e["sha1"] for e in rec["after"]] == [e["sha1"] for e in rec["before"]]
    assert not rec["dirty"]


def test_no_key_pose_is_one_line_naming_what_to_draw(run):
    rec = run[0]["no-key"]
    assert rec["status"] == "execution-error"
    assert rec["error"].startswith("posecore: error: no key pose") and "\n" not in rec["error"]
