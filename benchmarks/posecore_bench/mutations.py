"""Planted bugs: does the test suite notice them?  (``python -m posecore_bench.mutations``)

Each mutation is one realistic bug (a wrong sign, a rounded coordinate, a missing
division, a coarser mesh, ...) written as an exact text replacement in one engine
file.  For each, the source tree (``git ls-files``) is copied to a scratch folder, the
bug planted there, and pytest runs on the scratch copy (``PYTHONPATH`` puts the copy
before the editable install) with ``-x``: the mutation is *killed* when a test fails.

``--scope targeted`` (default) runs the tests named with the mutation first and stops
there; ``--scope core`` continues with every non-adapter test (no Krita, GIMP, service,
fuzzers or benchmarks) when the targeted ones pass.  The survivors are written to
``benchmarks/MUTATIONS.md``.  Not part of ``./dev test``: a mutation run takes minutes
per mutation on the 2-core machine.

    python -m posecore_bench.mutations [--scope targeted|core] [--only NAME ...] [--list]
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
REPORT = ROOT / "benchmarks" / "MUTATIONS.md"
#: the results behind the report (``--only`` runs update their rows in it)
RECORDS = ROOT / "benchmarks" / "mutations.json"
#: the non-adapter tests (``--scope core``): everything but the real applications, the
#: service, the fuzzers (minutes each) and the benchmarks' own tests
CORE_EXCLUDE = ("tests/gimp", "tests/krita", "tests/krita_interop", "tests/service", "tests/test_fuzz.py",
                "tests/test_fuzz_psd.py", "tests/test_bench.py", "tests/test_batch.py", "tests/test_animate.py")


@dataclass(frozen=True)
class Mutation:
    name: str
    path: str
    old: str
    new: str
    tests: tuple[str, ...]
    why: str


MUTATIONS = (
    Mutation("internal-error-exit-2", "posecore/cli.py",
             '(set POSECORE_DEBUG=1 for a traceback)", file=sys.stderr)\n        return 1',
             '(set POSECORE_DEBUG=1 for a traceback)", file=sys.stderr)\n        return 2',
             ("tests/test_internal_error.py",), "a bug reported like bad input (exit 2)"),
    Mutation("nearest-sampling", "posecore/warpers/raster.py",
             "            tx = fx - ix\n            ty = fy - iy\n",
             "            tx = 1.0 if fx - ix >= 0.5 else 0.0\n            ty = 1.0 if fy - iy >= 0.5 else 0.0\n",
             ("tests/test_subpixel.py", "tests/test_deform.py"), "nearest-neighbour instead of bilinear"),
    Mutation("sample-half-pixel-shift", "posecore/warpers/raster.py",
             "fx = coords[r, c, 0] - 0.5 - sx0", "fx = coords[r, c, 0] - sx0",
             ("tests/test_subpixel.py", "tests/test_deform.py"), "pixel centres forgotten in x"),
    Mutation("coarse-mesh", "posecore/solvers/harmonic.py",
             "TARGET_TRIANGLES = 4000", "TARGET_TRIANGLES = 150",
             ("tests/test_mesh_resolution.py", "tests/test_weights.py"), "~240 triangles instead of ~6300"),
    Mutation("raster-cracks", "posecore/warpers/raster.py",
             "if w0 >= -EPS and w1 >= -EPS and w2 >= -EPS:", "if w0 > EPS and w1 > EPS and w2 > EPS:",
             ("tests/test_subpixel.py", "tests/test_deform.py"), "pixels on shared edges left out (cracks)"),
    Mutation("boundary-hat-reversed", "posecore/solvers/boundary.py",
             "values[rows, edge] = 1.0 - t", "values[rows, edge] = t",
             ("tests/test_weights.py",), "boundary values not the piecewise-linear hats"),
    Mutation("hidden-layers-shown", "posecore/document.py",
             "        if not base.visible:\n            continue  # a hidden base",
             "        if False:\n            continue  # a hidden base",
             ("tests/test_ora_merged.py", "tests/test_layers.py", "tests/test_blend.py"),
             "hidden layers composited"),
    Mutation("multiply-is-screen", "posecore/blend.py",
             "def _multiply(b, s):\n    return b * s", "def _multiply(b, s):\n    return b + s - b * s",
             ("tests/test_blend.py", "tests/test_ora_merged.py"), "a wrong blend formula"),
    Mutation("hard-cut", "posecore/pipeline.py",
             "remaining = (remaining * (1.0 - cov)).astype(np.float32)",
             "remaining = (remaining * (cov < 0.5)).astype(np.float32)",
             ("tests/test_repose.py", "tests/test_clean_edges.py", "tests/test_selection.py"),
             "the part cut with a hard mask: a fringe at the antialiased edge"),
    Mutation("vacated-threshold", "posecore/pipeline.py",
             "VACATED = 1.0 / 512", "VACATED = 0.5",
             ("tests/test_repose.py", "tests/test_fillers.py", "tests/test_clean_edges.py"),
             "half-vacated pixels left unfilled"),
    Mutation("fold-check-sign", "posecore/pipeline.py",
             "return bool(np.any(np.sign(r) * q < -1e-9))", "return bool(np.any(np.sign(r) * q > 1e-9))",
             ("tests/test_folds.py", "tests/test_deform.py"), "fold warning inverted"),
    Mutation("no-rename", "posecore/formats/__init__.py",
             "            os.replace(tmp, path)\n", "            shutil.copyfile(tmp, path)\n",
             ("tests/test_atomic_writes.py",), "output written in place instead of renamed (needs shutil)"),
    Mutation("straight-unclipped", "posecore/pixels.py",
             "return values.astype(np.float32) / np.float32(SCALE[fmt.dtype])",
             "return values.astype(np.float32) / np.float32(SCALE[fmt.dtype] + 1)",
             ("tests/test_formats.py", "tests/test_samples.py"), "off-by-one scale (255 -> 256)"),
    Mutation("posed-box-tight", "posecore/warpers/mesh.py",
             "x1 = min(int(math.ceil(points[:, 0].max())) + 1, width)",
             "x1 = min(int(math.floor(points[:, 0].max())), width)",
             ("tests/test_deform.py", "tests/test_repose.py", "tests/test_subpixel.py"),
             "the posed part's box cut short on the right (equivalent while the cage keeps its 2 px margin)"),
    Mutation("default-joint-rule-moved", "posecore/spec.py",
             '"cage_generator": "bones-rigid", "joint_rule": "neighbours"}',
             '"cage_generator": "bones-rigid", "joint_rule": "moved"}',
             ("tests/test_joint_rule.py", "tests/test_pose_accuracy.py"), "the weaker joint rule as default"),
)


def scratch_copy(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    for rel in filter(None, files.decode().split("\0")):
        src = ROOT / rel
        if src.is_file():
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def plant(tree: Path, m: Mutation) -> None:
    path = tree / m.path
    text = path.read_text()
    if text.count(m.old) != 1:
        raise SystemExit(f"mutation {m.name}: the text to replace occurs {text.count(m.old)} times in {m.path}")
    text = text.replace(m.old, m.new)
    if m.name == "no-rename" and "import shutil" not in text:
        text = text.replace("import os\n", "import os\nimport shutil\n", 1)
    path.write_text(text)


def pytest(tree: Path, targets, env, extra=()) -> tuple[int, str]:
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "--basetemp",
           str(tree / ".pytest-tmp"), *extra, *targets]
    proc = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    lines = [ln for ln in proc.stdout.splitlines() if ln.strip()]
    failed = next((ln for ln in lines if ln.startswith(("FAILED", "ERROR"))), lines[-1] if lines else "")
    return proc.returncode, failed


def run_one(m: Mutation, scope: str) -> dict:
    with tempfile.TemporaryDirectory(prefix=f"posecore-mut-{m.name}-") as t:
        tree = Path(t)
        scratch_copy(tree)
        plant(tree, m)
        paths = [str(tree)] + [str(p) for p in sorted((tree / "plugins").glob("*")) if p.is_dir()]
        env = {k: v for k, v in os.environ.items() if not k.startswith("POSECORE_")}
        env["PYTHONPATH"] = os.pathsep.join(paths + [str(tree / "benchmarks")])
        env.pop("CI", None)
        t0 = time.perf_counter()
        code, line = pytest(tree, m.tests, env)
        stage = "targeted"
        if code == 0 and scope == "core":
            stage = "core"
            code, line = pytest(tree, ["tests"], env, [f"--ignore={p}" for p in CORE_EXCLUDE])
        return {"name": m.name, "killed": code == 1, "exit": code, "stage": stage, "by": line,
                "seconds": time.perf_counter() - t0, "why": m.why, "path": m.path}


def report(results: list[dict], scope: str) -> str:
    killed = sum(r["killed"] for r in results)
    lines = ["# Planted bugs (mutation run)", "",
             f"`python -m posecore_bench.mutations --scope {scope}` "
             f"({time.strftime('%Y-%m-%d')}): {killed} of {len(results)} killed.", "",
             "A mutation is killed when pytest exits 1 (a test failed); exit 2-5 (collection error, "
             "interrupted, ...) counts as not killed.", "",
             "| mutation | file | bug | killed | stage | first failure | s |", "|---|---|---|---|---|---|---|"]
    for r in results:
        by = r["by"].replace("|", "\\|")[:110]
        lines.append(f"| {r['name']} | `{r['path']}` | {r['why']} | {'yes' if r['killed'] else '**no**'} "
                     f"| {r['stage']} | {by} | {r['seconds']:.0f} |")
    survivors = [r["name"] for r in results if not r["killed"]]
    lines += ["", "Survivors: " + (", ".join(survivors) if survivors else "none") + "."]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m posecore_bench.mutations", description=__doc__.splitlines()[0])
    ap.add_argument("--scope", choices=("targeted", "core"), default="targeted")
    ap.add_argument("--only", nargs="+", metavar="NAME")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--report", default=str(REPORT), help="markdown file to write (default benchmarks/MUTATIONS.md)")
    args = ap.parse_args(argv)
    chosen = [m for m in MUTATIONS if not args.only or m.name in args.only]
    if args.list:
        for m in chosen:
            print(f"{m.name:<26} {m.path:<30} {m.why}")
        return 0
    results = []
    for m in chosen:
        r = run_one(m, args.scope)
        print(f"{m.name}: {'killed' if r['killed'] else 'SURVIVED'} ({r['stage']}, {r['seconds']:.0f} s) {r['by']}",
              flush=True)
        results.append(r)
    if args.only and RECORDS.exists():  # update these rows of the last full run
        fresh = {r["name"]: r for r in results}
        old = {r["name"]: r for r in json.loads(RECORDS.read_text())}
        results = [fresh.get(m.name, old.get(m.name)) for m in MUTATIONS if m.name in fresh or m.name in old]
    RECORDS.write_text(json.dumps(results, indent=1))
    Path(args.report).write_text(report(results, args.scope))
    return 0 if all(r["killed"] for r in results) else 1


if __name__ == "__main__":
    sys.exit(main())
