"""Planted bugs: does the test suite notice them?  (``python -m posecore_bench.mutations``)

Each mutation is one realistic bug (a wrong sign, a rounded coordinate, a missing
division, a coarser mesh, ...) written as an exact text replacement in one engine
file (``planted_bugs.json``: name, file, the bug, the tests to run first, old and new text).  For each, the source tree (``git ls-files``) is copied to a scratch folder, the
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


#: the planted bugs (a data file: name, path, why, tests, old, new)
PLANTED = Path(__file__).with_name("planted_bugs.json")
MUTATIONS = tuple(Mutation(**{**m, "tests": tuple(m["tests"])}) for m in json.loads(PLANTED.read_text()))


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
