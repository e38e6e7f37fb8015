"""The bad-input catalogue (issue 7): one test per row of docs/bad-input.md.

Every row runs the real ``posecore`` command in a subprocess, in a fresh folder
holding a small picture ``in.png`` (120x80, an opaque bar) and a spec
``spec.json``, and checks

* the exit code,
* that stderr is exactly the row's message (one line; nothing for rows that work),
* that no traceback reaches the user,
* that every file that was there before is byte-identical afterwards (inputs are
  never modified) and that no stray file (partial output, temp file) is left.

The table in docs/bad-input.md is generated from :data:`CASES`; ``test_docs_table``
fails when they disagree.  Regenerate the docs with::

    .venv/bin/python tests/test_bad_input.py --write-docs
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import struct
import subprocess
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import pytest

from plugin_bad_input import plugin_cases
from psd_bad_input import psd_cases
from reliability_bad_input import reliability_cases

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "bad-input.md"
BEGIN, END = "<!-- catalogue:begin -->", "<!-- catalogue:end -->"

W, H = 120, 80
E = "posecore: error: "
CMD = ["pose", "in.png", "-s", "spec.json", "-o", "out.png"]


def rotated(angle_deg: float, root=(62.0, 40.0), lengths=(0.0, 18.0, 36.0)):
    r = math.radians(angle_deg)
    return [[round(root[0] + d * math.cos(r), 1), round(root[1] + d * math.sin(r), 1)] for d in lengths]


#: a spec that works on the picture: the bar's right half, three collinear joints, turned 20 degrees
GOOD = {
    "version": 1,
    "parts": [{
        "name": "bar",
        "selection": [{"op": "add", "polygon": [[60, 25], [105, 25], [105, 55], [60, 55]]}],
        "bones": [[62, 40], [80, 40], [98, 40]],
        "pose": rotated(20),
    }],
}


# --------------------------------------------------------------------------- files

def bar_pixels(w=W, h=H) -> np.ndarray:
    a = np.zeros((h, w, 4), np.uint8)
    a[h * 3 // 8:h * 5 // 8, w // 6:w * 5 // 6, :3] = (200, 80, 30)
    a[h * 3 // 8:h * 5 // 8, w // 6:w * 5 // 6, 3] = 255
    return a


def write_png(path: Path, values: np.ndarray) -> None:
    """Write uint8 pixels (H, W, C) as a PNG with plain zlib (no OpenImageIO needed)."""
    h, w = values.shape[:2]
    c = values.shape[2] if values.ndim == 3 else 1
    colour = {1: 0, 2: 4, 3: 2, 4: 6}[c]
    raw = b"".join(b"\x00" + values[r].tobytes() for r in range(h))
    path.write_bytes(png_bytes(w, h, zlib.compress(raw, 9), colour))


def png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def png_bytes(w: int, h: int, idat: bytes, colour: int = 6) -> bytes:
    """A PNG whose header says ``w`` x ``h`` (whatever the IDAT really holds)."""
    return (b"\x89PNG\r\n\x1a\n" + png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, colour, 0, 0, 0))
            + png_chunk(b"IDAT", idat) + png_chunk(b"IEND", b""))


def write_spec(d: Path, spec, name="spec.json") -> None:
    (d / name).write_text(spec if isinstance(spec, str) else json.dumps(spec))


def with_part(**changes):
    """GOOD with parts[0] changed (a value of ``...`` deletes the key)."""
    spec = copy.deepcopy(GOOD)
    for k, v in changes.items():
        if v is ...:
            del spec["parts"][0][k]
        else:
            spec["parts"][0][k] = v
    return spec


def with_top(**changes):
    spec = copy.deepcopy(GOOD)
    for k, v in changes.items():
        if v is ...:
            del spec[k]
        else:
            spec[k] = v
    return spec


# --------------------------------------------------------------------------- the table

@dataclass(frozen=True)
class Case:
    id: str
    group: str
    input: str                      # what the user gave, for the docs
    message: str                    # exact stderr ("" when nothing is printed)
    make: Callable[[Path], list]    # writes the files into the folder, returns the argv
    code: int = 2
    changes: tuple = ()             # files the run may create or change
    check: Callable[[Path], None] | None = None  # extra checks for rows that work
    env: dict = field(default_factory=dict)


def spec_row(spec, image=True):
    """A run of CMD with ``spec`` as spec.json (and the bar as in.png)."""
    def make(d: Path):
        if image:
            write_png(d / "in.png", bar_pixels())
        write_spec(d, spec)
        return CMD
    return make


def files_row(write: Callable[[Path], None], argv=CMD, spec=GOOD):
    def make(d: Path):
        write(d)
        if spec is not None:
            write_spec(d, spec)
        return list(argv)
    return make


def bar(d: Path, name="in.png"):
    write_png(d / name, bar_pixels())


def output_ok(d: Path, name="out.png", size=(W, H)):
    """The output exists, has the input's size, and differs from the input where the part moved."""
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(d / name))
    assert (buf.spec().width, buf.spec().height) == size
    out = np.asarray(buf.get_pixels(oiio.UINT8)).reshape(size[1], size[0], -1)
    assert np.all(np.isfinite(out))
    return out


