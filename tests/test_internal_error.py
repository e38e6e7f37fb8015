"""A bug inside posecore reaches the user as exit 1 and one "internal error" line.

Bad input exits 2 (tests/test_bad_input.py); a bug must not look like bad input.  The bug
here is planted by a test-only plugin: a weight solver raising ``IndexError``, registered
through the same hook as any third-party solver.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from posecore.cli import main
from posecore.plugins import hookimpl, register_plugin, unregister_plugin

from test_bad_input import GOOD, W, H, bar_pixels, write_png

PLUGIN = "posecore-test-broken-solver"


class BrokenSolver:
    """A weight solver with a bug: it indexes past the end of the cage."""

    name = "test-broken"

    def solve(self, cage, *args, **kwargs):
        raise IndexError("index 5 is out of bounds for axis 0 with size 5")


class BrokenPlugin:
    @hookimpl
    def posecore_register_weight_solvers(self, register):
        register(BrokenSolver())


@pytest.fixture
def broken_solver():
    register_plugin(BrokenPlugin(), name=PLUGIN)
    yield "test-broken"
    unregister_plugin(PLUGIN)


@pytest.fixture
def case(tmp_path):
    write_png(tmp_path / "in.png", bar_pixels(W, H))
    (tmp_path / "spec.json").write_text(json.dumps({**GOOD, "solver": "test-broken"}))
    return tmp_path


def argv(d):
    return ["pose", str(d / "in.png"), "-s", str(d / "spec.json"), "-o", str(d / "out.png")]


def test_a_bug_exits_1_with_one_internal_error_line(broken_solver, case, capfd, monkeypatch):
    monkeypatch.delenv("POSECORE_DEBUG", raising=False)
    capfd.readouterr()
    code = main(argv(case))
    err = capfd.readouterr().err
    assert code == 1, err
    assert err.count("\n") == 1, err
    assert err.startswith("posecore: error: internal error: IndexError: index 5 is out of bounds"), err
    assert "POSECORE_DEBUG=1" in err and "Traceback" not in err
    assert not (case / "out.png").exists()


def test_posecore_debug_shows_the_traceback(broken_solver, case, monkeypatch):
    monkeypatch.setenv("POSECORE_DEBUG", "1")
    with pytest.raises(IndexError):
        main(argv(case))


def test_the_same_spec_without_the_bug_exits_0(case, capfd):
    """The planted bug is the only thing wrong: the built-in solver poses the same case."""
    (case / "spec.json").write_text(json.dumps({**GOOD, "solver": "harmonic"}))
    assert main(argv(case)) == 0, capfd.readouterr().err
    assert (case / "out.png").is_file()


def test_a_bug_in_a_fresh_process_exits_1(case):
    """As the user sees it: the process's exit status and stderr (no traceback)."""
    script = (
        "import sys; sys.path.insert(0, sys.argv[1]);"
        "from test_internal_error import BrokenPlugin, PLUGIN;"
        "from posecore.plugins import register_plugin; register_plugin(BrokenPlugin(), name=PLUGIN);"
        "from posecore.cli import main; sys.exit(main(sys.argv[2:]))")
    env = {k: v for k, v in os.environ.items() if not k.startswith("POSECORE_")}
    proc = subprocess.run([sys.executable, "-c", script, str(Path(__file__).parent),
                           *argv(case)], capture_output=True, text=True, timeout=300, env=env)
    assert proc.returncode == 1, proc.stderr
    assert proc.stderr.startswith("posecore: error: internal error: IndexError"), proc.stderr
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
