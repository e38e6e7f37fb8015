"""posecore's worker process, as the plug-in starts it.

The worker is ``python -m posecore.service`` in posecore's own environment: the interpreter
``posecore install gimp`` recorded in ``posecore.json`` (``POSECORE_PYTHON`` overrides it).  The
plug-in talks to it only through ``posecore_client.py``, the service's standard-library client,
which the installer copies beside this file; the choices the procedure registers (modes,
hole-fillers, the default fill) were recorded by the installer from the same service, so GIMP
can register the procedure without starting posecore.
"""
import json
import os

from pathpick import UserError

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, "posecore.json")
REINSTALL = "run `posecore install gimp` in the environment where posecore is installed"


def _config() -> dict:
    try:
        with open(CONFIG, encoding="utf-8") as f:
            return json.load(f)
    except (OSError, ValueError):
        return {}


def installed_info() -> dict:
    """What the worker offers, as recorded at install (for registering the procedure)."""
    info = _config().get("choices") or {}
    modes = [m for m in info.get("modes", ()) if m != "cage"]
    fills = list(info.get("fills", ()))
    if not modes or not fills:   # not installed by `posecore install gimp`: run() says so
        return {"modes": ["natural"], "fills": ["auto"], "default_fill": "auto"}
    return {"modes": modes, "fills": fills, "default_fill": info.get("default_fill", fills[0])}


def start():
    """A running worker (``posecore_client.Client``); UserError when it cannot start."""
    python = os.environ.get("POSECORE_PYTHON") or _config().get("python")
    if not python:
        raise UserError(f"posecore: error: posecore is not set up for this plug-in: {REINSTALL}")
    try:
        import posecore_client
    except ImportError:
        raise UserError(f"posecore: error: the plug-in's posecore_client.py is missing: {REINSTALL}") from None
    try:
        return posecore_client.Client(python)
    except posecore_client.ServiceError as exc:
        raise UserError(f"posecore: error: {exc}") from None


def choices(client) -> dict:
    """Modes (without the scripted-only 'cage') and fills as the running worker offers them."""
    info = client.info
    return {"modes": [m for m in info["modes"] if m != "cage"], "fills": list(info["fills"]),
            "default_fill": info["default_fill"]}
