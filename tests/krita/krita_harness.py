"""Running scenarios inside the real Krita (Debian's ``kritarunner``), headless.

``kritarunner -s MODULE -f FUNCTION`` starts Krita's application without a
window, imports MODULE from ``PYTHONPATH`` and calls FUNCTION; it exits 0
whatever happens, so each scenario writes a JSON result file that the test
reads (a missing file is a failure with Krita's log attached).

Every run gets its own HOME / XDG folders, and the plugin is installed there
with ``posecore.install_krita.install`` — the scenarios import the installed
copy, so the installer and its config are exercised too.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from helpers import run_kritarunner

import pytest

REPO = Path(__file__).resolve().parents[2]
SCRIPTS = Path(__file__).resolve().parent / "scripts"
ARTIFACTS = REPO / "artifacts" / "krita"
KRITARUNNER = shutil.which("kritarunner")
TIMEOUT = 1500  # seconds for one Krita run (a 2-core CI machine is slow and noisy)


class KritaRun:
    def __init__(self, root: Path):
        self.root = root
        self.home = root / "home"
        self.data = self.home / ".local" / "share"
        self.config = self.home / ".config"
        self.resources = self.data / "krita"
        for d in (self.data, self.config, root / "run"):
            d.mkdir(parents=True, exist_ok=True)
        os.chmod(root / "run", 0o700)
        from posecore.install_krita import install
        self.install_report = install(str(self.resources), str(self.config / "kritarc"))
        self.pykrita = self.resources / "pykrita"

    def env(self, extra=None) -> dict:
        env = {k: v for k, v in os.environ.items()
               if not k.startswith(("PYTHON", "VIRTUAL_ENV", "QT_", "XDG_"))}
        env.update({
            "HOME": str(self.home), "XDG_DATA_HOME": str(self.data),
            "XDG_CONFIG_HOME": str(self.config), "XDG_RUNTIME_DIR": str(self.root / "run"),
            "QT_QPA_PLATFORM": "offscreen",
            "PYTHONPATH": os.pathsep.join([str(SCRIPTS), str(self.pykrita)]),
            "POSECORE_TEST_REPO": str(REPO),
            "OMP_NUM_THREADS": "2",
        })
        if extra:
            env.update(extra)
        return env

    def run(self, function: str, payload: dict, module: str = "krita_scenarios", extra_env=None) -> dict:
        """Run ``module.function`` in kritarunner with ``payload``; return its result dict."""
        assert KRITARUNNER, "kritarunner is not installed (.ci/setup-krita.sh installs Debian's krita)"
        work = self.root / function
        work.mkdir(exist_ok=True)
        inp, out, log = work / "payload.json", work / "result.json", work / "krita.log"
        inp.write_text(json.dumps(payload))
        if out.exists():
            out.unlink()
        env = self.env({"POSECORE_TEST_IN": str(inp), "POSECORE_TEST_OUT": str(out),
                        **(extra_env or {})})
        return run_kritarunner(module, function, env=env, cwd=work, log=log, out=out,
                               timeout=TIMEOUT)


def posecore_cli(*args, cwd=None) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("posecore")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "posecore"]
    return subprocess.run(cmd + list(args), cwd=cwd, capture_output=True, text=True, timeout=900)


def venv_site() -> str:
    return sysconfig.get_paths()["purelib"]
