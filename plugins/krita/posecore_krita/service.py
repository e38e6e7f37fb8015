"""posecore's worker process, as the docker starts it.

Krita's own Python (any Krita 5 build, Python 3.8+) never imports posecore, numpy or scipy: the
engine runs as ``python -m posecore.service`` in posecore's own environment, the interpreter
that ``posecore install krita`` recorded in ``config.json`` (``POSECORE_PYTHON`` overrides it).
The docker talks to it only through ``posecore_client.py``, the service's standard-library
client that the installer copies into this package; pixels travel in shared memory.
"""
from __future__ import annotations

import json
import os
import threading
from pathlib import Path

HERE = Path(__file__).resolve().parent
CONFIG = HERE / "config.json"
REINSTALL = ("Run 'posecore install krita' from the environment posecore is installed in, "
             "then restart Krita.")


def read_config(path: Path | None = None) -> dict:
    path = path or CONFIG
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}
    except (OSError, ValueError):
        return {"error": f"the plugin's settings file {path} is unreadable"}


def python_path(config: dict | None = None) -> str:
    """The interpreter posecore runs in, or raises a one-paragraph RuntimeError."""
    config = read_config() if config is None else config
    if "error" in config:
        raise RuntimeError(f"posecore: {config['error']}. {REINSTALL}")
    python = os.environ.get("POSECORE_PYTHON") or config.get("python")
    if not python:
        raise RuntimeError(f"posecore is not set up for this plugin. {REINSTALL}")
    if not os.path.exists(python):
        raise RuntimeError(f"posecore's Python {python} does not exist any more. {REINSTALL}")
    return python


class Service:
    """Starts the worker on a thread (Krita's start-up never waits for it)."""

    def __init__(self):
        self.client = None
        self.error = ""
        self.ready = threading.Event()
        threading.Thread(target=self._start, name="posecore-start", daemon=True).start()

    def _start(self):
        try:
            from . import posecore_client
        except ImportError:
            self.error = f"the plugin's posecore_client.py is missing. {REINSTALL}"
            self.ready.set()
            return
        try:
            self.client = posecore_client.Client(python_path())
        except Exception as exc:  # ServiceError, RuntimeError: one paragraph for the user
            self.error = str(exc).strip() or type(exc).__name__
        self.ready.set()

    @property
    def info(self) -> dict:
        return self.client.info if self.client is not None else {}

    def close(self):
        if self.client is not None:
            self.client.close()
