"""Issue 18 beyond the catalogue rows: the memory budget's estimate and its peak, 0x0 PSD
layer records, the rig's place in an ORA, the lasso rasterizer, temp names."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile
import zlib
from pathlib import Path

import numpy as np
import pytest

import posecore
from posecore.errors import PosecoreError
from posecore.formats import temp_prefix
from posecore.geometry import points_in_polygon
from posecore.limits import (STORED_COPIES, WINDOW_BYTES_PER_PIXEL, WORKING_BYTES_PER_LAYER_PIXEL, Limits,
                             available_memory, estimate_peak_bytes)
from posecore.selection.lasso import ROOKS, SAMPLES, rasterize_polygon

from psd_bad_input import bomb as psd_bomb, good_psd, with_rect
from psd_samples import psd_encode
from reliability_bad_input import ora
from test_bad_input import GOOD, bar_pixels, png_bytes, write_png, write_spec

MB = 1024 * 1024


def peak_of_cli(argv, cwd: Path, env: dict) -> tuple[int, str, int]:
    """(exit code, stderr, peak RSS in MB) of ``posecore argv`` run in a fresh process."""
    code = ("import resource, subprocess, sys\n"
            f"p = subprocess.run([sys.executable, '-m', 'posecore', *{argv!r}], capture_output=True, text=True)\n"
            "print(p.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss // 1024)\n"
            "sys.stderr.write(p.stderr)\n")
    base = {k: v for k, v in os.environ.items() if not k.startswith("POSECORE_")}
    proc = subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True,
                          env={**base, **env}, timeout=300)
    rc, peak = map(int, proc.stdout.split())
    return rc, proc.stderr, peak


@pytest.mark.parametrize("kind", ["png", "ora", "psd-layers", "psd-zip-bomb"])
def test_a_refused_bomb_peaks_under_200_mb(tmp_path, kind):
    """The header is checked before the numerical stack loads: a refused bomb stays small."""
    write_spec(tmp_path, GOOD)
    blank = png_bytes(10_000, 10_000, zlib.compress(b"\x00" * 64))
    if kind == "png":
        name = "in.png"
        (tmp_path / name).write_bytes(blank)
    elif kind == "ora":
        name = "in.ora"
        ora(tmp_path / name, 10_000, 10_000, [(f"l{i}", blank) for i in range(4)])
    elif kind == "psd-layers":
        name = "in.psd"
        (tmp_path / name).write_bytes(with_rect(good_psd(), "Figure", 0, 0, 9000, 9000))
    else:
        name = "in.psd"
        (tmp_path / name).write_bytes(psd_bomb())
    rc, err, peak = peak_of_cli(["pose", name, "-s", "spec.json", "-o", "out.png"], tmp_path,
                                {"POSECORE_MAX_MEMORY": str(512 * MB)})  # (a 10000x10000 PNG fits 1 GiB)
    assert rc == 2 and err.count("\n") == 1 and err.startswith("posecore: error: "), err
    assert "memory budget" in err or "size cap" in err, err
    assert peak <= 200, f"peak {peak} MB"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([name, "spec.json"])


def test_estimate_is_one_closed_form():
    w, h = 300, 200
    layers = [(w, h, 4, "uint8"), (100, 50, 4, "uint16")]
    expect = ((w * h + 100 * 50) * WORKING_BYTES_PER_LAYER_PIXEL + w * h * 4
              + w * h * WINDOW_BYTES_PER_PIXEL)
    assert estimate_peak_bytes(w, h, layers, parts=1) == expect
    # the parts cost their work window: the whole canvas when unknown, else the window's pixels
    window = (50, 20, 150, 80)
    assert estimate_peak_bytes(w, h, layers, work=window) == expect - (w * h - 100 * 60) * WINDOW_BYTES_PER_PIXEL
    assert estimate_peak_bytes(w, h, (), parts=1) == w * h * WINDOW_BYTES_PER_PIXEL
    # a flat image is kept in its stored dtype
    flat = estimate_peak_bytes(w, h, [(w, h, 4, "uint16")], work=window, flat=True)
    assert flat == int(w * h * 8 * STORED_COPIES) + 100 * 60 * WINDOW_BYTES_PER_PIXEL


def test_memory_budget_default_and_variable():
    default = Limits.from_env({}).max_memory
    assert 0 < default <= available_memory()
    assert Limits.from_env({"POSECORE_MAX_MEMORY": "123456789"}).max_memory == 123456789
    with pytest.raises(PosecoreError, match="POSECORE_MAX_MEMORY must be a whole number"):
        Limits.from_env({"POSECORE_MAX_MEMORY": "4G"})
    small = Limits(max_memory=10 * MB)
    small.check_memory(100, 100, [(100, 100, 4, "uint8")])
    with pytest.raises(PosecoreError, match=r"about 21 MB to pose \(300x300 canvas, 1 layer, 3 parts\), "
                                            r"over the memory budget of 10 MB"):
        small.for_parts(3).check_memory(300, 300, [(300, 300, 4, "uint8")])


def test_the_cli_budget_counts_the_spec_window(tmp_path, capsys, monkeypatch):
    """The same image passes with a lasso's part and is refused when a part may select anywhere
    (by the layer's alpha: its window is the canvas), from the estimate."""
    from posecore.cli import main
    from posecore.limits import work_box
    for k in list(os.environ):
        if k.startswith("POSECORE_"):
            monkeypatch.delenv(k)
    big = np.zeros((400, 600, 4), np.uint8)  # the bar's picture on a bigger canvas
    big[:80, :120] = bar_pixels()
    write_png(tmp_path / "in.png", big)
    need_one = estimate_peak_bytes(600, 400, [(600, 400, 4, "uint8")], 1, work=work_box(GOOD), flat=True)
    assert need_one < estimate_peak_bytes(600, 400, [(600, 400, 4, "uint8")], 1, flat=True)
    monkeypatch.setenv("POSECORE_MAX_MEMORY", str(need_one + 1))
    write_spec(tmp_path, GOOD)
    assert main(["pose", str(tmp_path / "in.png"), "-s", str(tmp_path / "spec.json"),
                 "-o", str(tmp_path / "out.png")]) == 0
    anywhere = dict(GOOD["parts"][0], name="anywhere", selection=[{"op": "add", "alpha": 0.5}])
    write_spec(tmp_path, {**GOOD, "parts": [GOOD["parts"][0], anywhere]})
    assert main(["pose", str(tmp_path / "in.png"), "-s", str(tmp_path / "spec.json"),
                 "-o", str(tmp_path / "out2.png")]) == 2
    assert "2 parts), over the memory budget" in capsys.readouterr().err


def test_psd_with_0x0_layer_records_reads(tmp_path):
    """Adjustment and empty layers have 0x0 records: skipped in the header rows, never refused."""
    from posecore_psd import header_rows
    composite, layers = np.zeros((80, 120, 4), np.uint8), []
    composite[...] = (240, 230, 200, 255)
    layers = [("Backdrop", 0, 0, composite.copy()), ("Empty", 0, 0, np.zeros((0, 0, 4), np.uint8)),
              ("Invert", 0, 0, np.zeros((0, 0, 4), np.uint8))]
    path = tmp_path / "in.psd"
    path.write_bytes(psd_encode(120, 80, composite, layers, hidden=("Invert",), tagged={"Invert": {b"nvrt": b""}}))
    rows = header_rows(path, Limits())
    assert rows[0][:2] == (120, 80) and all(w and h for w, h, _, _ in rows) and len(rows) == 2
    doc = posecore.read_document(path, Limits(max_memory=64 * MB))
    assert (doc.width, doc.height) == (120, 80)
    assert len(list(doc.root.children)) == 3


def test_rig_lives_at_posecore_rig_json_in_an_ora(tmp_path, capsys):
    from posecore.cli import main
    write_png(tmp_path / "in.png", bar_pixels())
    write_spec(tmp_path, GOOD)
    assert main(["pose", str(tmp_path / "in.png"), "-s", str(tmp_path / "spec.json"),
                 "-o", str(tmp_path / "out.ora")]) == 0
    names = zipfile.ZipFile(tmp_path / "out.ora").namelist()
    assert "posecore/rig.json" in names and not any(n.startswith("posecore/posecore/") for n in names)
    doc = posecore.read_document(tmp_path / "out.ora")
    assert json.loads(doc.attachments[posecore.pipeline.RIG_ATTACHMENT])["layers"]
    # posing the output again starts from the original (the rig is found and dropped)
    assert main(["pose", str(tmp_path / "out.ora"), "-s", str(tmp_path / "spec.json"),
                 "-o", str(tmp_path / "again.ora")]) == 0
    again = posecore.read_document(tmp_path / "again.ora")
    assert [c.name for c in again.root.children] == [c.name for c in doc.root.children]


def test_legacy_rig_place_is_still_read():
    from posecore.pipeline import restore_original
    doc = posecore.read_document  # noqa: F841 (the module is loaded)
    layer = posecore.Layer("bar", np.zeros((4, 4, 4), np.float32))
    hidden = posecore.Layer("bar", np.zeros((4, 4, 4), np.float32), visible=False)
    made = posecore.Layer("bar (posed)", np.zeros((4, 4, 4), np.float32))
    rig = json.dumps({"layers": [{"source": "bar", "filled": "bar (posed)", "parts": []}]}).encode()
    d = posecore.Document(4, 4, posecore.Group(children=(made, hidden)), posecore.PixelFormat("uint8", 4, True),
                          {"posecore/rig.json": rig})
    back = restore_original(d)
    assert [c.name for c in back.root.children] == [layer.name] and back.root.children[0].visible
    assert back.attachments == {}


@pytest.mark.parametrize("seed", range(6))
def test_lasso_rasterizer_matches_the_crossing_test(seed):
    """Every pixel's coverage is the mean of its 16 samples by the even-odd crossing test."""
    rng = np.random.default_rng(seed)
    h, w = 23, 31
    poly = rng.uniform(-5, 35, (int(rng.integers(3, 30)), 2))
    cov = rasterize_polygon(poly, h, w)
    ys, xs = np.mgrid[0:h, 0:w]
    samples = np.column_stack([(xs.ravel()[:, None] + ROOKS[None, :, 0]).ravel(),
                               (ys.ravel()[:, None] + ROOKS[None, :, 1]).ravel()])
    expect = points_in_polygon(samples, poly).reshape(h * w, SAMPLES).mean(axis=1).reshape(h, w)
    assert np.array_equal(cov, expect.astype(np.float32))


def test_temp_names_fit_in_255_bytes():
    for name in ["o" * 250 + ".png", "é" * 125 + ".png", "a.png"]:
        temp = temp_prefix(name, ".png") + "x" * 8 + ".png"
        assert len(os.fsencode(temp)) <= 255
    assert temp_prefix("a.png", ".png") == ".a.png."