def moved(d: Path):
    out = output_ok(d)
    assert not np.array_equal(out, bar_pixels()), "the pose changed nothing"


def mask_png(size, value=255):
    def write(d: Path):
        bar(d)
        m = np.zeros((size[1], size[0], 1), np.uint8)
        m[25:55, 60:106] = value
        write_png(d / "mask.png", m)
    return write


def known(family: str) -> str:
    from posecore.plugins import registry
    return ", ".join(registry().names(family))


def extensions() -> str:
    from posecore.plugins import registry
    return ", ".join(sorted({x for e in registry().families["image_formats"].values()
                             for x in getattr(e.strategy, "extensions", ())}))


def far_joint(k, pt):
    s = copy.deepcopy(GOOD)
    s["parts"][0]["bones"][k] = pt
    return s


# --------------------------------------------------------------------------- animate and batch (issue 17)

ANIM = ["animate", "in.png", "-s", "spec.json", "-o", "out.webp"]


def keyed(keys=None):
    """GOOD with keys instead of a pose (a 1-second swing)."""
    spec = copy.deepcopy(GOOD)
    del spec["parts"][0]["pose"]
    spec["parts"][0]["keys"] = keys if keys is not None else [
        {"t": 0, "pose": GOOD["parts"][0]["bones"]}, {"t": 1, "pose": rotated(20)}]
    return spec


def key(**changes):
    return keyed([{"t": 0, "pose": GOOD["parts"][0]["bones"], **changes}])


def anim_row(spec=None, argv=ANIM, write=bar):
    return files_row(write, argv, spec if spec is not None else keyed())


def webp_frames(d: Path, name="out.webp", count=24):
    from PIL import Image
    with Image.open(d / name) as im:
        assert im.n_frames == count
        assert (im.size, im.info.get("loop")) == ((W, H), 0)


def manifest_row(jobs, argv=("batch", "jobs.json", "--workers", "0"), text=None):
    def make(d: Path):
        bar(d)
        write_spec(d, GOOD)
        (d / "jobs.json").write_text(text if text is not None else json.dumps(jobs))
        return list(argv)
    return make


