"""Helpers shared by the top-level tests (import as ``from helpers import SAMPLES``)."""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "posecore" / "samples"


def run_kritarunner(module: str, function: str, *, env: dict, cwd, log, out, timeout: float) -> dict:
    """Run ``kritarunner -s MODULE -f FUNCTION`` and return the JSON result it wrote to ``out``.

    kritarunner always exits 0, so success is judged by the result file: a missing file
    (a crash), a timeout, or ``"ok": false`` fail the calling test with Krita's log.
    """
    import json
    import shutil
    import subprocess

    import pytest

    exe = shutil.which("kritarunner")
    assert exe, "kritarunner is not installed (.ci/setup-krita.sh installs Debian's krita)"
    with open(log, "wb") as fh:
        try:
            subprocess.run([exe, "-s", module, "-f", function], env=env, cwd=cwd,
                           stdin=subprocess.DEVNULL, stdout=fh, stderr=subprocess.STDOUT,
                           timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            pytest.fail(f"kritarunner {function} did not finish in {timeout} s; log: {log}")
    if not Path(out).exists():
        tail = Path(log).read_text(errors="replace")[-4000:]
        pytest.fail(f"kritarunner {function} wrote no result (crashed?); log tail:\n{tail}")
    result = json.loads(Path(out).read_text())
    if not result.get("ok"):
        pytest.fail(f"scenario {function} failed inside Krita:\n{result.get('error')}")
    return result


def require(reason: str):
    """A needed part is missing: skip on a developer's machine, fail under ``CI=true``."""
    import os

    import pytest
    if os.environ.get("CI"):
        pytest.fail(f"CI=true and {reason}", pytrace=False)
    pytest.skip(reason)


def require_mapfill(what: str, feature: str) -> None:
    """Skip unless ``posecore.warpers._mapfill`` runs ``what`` here: it must be built on x86-64
    Linux (fail there when it is not), and the CPU must have ``feature`` ("avx2" or "fma")."""
    import platform
    import sys

    import pytest

    from posecore.warpers import maps
    if maps._mapfill is None:
        if sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64"):
            pytest.fail("posecore.warpers._mapfill is not built: pip install -e . (or setup.py build_ext --inplace)")
        pytest.skip(f"the C {what} is built on x86-64 only")
    if not getattr(maps._mapfill, f"has_{feature}")():
        pytest.skip(f"this CPU has no {feature.upper()}: the C {what} does not run")


def sample_rigs() -> list:
    """The rigs of both samples' pose specs (hard-edged line art: the worst case for sampling errors)."""
    import posecore
    out = []
    for name in ("kid_01", "man_01"):
        doc = posecore.read_document(SAMPLES / f"{name}.png")
        spec = posecore.load_spec(SAMPLES / f"{name}.pose.json")
        out += list(posecore.apply_spec(doc, spec).rigs)
    return out
