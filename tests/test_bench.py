"""``posecore bench --quick`` runs and writes the documented records (no timing asserts)."""
from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

FIELDS = {"case", "baseline", "ours_s", "baseline_s", "ratio"}
CASE = re.compile(r"^(weights-\d+-\d+|weights-mesh-\d+|render-\d+|drag-\d+mp|fill-[\w*-]+|scale-[\w-]+|memory-\d+|animate-1mp-\d+(-webp)?|batch-\d+(-cold)?"
                  r"|pose-canvas-(\d+|fit)|pose-kid-\d+x\d+|pose-part-(\d+|fit))$")
BASELINES = {"paper-grid", "harmonic-grid", "libigl", "skimage", "remap", "inpaint-biharmonic", "fit", "limit-2GB",
             "pose-calls", "serial", "whole-canvas", "read-write", "fixed-canvas", "cv2.remap", "copyto"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "posecore", "bench", "--quick", "--json", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout, json.loads(out.read_text())


def test_quick_bench_writes_documented_records(quick):
    stdout, records = quick
    assert isinstance(records, list) and records
    for r in records:
        assert FIELDS <= set(r), r
    speed = [r for r in records if not r.get("kind")]  # records with a kind carry their own fields
    for r in speed:
        assert CASE.match(r["case"]), r["case"]
        assert r["baseline"] in BASELINES, r["baseline"]
        if r["ours_s"] is not None and r["baseline_s"] is not None:
            assert r["ours_s"] > 0 and r["baseline_s"] > 0
            assert r["ratio"] == pytest.approx(r["baseline_s"] / r["ours_s"])
    pairs = {(r["case"].split("-")[0], r["baseline"]) for r in speed}
    for want in [("weights", "paper-grid"), ("render", "skimage"), ("render", "remap"),
                 ("drag", "remap"), ("render", "cv2.remap"), ("render", "copyto"),
                 ("drag", "cv2.remap"), ("drag", "copyto"), ("scale", "fit"), ("memory", "limit-2GB")]:
        assert want in pairs, want
    # the human output is a markdown table
    assert "| case | baseline |" in stdout


@pytest.mark.needs_module("igl")
def test_quick_bench_weights_agree_with_libigl(quick):
    _, records = quick
    igl = [r for r in records if r["baseline"] == "libigl"]
    assert igl
    for r in igl:
        assert r["max_abs_diff"] <= 1e-8


def test_quick_bench_has_exponents_and_peak_memory(quick):
    _, records = quick
    scale = {r["case"]: r for r in records if r["case"].startswith("scale-")}
    assert "scale-render-pixels" in scale and isinstance(scale["scale-render-pixels"]["exponent"], float)
    mem = [r for r in records if r["case"].startswith("memory-")]
    assert mem and mem[0]["peak_mb"] > 0


def test_the_memory_row_reports_the_childs_own_peak():
    """A child spawned from a large process inherits its ``ru_maxrss``: the row must not."""
    import numpy as np

    from posecore_bench.scale import bench_memory
    held = np.ones(800 * 2**20 // 8)  # 800 MB resident in this (parent) process
    rec = bench_memory(quick=True)[0]
    assert held[-1] == 1.0
    # the 2048 px part's rig and warp: the part (64 MB) and its output are live at the peak
    assert rec["part_mb"] + rec["output_mb"] < rec["peak_mb"] < 700, rec


def test_compiled_cholesky_matches_a_direct_solve():
    import numpy as np

    from posecore_bench.common import blob_cage
    from posecore_bench.weights import textbook_harmonic
    from posecore.solvers.boundary import boundary_values
    from posecore.solvers.harmonic import solve_harmonic, triangulate

    C = blob_cage(17, 300)
    P, T, B = triangulate(C)
    g = boundary_values(P[B], C)
    W = solve_harmonic(P, T, B, g)
    # reference: the textbook cotangent Laplacian and one sparse direct solve
    ref = textbook_harmonic(P, T, B, g)
    assert np.abs(W - ref).max() < 1e-10
    assert np.abs(W @ C - P).max() < 1e-9          # linear precision
    assert np.abs(W.sum(1) - 1).max() < 1e-12       # partition of unity
    assert W.min() > -1e-12


def test_quick_bench_has_canvas_records_side_by_side(quick):
    """pose-canvas-<MP>: CLI, API, read+write alone (and the whole-canvas path) in one run."""
    _, records = quick
    canvas = {r["case"]: r for r in records if r["case"].startswith("pose-canvas-")}
    assert {"pose-canvas-1", "pose-canvas-2", "pose-canvas-fit"} <= set(canvas), sorted(canvas)
    for mp in (1, 2):
        r = canvas[f"pose-canvas-{mp}"]
        for mode in ("cli", "api", "rw", "full"):
            assert r[f"{mode}_wall_s"] > 0 and r[f"{mode}_cpu_s"] > 0 and r[f"{mode}_peak_mb"] > 0, mode
    assert isinstance(canvas["pose-canvas-fit"]["exponent_peak_mb_beyond_rw"], float)
    parts = [r for r in records if r["case"].startswith("pose-part-")]
    assert len(parts) == 3 and isinstance(parts[-1]["exponent"], float)


def test_quick_bench_rows_carry_spread_and_accuracy(quick):
    """Every timed row has min <= median <= max of its runs; every weights row has each
    solver's max |dw| against the fine reference, and the factorise-once grid is a row."""
    _, records = quick
    assert records[0]["kind"] == "meta" and records[0]["quick"] is True
    for r in records:
        for who in ("ours", "baseline"):
            if r.get(f"{who}_min_s") is not None:
                assert r[f"{who}_min_s"] <= r[f"{who}_s"] <= r[f"{who}_max_s"], r
                assert r[f"{who}_runs"] >= 1
            if r.get(f"{who}_samples") is not None:  # the runs in order, for the per-pair ratios
                runs = r[f"{who}_samples"]
                assert len(runs) == r[f"{who}_runs"], r
                assert min(runs) == pytest.approx(r[f"{who}_min_s"], rel=1e-3), r
                assert max(runs) == pytest.approx(r[f"{who}_max_s"], rel=1e-3), r
    interleaved = [r for r in records if r.get("ours_samples") and r.get("baseline_samples")]
    assert len(interleaved) >= 10, "rows timed by common.interleaved record both sides' runs"
    weights = [r for r in records if r["case"].startswith("weights-")]
    assert {"paper-grid", "harmonic-grid"} <= {r["baseline"] for r in weights}
    for r in weights:
        assert 0 < r["ours_max_dw"] < 0.1 and 0 < r["baseline_max_dw"] < 0.2, r


def test_accuracy_column_can_fail():
    """The fine reference against itself is 0; a deliberately coarse mesh is far off."""
    from types import SimpleNamespace

    from posecore_bench.common import as_cage, blob_cage
    from posecore_bench.weights import Accuracy, reference_weights
    from posecore.solvers.harmonic import HarmonicSolver

    C = blob_cage(10, 128)
    acc = Accuracy(C, quick=True)
    P, T, V = reference_weights(C, 100_000 // 8)
    assert acc.of_weights(SimpleNamespace(points=P, triangles=T, values=V))["max_dw"] < 1e-12
    fine = acc.of_weights(HarmonicSolver().solve(as_cage(C)))["max_dw"]
    coarse = acc.of_weights(HarmonicSolver().solve(as_cage(C), max_area=400.0))["max_dw"]
    assert coarse > 3 * fine, (coarse, fine)


def test_tables_regenerate_every_readme_from_the_quick_records(quick, tmp_path):
    """``python -m posecore_bench.tables`` writes every figure from one run's records, then --check passes;
    the records carry what every table needs (per-case pose and fill rows, the family's cases, times)."""
    import shutil
    from pathlib import Path

    from posecore_bench import figures, reproduce, tables
    _, records = quick
    kinds = {r.get("kind") for r in records}
    assert {"pose", "pose-family", "pose-family-case", "fill", "fill-summary", "fill-about"} <= kinds, kinds
    assert {"weights-igl", "fill", "pose", "pose-family"} <= {s["name"] for s in records[0]["sections"]}
    assert records[0]["total_s"] >= sum(s["seconds"] for s in records[0]["sections"]) - 1
    repo = Path(__file__).resolve().parents[1]
    for rel in [*tables.SECTIONS, *tables.WHOLE]:
        (tmp_path / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(repo / rel, tmp_path / rel)
    (tmp_path / "r.json").write_text(json.dumps(records))
    argv = [str(tmp_path / "r.json"), "--root", str(tmp_path)]
    assert tables.main(argv) == 0
    assert tables.main(argv + ["--check"]) == 0
    readme, results = (tmp_path / "README.md").read_text(), (tmp_path / "benchmarks" / "RESULTS.md").read_text()
    assert "quick run" in results
    for r in records:
        if r.get("ratio") is not None and not r.get("kind"):
            shown = f"{reproduce.fmt(r['ratio'], tables.ratio_range(r))}×"  # the digits its range supports
            assert shown in results and shown in readme, r
    # the run reproduces itself (every measured figure inside its range, the rest identical)
    assert tables.main(argv + ["--reproduce", str(tmp_path / "r.json")]) == 0
    pose = (tmp_path / "benchmarks" / "pose" / "README.md").read_text()
    for r in records:
        if r.get("kind") == "pose-family-case" and r["config"] == "default":
            assert f"| {r['case']} | {r['iou']:.3f} |" in pose, r
    fill = (tmp_path / "benchmarks" / "fill" / "README.md").read_text()
    for text in (readme, pose, fill):
        assert "records in this run" not in text  # every section had its records
    assert set(figures.names(readme)) == set(tables.SECTIONS["README.md"])