JOB = {"input": "in.png", "spec": "spec.json", "output": "out.png"}
ANIMATE_CASES = [
    Case("anim-no-keys", "animate", "`posecore animate` with a spec whose parts have no `keys`",
         E + "spec: no part has keys, so there is nothing to animate (give a part \"keys\": "
             "[{\"t\": seconds, \"pose\": [[x, y], ...]}, ...])", anim_row(GOOD)),
    Case("anim-keys-not-list", "animate", "`\"keys\": \"wave\"`",
         E + "spec parts[0].keys: expected a list of keys, got string 'wave'", anim_row(keyed("wave"))),
    Case("anim-keys-empty", "animate", "`\"keys\": []`",
         E + "spec parts[0].keys: the list is empty (give at least one key)", anim_row(keyed([]))),
    Case("anim-key-out-of-order", "animate", "a key at 0.5 s after one at 1 s",
         E + "spec parts[0].keys[1].t: 0.5 s is not after the previous key's 1 s (keys go in time order, one per time)",
         anim_row(keyed([{"t": 1, "pose": rotated(0)}, {"t": 0.5, "pose": rotated(20)}]))),
    Case("anim-key-negative-time", "animate", "a key at `\"t\": -1`",
         E + "spec parts[0].keys[0].t: a key's time must be in [0, 3600] seconds, got -1", anim_row(key(t=-1))),
    Case("anim-key-time-string", "animate", "a key at `\"t\": \"0:01\"`",
         E + "spec parts[0].keys[0].t: expected a number, got string '0:01'", anim_row(key(t="0:01"))),
    Case("anim-key-missing-pose", "animate", "a key without `pose`",
         E + "spec parts[0].keys[0]: missing key 'pose'", anim_row(keyed([{"t": 0}]))),
    Case("anim-key-unknown-key", "animate", "a key with `\"time\"` (typo)",
         E + "spec parts[0].keys[0]: unknown key 'time' (allowed: ease, mode, pose, t)", anim_row(key(time=0))),
    Case("anim-key-pose-count", "animate", "a key's pose of 2 joints for 3 bones",
         E + "spec parts[0].keys[0].pose: 2 joints, but bones has 3", anim_row(key(pose=[[62, 40], [80, 40]]))),
    Case("anim-key-zero-bone", "animate", "a key's pose repeating a joint",
         E + "spec parts[0].keys[0].pose[1]: repeats joint 0 (zero-length bone)",
         anim_row(key(pose=[[62, 40], [62, 40], [98, 40]]))),
    Case("anim-key-unknown-ease", "animate", "`\"ease\": \"bounce\"`",
         E + "spec parts[0].keys[0].ease: unknown ease 'bounce' (known: linear, ease-in, ease-out, ease-in-out, step)",
         anim_row(key(ease="bounce"))),
    Case("anim-key-cage-mode", "animate", "a key with `\"mode\": \"cage\"`",
         E + "spec parts[0].keys[0].mode: unknown mode 'cage' (known: natural, translate)", anim_row(key(mode="cage"))),
    Case("anim-key-far-outside", "animate", "a key's joint at `[98, 300]` below the 120x80 image",
         E + "spec parts[0].keys[1].pose[2]: joint (98, 300) is further outside the 120x80 image than its own size",
         anim_row(keyed([{"t": 0, "pose": rotated(0)}, {"t": 1, "pose": [[62, 40], [80, 40], [98, 300]]}]))),
    Case("anim-output-one-picture", "animate", "`-o out.tif` (a format of one picture)",
         E + "output out.tif: a .tif file holds one picture; give a frame pattern such as out_%04d.tif, "
             "or an animation: .webp, .png (APNG), .gif or .ora",
         anim_row(argv=ANIM[:-1] + ["out.tif"])),
    Case("anim-output-bad-pattern", "animate", "`-o f_%d_%d.png` (two frame numbers)",
         E + "output f_%d_%d.png: a frame pattern holds one %d or %04d (the frame number), e.g. frame_%04d.png",
         anim_row(argv=ANIM[:-1] + ["f_%d_%d.png"])),
    Case("anim-output-folder-missing", "animate", "`-o nowhere/out.webp`",
         E + "output folder does not exist: nowhere", anim_row(argv=ANIM[:-1] + ["nowhere/out.webp"])),
    Case("anim-output-is-folder", "animate", "`-o out.webp` where out.webp is a folder",
         E + "output out.webp is a folder, not a file", anim_row(write=lambda d: (bar(d), (d / "out.webp").mkdir()))),
    Case("anim-bad-size", "animate", "`--size big`",
         E + "--size: expected WxH, W, xH or N% (e.g. 640x480, 640, x480, 50%), got 'big'",
         anim_row(argv=ANIM + ["--size", "big"])),
    Case("anim-quality-not-webp", "animate", "`--quality 50` for a GIF",
         E + "--quality is for animated .webp outputs only (the output is out.gif)",
         anim_row(argv=ANIM[:-1] + ["out.gif", "--quality", "50"])),
    Case("anim-fps-zero", "animate", "`--fps 0`",
         E + "fps must be a number in (0, 1000], got 0.0", anim_row(argv=ANIM + ["--fps", "0"])),
    Case("anim-works", "animate", "`posecore animate in.png -s spec.json -o out.webp` (works: 24 frames, looping)",
         "", anim_row(), code=0, changes=("out.webp",), check=webp_frames),
    Case("batch-manifest-not-json", "batch", "jobs.json holds `[{`",
         E + "manifest jobs.json is not valid JSON: line 1 column 3: Expecting property name enclosed in double quotes",
         manifest_row(None, text="[{")),
    Case("batch-manifest-not-list", "batch", "jobs.json holds `{\"input\": \"in.png\"}`",
         E + "manifest jobs.json: expected a list of jobs (or {\"jobs\": [...]}), got an object",
         manifest_row({"input": "in.png"})),
    Case("batch-manifest-unknown-key", "batch", "a job with `\"ouput\"` (typo)",
         E + "manifest jobs.json[0]: unknown key 'ouput' (allowed: animate, input, output, spec)",
         manifest_row([{"input": "in.png", "spec": "spec.json", "ouput": "out.png"}])),
    Case("batch-manifest-missing-output", "batch", "a job without `output`",
         E + "manifest jobs.json[0]: missing key 'output'",
         manifest_row([{"input": "in.png", "spec": "spec.json"}])),
    Case("batch-manifest-bad-animate", "batch", "a job with `\"animate\": {\"fps\": \"fast\"}`",
         E + "manifest jobs.json[0].animate.fps: expected a number, got string 'fast'",
         manifest_row([{**JOB, "animate": {"fps": "fast"}}])),
    Case("batch-same-output-twice", "batch", "two jobs writing out.png",
         E + "batch: in.png and in.png would both write out.png", manifest_row([JOB, JOB])),
    Case("batch-one-job-fails", "batch",
         "a 2-worker run where one job's input is missing (the other job is done; exit 2)",
         E + "nope.png -> out2.png: input file not found: nope.png",
         manifest_row([{**JOB, "output": "done.png"}, {**JOB, "input": "nope.png", "output": "out2.png"}],
                      ("batch", "jobs.json")),
         changes=("done.png",)),
    Case("batch-no-output-folder", "batch", "`posecore batch pics/` without `-o`",
         E + "batch: give -o OUTDIR, the folder for the outputs of a folder or a glob",
         files_row(lambda d: ((d / "pics").mkdir(), bar(d / "pics")), ["batch", "pics"])),
    Case("batch-empty-folder", "batch", "`posecore batch pics/ -o out` with no image in pics/",
         E + "batch: no images in the folder pics",
         files_row(lambda d: ((d / "pics").mkdir(), (d / "out").mkdir()), ["batch", "pics", "-o", "out"])),
    Case("batch-glob-no-match", "batch", "`posecore batch 'pics/*.png' -o out` matching nothing",
         E + "batch: no images match 'pics/*.png'",
         files_row(lambda d: (d / "out").mkdir(), ["batch", "pics/*.png", "-o", "out"])),
    Case("batch-unknown-source", "batch", "`posecore batch nothing.txt`",
         E + "batch: nothing.txt is not a folder, a glob or a manifest (.json) file",
         files_row(bar, ["batch", "nothing.txt"])),
    Case("batch-no-workers", "batch", "`--workers -1`",
         E + "--workers must be at least 1 (0: no cluster, run here), got -1",
         manifest_row([JOB], ("batch", "jobs.json", "--workers", "-1"))),
]


