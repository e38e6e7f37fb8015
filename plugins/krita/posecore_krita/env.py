"""Finding posecore from inside Krita.

Krita runs plugins in its own Python (the system Python on Linux, a bundled
one on Windows and macOS), which does not have posecore, numpy or scipy.
``posecore install krita`` writes ``config.json`` next to this file with the
site-packages folders of the environment posecore is installed in and that
environment's Python version.  When Krita's Python has the same major.minor
version (the ABI numpy/scipy wheels are built for), those folders are added
to ``sys.path`` and posecore runs in Krita's process.  Otherwise — or when
anything fails to import — :func:`load` returns a one-paragraph message that
the docker shows instead of its controls (never a traceback).

``POSECORE_SITE`` (folders separated by ``os.pathsep``) overrides the config.
"""
from __future__ import annotations

import json
import os
import site
import sys
from pathlib import Path

CONFIG = Path(__file__).with_name("config.json")
INSTALL_HINT = ("Install posecore in a Python {want} environment, then run "
                "'posecore install krita' from that environment and restart Krita.")


class Status:
    def __init__(self, ok: bool, message: str = "", posecore=None):
        self.ok = ok
        self.message = message
        self.posecore = posecore


_status: Status | None = None


def read_config(path: Path = CONFIG) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return {}
    except (OSError, ValueError):
        return {"error": f"the plugin's config file {path} is unreadable"}


def load(config_path: Path = CONFIG, force: bool = False) -> Status:
    """Make posecore importable; return whether that worked and, if not, why."""
    global _status
    if _status is not None and not force:
        return _status
    _status = _load(config_path)
    return _status


def _load(config_path: Path) -> Status:
    here = f"{sys.version_info[0]}.{sys.version_info[1]}"
    config = read_config(config_path)
    if "error" in config:
        return Status(False, f"posecore: {config['error']}. " + INSTALL_HINT.format(want=here))
    env = os.environ.get("POSECORE_SITE")
    folders = env.split(os.pathsep) if env else list(config.get("site_packages", []))
    want = config.get("python_version")
    if not env and want and want != here:
        return Status(False, (
            f"posecore is installed for Python {want}, but Krita runs Python {here}; "
            f"their compiled modules (numpy, scipy) cannot be shared. " + INSTALL_HINT.format(want=here)))
    for folder in folders:
        if folder and os.path.isdir(folder) and folder not in sys.path:
            site.addsitedir(folder)  # also runs .pth files (editable installs)
    try:
        import numpy  # noqa: F401
        import scipy  # noqa: F401
        import posecore
        from posecore import plugins
        plugins.registry()  # loads every strategy plugin: surfaces broken installs now
    except ImportError as exc:
        where = ", ".join(folders) if folders else "no folder (the plugin has no config.json)"
        return Status(False, (
            f"posecore cannot be loaded in Krita's Python {here}: {exc.name or exc} is missing "
            f"(searched {where}). " + INSTALL_HINT.format(want=here)))
    except Exception as exc:  # a broken engine install: say so in one line
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return Status(False, f"posecore failed to start in Krita: {msg}")
    return Status(True, "", posecore)
