"""Fixtures for the GIMP 3 tests: a GIMP profile with the plug-in, in the trixie chroot."""
from __future__ import annotations

import os
import subprocess

import pytest

from gimp_harness import REPO, Gimp, chroot_ready


@pytest.fixture(scope="session")
def gimp(tmp_path_factory) -> Gimp:
    why = chroot_ready()
    if why:
        if os.environ.get("CI"):
            pytest.fail(f"GIMP 3 is required in CI: {why}")
        pytest.skip(why)
    # the chroot's copy of posecore must be the code under test
    sync = subprocess.run(["bash", str(REPO / ".ci/setup-gimp.sh"), "--sync"],
                          capture_output=True, text=True, timeout=900, stdin=subprocess.DEVNULL)
    assert sync.returncode == 0, sync.stderr[-3000:]
    return Gimp(tmp_path_factory.mktemp("gimp"))




def pytest_terminal_summary(terminalreporter):
    from gimp_harness import REPO
    shots = REPO / "artifacts" / "gimp"
    if shots.is_dir() and any(shots.glob("*.png")):
        terminalreporter.write_line(f"GIMP dialog screenshots: {shots}")