CASES: list[Case] = [
    # ---------------------------------------------------------------- spec
    Case("spec-not-json", "spec", "spec.json holds `{\"version\": 1,` (not JSON)",
         E + "spec is not valid JSON: line 1 column 15: Expecting property name enclosed in double quotes",
         spec_row('{"version": 1,')),
    Case("spec-empty-file", "spec", "spec.json is empty",
         E + "spec is not valid JSON: line 1 column 1: Expecting value", spec_row("")),
    Case("spec-not-utf8", "spec", "spec.json is not UTF-8 text (Latin-1 bytes)",
         E + "cannot read spec file spec.json: 'utf-8' codec can't decode byte 0xe9 in position 21: invalid continuation byte",
         files_row(lambda d: (bar(d), (d / "spec.json").write_bytes(b'{"version": 1, "x": "\xe9t\xe9"}')), spec=None)),
    Case("spec-missing", "spec", "`-s nope.json`: the spec file does not exist",
         E + "spec file not found: nope.json",
         files_row(bar, ["pose", "in.png", "-s", "nope.json", "-o", "out.png"], spec=None)),
    Case("spec-deep-nesting", "spec", "spec.json is 100 000 nested lists",
         E + "spec is not valid JSON: nested too deeply", spec_row("[" * 100_000 + "]" * 100_000)),
    Case("spec-top-not-object", "spec", "spec.json is `[1, 2]`",
         E + "spec: expected a JSON object at the top, got a list of 2", spec_row("[1, 2]")),
    Case("spec-version-wrong-type", "spec", "`\"version\": \"1\"`",
         E + "spec version: expected a whole number, got string '1'", spec_row(with_top(version="1"))),
    Case("spec-version-boolean", "spec", "`\"version\": true`",
         E + "spec version: expected a whole number, got boolean true", spec_row(with_top(version=True))),
    Case("spec-parts-wrong-type", "spec", "`\"parts\": {}`",
         E + "spec parts: expected a list, got an object", spec_row(with_top(parts={}))),
    Case("spec-bones-wrong-type", "spec", "`\"bones\": \"62,40 80,40\"`",
         E + "spec parts[0].bones: expected a list of [x, y], got string '62,40 80,40'",
         spec_row(with_part(bones="62,40 80,40"))),
    Case("spec-joint-not-pair", "spec", "a joint with three numbers `[62, 40, 0]`",
         E + "spec parts[0].bones[0]: expected [x, y], got a list of 3",
         spec_row(with_part(bones=[[62, 40, 0], [80, 40], [98, 40]]))),
    Case("spec-coordinate-string", "spec", "a coordinate given as a string `[\"80\", 40]`",
         E + "spec parts[0].bones[1][0]: expected a number, got string '80'",
         spec_row(with_part(bones=[[62, 40], ["80", 40], [98, 40]]))),
    Case("spec-mode-wrong-type", "spec", "`\"mode\": 1`",
         E + "spec parts[0].mode: expected a string, got number 1", spec_row(with_part(mode=1))),
    Case("spec-solver-wrong-type", "spec", "`\"solver\": null`",
         E + "spec solver: expected a string, got null", spec_row(with_top(solver=None))),
    Case("spec-missing-version", "spec", "no `version` key",
         E + "spec: missing key 'version' (use 1)", spec_row(with_top(version=...))),
    Case("spec-missing-parts", "spec", "no `parts` key",
         E + "spec: missing key 'parts'", spec_row(with_top(parts=...))),
    Case("spec-missing-pose", "spec", "a part without `pose`",
         E + "spec parts[0]: missing key 'pose'", spec_row(with_part(pose=...))),
    Case("spec-unknown-key", "spec", "a top-level key `\"solvr\"` (typo)",
         E + "spec: unknown key 'solvr' (allowed: cage_generator, fill, joint_rule, parts, solver, version, warper)",
         spec_row(with_top(solvr="harmonic"))),
    Case("spec-unknown-part-key", "spec", "a part key `\"bone\"` (typo)",
         E + "spec parts[0]: unknown key 'bone' (allowed: bones, cage, keys, layer, mode, name, pose, selection)",
         spec_row(with_part(bone=[[1, 2], [3, 4]]))),
    Case("spec-parts-empty", "spec", "`\"parts\": []`",
         E + "spec parts: the list is empty (give at least one part)", spec_row(with_top(parts=[]))),
    Case("spec-unsupported-version", "spec", "`\"version\": 2`",
         E + "spec version: unsupported version 2 (this posecore reads version 1)", spec_row(with_top(version=2))),
    Case("spec-nan", "spec", "a coordinate written `NaN`",
         E + "spec: NaN is not allowed (numbers must be finite)",
         spec_row(json.dumps(GOOD).replace("[62, 40], [80, 40]", "[62, NaN], [80, 40]", 1))),
    Case("spec-infinity", "spec", "a coordinate written `-Infinity`",
         E + "spec: -Infinity is not allowed (numbers must be finite)",
         spec_row(json.dumps(GOOD).replace("[62, 40], [80, 40]", "[-Infinity, 40], [80, 40]", 1))),
    Case("spec-overflow", "spec", "a coordinate `1e400` (overflows to infinity)",
         E + "spec parts[0].bones[0][0]: expected a finite number, got inf",
         spec_row(json.dumps(GOOD).replace("[62, 40], [80, 40]", "[1e400, 40], [80, 40]", 1))),
    Case("spec-huge-integer", "spec", "a coordinate written as a 400-digit integer",
         E + "spec parts[0].bones[0][0]: expected a finite number, got a number too large",
         spec_row(json.dumps(GOOD).replace("[62, 40], [80, 40]", "[" + "9" * 400 + ", 40], [80, 40]", 1))),
    Case("spec-too-many-digits", "spec", "a number of 5000 digits (beyond what Python converts)",
         E + "spec is not valid JSON: a number has too many digits",
         spec_row(json.dumps(GOOD).replace("[62, 40], [80, 40]", "[" + "9" * 5000 + ", 40], [80, 40]", 1))),
    Case("spec-absurd-coordinate", "spec", "a joint at `[1e300, 40]`",
         E + "spec parts[0].bones[0]: coordinate (1e+300, 40) is absurd (limit ±1e+06 px)",
         spec_row(with_part(bones=[[1e300, 40], [80, 40], [98, 40]]))),
    Case("spec-one-joint", "spec", "a chain of one joint",
         E + "spec parts[0].bones: a chain needs at least 2 joints, got 1",
         spec_row(with_part(bones=[[62, 40]], pose=[[62, 40]]))),
    Case("spec-repeated-joint", "spec", "two equal joints in a row (a zero-length bone)",
         E + "spec parts[0].bones[2]: repeats joint 1 (zero-length bone)",
         spec_row(with_part(bones=[[62, 40], [80, 40], [80, 40]]))),
    Case("spec-repeated-pose-joint", "spec", "two equal target joints in a row",
         E + "spec parts[0].pose[1]: repeats joint 0 (zero-length bone)",
         spec_row(with_part(pose=[[62, 40], [62, 40], [98, 40]]))),
    Case("spec-joint-far-outside", "spec", "a joint at `[-200, 40]` on the 120x80 image (further out than the image's width)",
         E + "spec parts[0].bones[0]: joint (-200, 40) is further outside the 120x80 image than its own size",
         spec_row(far_joint(0, [-200, 40]))),
    Case("spec-pose-far-outside", "spec", "a target joint at `[98, 300]` (further below than the image's height)",
         E + "spec parts[0].pose[2]: joint (98, 300) is further outside the 120x80 image than its own size",
         spec_row(with_part(pose=[[62, 40], [80, 40], [98, 300]]))),
    Case("spec-pose-count", "spec", "3 bones but 2 pose joints",
         E + "spec parts[0].pose: 2 joints, but bones has 3",
         spec_row(with_part(pose=[[62, 40], [80, 40]]))),
    Case("spec-unknown-mode", "spec", "`\"mode\": \"bend\"`",
         E + "spec parts[0].mode: unknown mode 'bend' (known: natural, translate, cage)",
         spec_row(with_part(mode="bend"))),
    Case("spec-unknown-solver", "spec", "`\"solver\": \"green\"`",
         E + f"spec solver: unknown solver 'green' (known: {known('weight_solvers')})",
         spec_row(with_top(solver="green"))),
    Case("spec-unknown-fill", "spec", "`\"fill\": \"magic\"`",
         E + f"spec fill: unknown fill 'magic' (known: {known('hole_fillers')})",
         spec_row(with_top(fill="magic"))),
    Case("spec-unknown-warper", "spec", "`\"warper\": \"bilinear\"`",
         E + f"spec warper: unknown warper 'bilinear' (known: {known('warpers')})",
         spec_row(with_top(warper="bilinear"))),
    Case("spec-unknown-cage-generator", "spec", "`\"cage_generator\": \"hull\"`",
         E + f"spec cage_generator: unknown cage generator 'hull' (known: {known('cage_generators')})",
         spec_row(with_top(cage_generator="hull"))),
    Case("spec-unknown-joint-rule", "spec", "`\"joint_rule\": \"all\"`",
         E + "spec joint_rule: unknown joint rule 'all' (known: moved, neighbours)",
         spec_row(with_top(joint_rule="all"))),
    Case("spec-cage-mode-no-cage", "spec", "`\"mode\": \"cage\"` without `cage`",
         E + "spec parts[0].cage: mode 'cage' needs the target cage vertices",
         spec_row(with_part(mode="cage"))),
    Case("spec-cage-wrong-count", "spec", "`\"mode\": \"cage\"` with 4 cage vertices (the cage has 8)",
         E + "spec parts[0].cage: mode 'cage' needs 8 cage vertices (as many as the generated cage), got 4",
         spec_row(with_part(mode="cage", cage=[[55, 20], [110, 20], [110, 60], [55, 60]]))),
    Case("spec-cage-without-cage-mode", "spec", "`cage` given with mode `natural`",
         E + "spec parts[0].cage: only allowed with mode 'cage' (mode is 'natural')",
         spec_row(with_part(cage=[[55, 20], [110, 20], [110, 60], [55, 60]]))),
    Case("spec-selection-empty-list", "spec", "`\"selection\": []`",
         E + "spec parts[0].selection: the list is empty (give at least one entry)",
         spec_row(with_part(selection=[]))),
    Case("spec-selection-unknown-source", "spec", "a selection entry `{\"op\": \"add\", \"circle\": 5}`",
         E + f"spec parts[0].selection[0]: unknown selection source 'circle' (known: {known('selection_sources')})",
         spec_row(with_part(selection=[{"op": "add", "circle": 5}]))),
    Case("spec-selection-unknown-op", "spec", "a selection entry with `\"op\": \"xor\"`",
         E + "spec parts[0].selection[0].op: unknown op 'xor' (known: add, subtract, intersect)",
         spec_row(with_part(selection=[{"op": "xor", "polygon": [[60, 25], [105, 25], [105, 55]]}]))),
    Case("spec-lasso-two-points", "spec", "a lasso of 2 points",
         E + "spec parts[0].selection[0].polygon: a lasso needs at least 3 points, got 2",
         spec_row(with_part(selection=[{"op": "add", "polygon": [[60, 25], [105, 25]]}]))),
    Case("spec-alpha-threshold", "spec", "`{\"alpha\": 0}` (threshold outside (0, 1])",
         E + "spec parts[0].selection[0].alpha: alpha threshold must be in (0, 1], got 0",
         spec_row(with_part(selection=[{"op": "add", "alpha": 0}]))),
    Case("spec-mask-missing", "spec", "`{\"mask\": \"mask.png\"}` and no such file",
         E + "spec parts[0].selection[0].mask: mask file not found: mask.png",
         spec_row(with_part(selection=[{"op": "add", "mask": "mask.png"}]))),
    Case("spec-mask-wrong-size", "spec", "a 60x40 mask for the 120x80 image",
         E + "spec parts[0].selection[0].mask: mask is 60x40, the layer is 120x80",
         files_row(mask_png((60, 40)), spec=with_part(selection=[{"op": "add", "mask": "mask.png"}]))),
    Case("spec-mask-not-image", "spec", "`mask.png` is a text file",
         E + "spec parts[0].selection[0].mask: cannot read image mask.png: Not a PNG file",
         files_row(lambda d: (bar(d), (d / "mask.png").write_text("not a picture\n")),
                   spec=with_part(selection=[{"op": "add", "mask": "mask.png"}]))),
    Case("spec-wand-seed-outside", "spec", "a wand seed at `[500, 10]` on the 120x80 image",
         E + "spec parts[0].selection[0].wand.seed: (500, 10) is outside the 120x80 image",
         spec_row(with_part(selection=[{"op": "add", "wand": {"seed": [500, 10]}}]))),
    Case("spec-wand-tolerance", "spec", "a wand tolerance of 2",
         E + "spec parts[0].selection[0].wand.tolerance: must be in [0, 1], got 2",
         spec_row(with_part(selection=[{"op": "add", "wand": {"seed": [70, 40], "tolerance": 2}}]))),
    # ---------------------------------------------------------------- geometry
    Case("geometry-empty-selection", "geometry", "a lasso whose points lie on one line (selects nothing)",
         E + "spec parts[0] (bar): the selection is empty (nothing selected on the image)",
         spec_row(with_part(selection=[{"op": "add", "polygon": [[60, 40], [80, 40], [100, 40]]}]))),
    Case("geometry-selection-subtracted-away", "geometry", "a lasso, then the same lasso subtracted",
         E + "spec parts[0] (bar): the selection is empty (nothing selected on the image)",
         spec_row(with_part(selection=[
             {"op": "add", "polygon": [[60, 25], [105, 25], [105, 55], [60, 55]]},
             {"op": "subtract", "polygon": [[50, 15], [115, 15], [115, 65], [50, 65]]}]))),
    Case("geometry-selection-off-image", "geometry", "a lasso entirely right of the 120x80 image",
         E + "spec parts[0].selection[0].polygon: the lasso lies entirely outside the 120x80 image",
         spec_row(with_part(selection=[{"op": "add", "polygon": [[150, 25], [200, 25], [200, 55], [150, 55]]}]))),
    Case("geometry-selection-at-border", "geometry",
         "a lasso reaching past the image's right edge, bones to the border (works)",
         "", spec_row(with_part(selection=[{"op": "add", "polygon": [[60, 20], [130, 20], [130, 60], [60, 60]]}],
                                bones=[[62, 40], [90, 40], [119, 40]], pose=rotated(15, lengths=(0, 28, 57)))),
         code=0, changes=("out.png",), check=moved),
    Case("geometry-bowtie-lasso", "geometry",
         "a self-intersecting (bow-tie) lasso (works: even-odd fill rule, see below)",
         "", spec_row(with_part(selection=[{"op": "add", "polygon": [[60, 25], [105, 55], [105, 25], [60, 55]]}])),
         code=0, changes=("out.png",), check=moved),
    Case("geometry-collinear-joints", "geometry", "all joints on one line, posed on another line (works)",
         "", spec_row(with_part(bones=[[62, 40], [71, 40], [80, 40], [89, 40], [98, 40]],
                                pose=[[57, 48], [66, 48], [75, 48], [84, 48], [93, 48]])),
         code=0, changes=("out.png",), check=moved),
    Case("geometry-joints-far-from-selection", "geometry",
         "joints far from the selection: bones 60 px above the image, the lasso on the bar (works: the cage reaches out to the selection)",
         "", spec_row(with_part(bones=[[5, -60], [60, -60], [115, -60]], pose=[[5, -60], [60, -50], [110, -30]])),
         code=0, changes=("out.png",), check=moved),
    Case("geometry-folded-cage", "geometry", "a pose that folds the cage over itself (works, with a warning)",
         "posecore: warning: spec parts[0] (bar): the pose folds the cage over itself; where the part overlaps itself the part nearer the chain's tip is shown",
         spec_row(with_part(pose=[[62, 40], [78, 48], [64, 52]])),
         code=0, changes=("out.png",), check=moved),
    # ---------------------------------------------------------------- files
    Case("file-input-missing", "files", "`posecore pose nope.png …`: no such input",
         E + "input file not found: nope.png",
         files_row(lambda d: None, ["pose", "nope.png", "-s", "spec.json", "-o", "out.png"])),
    Case("file-input-folder", "files", "the input is a folder `pics.png/`",
         E + "input is a folder, not an image: pics.png",
         files_row(lambda d: (d / "pics.png").mkdir(), ["pose", "pics.png", "-s", "spec.json", "-o", "out.png"])),
    Case("file-not-png", "files", "in.png is a text file",
         E + "cannot read image in.png: Not a PNG file",
         files_row(lambda d: (d / "in.png").write_text("hello\n"))),
    Case("file-truncated-png", "files", "in.png cut off in the middle of its pixel data",
         E + "cannot read image in.png: Read error: hit end of file in png reader",
         files_row(lambda d: (bar(d), (d / "in.png").write_bytes((d / "in.png").read_bytes()[:120])))),
    Case("file-zero-size", "files", "a PNG whose header says 0x0 pixels",
         E + "image in.png has zero size (0x0)",
         files_row(lambda d: (d / "in.png").write_bytes(png_bytes(0, 0, zlib.compress(b""))))),
    Case("file-huge-header", "files", "a 100-byte PNG whose header claims 100000x100000 pixels",
         E + "image in.png is 100000x100000 = 10000000000 pixels, over the pixel cap of 100000000 (set POSECORE_MAX_PIXELS to raise it)",
         files_row(lambda d: (d / "in.png").write_bytes(png_bytes(100_000, 100_000, zlib.compress(b"\x00" * 64))))),
    Case("file-unsupported-format", "files", "the input is `in.xyz`",
         E + f"unsupported image format '.xyz' for 'in.xyz': cannot read it (known: {extensions()})",
         files_row(lambda d: bar(d, "in.xyz"), ["pose", "in.xyz", "-s", "spec.json", "-o", "out.png"])),
    Case("file-no-extension", "files", "the input is `picture` (no extension)",
         E + "cannot tell the image format of 'picture': it has no extension",
         files_row(lambda d: bar(d, "picture"), ["pose", "picture", "-s", "spec.json", "-o", "out.png"])),
    Case("file-output-folder-missing", "files", "`-o nowhere/out.png`: the folder does not exist",
         E + "output folder does not exist: nowhere",
         files_row(bar, ["pose", "in.png", "-s", "spec.json", "-o", "nowhere/out.png"])),
    Case("file-output-is-folder", "files", "`-o out.png` where out.png is a folder",
         E + "output out.png is a folder, not a file",
         files_row(lambda d: (bar(d), (d / "out.png").mkdir()))),
    Case("file-output-is-input", "files", "`-o in.png`: the output is the input",
         E + "output in.png is the input file; refusing to overwrite it (use --force)",
         files_row(bar, ["pose", "in.png", "-s", "spec.json", "-o", "in.png"])),
    Case("file-output-is-input-via-path", "files", "`-o ./sub/../in.png`: the input under another name",
         E + "output sub/../in.png is the input file; refusing to overwrite it (use --force)",
         files_row(lambda d: (bar(d), (d / "sub").mkdir()), ["pose", "in.png", "-s", "spec.json", "-o", "./sub/../in.png"])),
    Case("file-output-is-input-forced", "files", "`-o in.png --force` (works: the input is replaced)",
         "", files_row(bar, ["pose", "in.png", "-s", "spec.json", "-o", "in.png", "--force"]),
         code=0, changes=("in.png",), check=lambda d: output_ok(d, "in.png")),
    Case("file-output-unknown-extension", "files", "`-o out.docx`",
         E + f"unsupported image format '.docx' for 'out.docx': cannot write it (known: {extensions()})",
         files_row(bar, ["pose", "in.png", "-s", "spec.json", "-o", "out.docx"])),
    Case("cli-missing-spec-option", "files", "`posecore pose in.png -o out.png` (no `-s`)",
         E + "the following arguments are required: -s/--spec",
         files_row(bar, ["pose", "in.png", "-o", "out.png"])),
    Case("limit-bad-env", "files", "`POSECORE_MAX_PIXELS=lots`",
         E + "POSECORE_MAX_PIXELS must be a whole number, got 'lots'",
         files_row(bar), env={"POSECORE_MAX_PIXELS": "lots"}),
    *ANIMATE_CASES,
]
CASES += psd_cases(Case, E, GOOD, write_spec, output_ok)  # the PSD rows (tests/psd_bad_input.py)
CASES += plugin_cases(Case, E, GOOD, write_spec, bar)  # plugin misuse (tests/plugin_bad_input.py)


