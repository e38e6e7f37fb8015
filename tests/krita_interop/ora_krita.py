"""Running an OpenRaster scenario inside the real Krita (``kritarunner``), headless.

``kritarunner -s MODULE -f FUNCTION`` starts Krita without a window, imports
MODULE from ``PYTHONPATH`` and calls FUNCTION.  It exits 0 whatever happens, so
the scenario writes a JSON result file; no file (or ``ok`` false) is a failure
that shows Krita's log.  Each run gets its own HOME and XDG folders.
"""
from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

from helpers import run_kritarunner

import pytest

HERE = Path(__file__).resolve().parent
KRITARUNNER = shutil.which("kritarunner")
TIMEOUT = 900  # seconds; a 2-core CI machine is slow and noisy (a normal run takes ~15 s)


class KritaSession:
    def __init__(self, root: Path):
        self.root = root
        self.home = root / "home"
        for d in (self.home / ".local" / "share", self.home / ".config", root / "run"):
            d.mkdir(parents=True, exist_ok=True)
        os.chmod(root / "run", 0o700)

    def env(self, payload: Path, result: Path) -> dict:
        env = {k: v for k, v in os.environ.items()
               if not k.startswith(("PYTHON", "VIRTUAL_ENV", "QT_", "XDG_"))}
        env.update({
            "HOME": str(self.home),
            "XDG_DATA_HOME": str(self.home / ".local" / "share"),
            "XDG_CONFIG_HOME": str(self.home / ".config"),
            "XDG_RUNTIME_DIR": str(self.root / "run"),
            "QT_QPA_PLATFORM": "offscreen",
            "PYTHONPATH": str(HERE),
            "ORA_INTEROP_IN": str(payload),
            "ORA_INTEROP_OUT": str(result),
            "OMP_NUM_THREADS": "2",
        })
        return env

    def run(self, function: str, **payload) -> dict:
        assert KRITARUNNER, "kritarunner is not installed (.ci/setup-krita.sh installs Debian's krita)"
        work = self.root / function
        work.mkdir(parents=True, exist_ok=True)
        inp, out, log = work / "payload.json", work / "result.json", work / "krita.log"
        inp.write_text(json.dumps(payload))
        if out.exists():
            out.unlink()
        return run_kritarunner("ora_scenarios", function, env=self.env(inp, out), cwd=work, log=log, out=out,
                               timeout=TIMEOUT)
