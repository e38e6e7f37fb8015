"""``posecore bench --quick`` runs and writes the documented records (no timing asserts)."""
from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

FIELDS = {"case", "baseline", "ours_s", "baseline_s", "ratio"}
CASE = re.compile(r"^(weights-\d+-\d+|weights-mesh-\d+|render-\d+|drag-1mp|fill-[\w*-]+|scale-[\w-]+|memory-\d+|animate-1mp-\d+(-webp)?|batch-\d+(-cold)?)$")
BASELINES = {"paper-grid", "libigl", "skimage", "remap", "inpaint-biharmonic", "fit", "limit-2GB", "pose-calls",
             "serial"}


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
    speed = [r for r in records if r.get("kind") != "pose"]
    for r in speed:
        assert CASE.match(r["case"]), r["case"]
        assert r["baseline"] in BASELINES, r["baseline"]
        if r["ours_s"] is not None and r["baseline_s"] is not None:
            assert r["ours_s"] > 0 and r["baseline_s"] > 0
            assert r["ratio"] == pytest.approx(r["baseline_s"] / r["ours_s"])
    pairs = {(r["case"].split("-")[0], r["baseline"]) for r in speed}
    for want in [("weights", "paper-grid"), ("render", "skimage"), ("render", "remap"),
                 ("drag", "remap"), ("scale", "fit"), ("memory", "limit-2GB")]:
        assert want in pairs, want
    # the human output is a markdown table
    assert "| case | baseline |" in stdout


def test_quick_bench_weights_agree_with_libigl(quick):
    pytest.importorskip("igl")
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


def test_compiled_cholesky_matches_a_direct_solve():
    import numpy as np
    import scipy.sparse as sp
    from scipy.sparse.linalg import spsolve

    from posecore_bench.common import blob_cage
    from posecore.solvers.boundary import boundary_values
    from posecore.solvers.harmonic import solve_harmonic, triangulate

    C = blob_cage(17, 300)
    P, T, B = triangulate(C)
    g = boundary_values(P[B], C)
    W = solve_harmonic(P, T, B, g)
    # reference: the textbook cotangent Laplacian and one sparse direct solve
    n = len(P)
    rows, cols, vals = [], [], []
    for a, b, c in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        u, v = P[T[:, a]] - P[T[:, c]], P[T[:, b]] - P[T[:, c]]
        cot = (u * v).sum(1) / np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        rows += [T[:, a], T[:, b]]
        cols += [T[:, b], T[:, a]]
        vals += [0.5 * cot, 0.5 * cot]
    Wm = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    L = (sp.diags(np.asarray(Wm.sum(1)).ravel()) - Wm).tocsr()
    I = ~B
    ref = np.zeros_like(W)
    ref[B] = g
    ref[I] = spsolve(L[I][:, I].tocsc(), -(L[I][:, B] @ g))
    assert np.abs(W - ref).max() < 1e-10
    assert np.abs(W @ C - P).max() < 1e-9          # linear precision
    assert np.abs(W.sum(1) - 1).max() < 1e-12       # partition of unity
    assert W.min() > -1e-12