def psd_cmd():
    return ["pose", "in.psd", "-s", "spec.json", "-o", "out.png"]


CASES += reliability_cases(sys.modules[__name__])  # issue 18's rows (tests/reliability_bad_input.py)


# --------------------------------------------------------------------------- running

def snapshot(d: Path) -> dict:
    out = {}
    for p in sorted(d.rglob("*")):
        rel = p.relative_to(d).as_posix()
        out[rel] = "dir" if p.is_dir() else "fifo" if p.is_fifo() else hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def run_cli(argv, cwd: Path, env_extra=None, timeout=300) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith("POSECORE_")}
    env.update(env_extra or {})
    return subprocess.run([sys.executable, "-m", "posecore", *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=timeout)


def assert_user_facing(stderr: str) -> None:
    """What every run must satisfy: no traceback and no internal error reach the user."""
    assert "Traceback" not in stderr, stderr
    assert "internal error" not in stderr, stderr


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_catalogue_row(case: Case, tmp_path: Path):
    argv = case.make(tmp_path)
    before = snapshot(tmp_path)
    proc = run_cli(argv, tmp_path, case.env)
    assert_user_facing(proc.stderr)
    assert proc.returncode == case.code, proc.stderr
    assert proc.stderr.rstrip("\n") == case.message
    assert proc.stderr.count("\n") == (1 if case.message else 0)
    after = snapshot(tmp_path)
    for name, digest in before.items():
        if name not in case.changes:
            assert after.get(name) == digest, f"{name} was modified"
    stray = set(after) - set(before) - set(case.changes)
    assert not stray, f"left behind: {sorted(stray)}"
    if case.code == 0:
        assert proc.stdout == ""
        case.check(tmp_path)
    else:
        assert not (tmp_path / "out.png").is_file() or "out.png" in before
        if case.check is not None:  # rows ended by a signal: what they must leave
            case.check(tmp_path)


def test_catalogue_is_big_enough():
    failing = [c for c in CASES if c.code == 2]
    assert len(CASES) >= 30 and len(failing) >= 30
    assert len({c.id for c in CASES}) == len(CASES)
    for c in CASES:
        if c.code == 2:
            assert c.message.startswith(E) and "\n" not in c.message
        else:
            assert c.check is not None, c.id


def test_even_odd_fill_rule():
    """The documented rule for self-intersecting lassos: a pentagram's centre is a hole."""
    from posecore.selection.lasso import rasterize_polygon
    c, r = np.array([50.0, 50.0]), 40.0
    star = [c + r * np.array([math.sin(a), -math.cos(a)]) for a in np.arange(5) * 4 * math.pi / 5]
    cov = rasterize_polygon(np.array(star), 100, 100)
    assert cov[50, 50] == 0.0            # enclosed twice: even, not selected
    assert cov[20, 50] == 1.0            # a point of the star: enclosed once
    bow = rasterize_polygon(np.array([[10, 10], [90, 90], [90, 10], [10, 90]], float), 100, 100)
    assert bow[50, 20] == 1.0 and bow[50, 80] == 1.0   # both lobes of a bow tie
    assert bow[15, 50] == 0.0 and bow[85, 50] == 0.0   # not the gaps between them


# --------------------------------------------------------------------------- the docs table

def docs_table() -> str:
    def cell(text):
        return text.replace("|", "\\|")

    def code(text):
        return f"`{cell(text)}`" if text else "*(nothing)*"

    lines = ["| # | id | input | exact message on stderr | exit |", "|---|---|---|---|---|"]
    for n, c in enumerate(CASES, 1):
        lines.append(f"| {n} | `{c.id}` | {cell(c.input)} | {code(c.message)} | {c.code} |")
    return "\n".join(lines)


def docs_section(text: str) -> str:
    assert BEGIN in text and END in text, f"{DOCS} has no {BEGIN} ... {END} section"
    return text.split(BEGIN, 1)[1].split(END, 1)[0].strip()


def test_docs_table():
    """docs/bad-input.md lists exactly these rows, messages and exit codes, in this order."""
    text = DOCS.read_text(encoding="utf-8")
    documented = docs_section(text)
    assert documented == docs_table(), (
        "docs/bad-input.md is out of date: run .venv/bin/python tests/test_bad_input.py --write-docs")
    ids = [line.split("|")[2].strip().strip("`") for line in documented.splitlines()[2:]]
    assert ids == [c.id for c in CASES]


def write_docs() -> None:
    text = DOCS.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    tail = rest.split(END, 1)[1]
    DOCS.write_text(f"{head}{BEGIN}\n{docs_table()}\n{END}{tail}", encoding="utf-8")


if __name__ == "__main__":
    if "--write-docs" in sys.argv:
        write_docs()
    elif "--probe" in sys.argv:  # print what each row really gives (for writing new rows)
        import tempfile
        for c in CASES:
            with tempfile.TemporaryDirectory() as t:
                argv = c.make(Path(t))
                p = run_cli(argv, Path(t), c.env)
                print(f"{c.id}: rc={p.returncode} {p.stderr.strip()!r}")
