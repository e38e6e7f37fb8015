"""Install posecore's "Pose" docker into Krita: ``posecore install krita [--resources DIR]``.

Krita runs Python plugins in its own Python (the system Python 3 on Linux, a bundled one on
Windows and macOS).  The docker runs posecore *in Krita's process*: installing copies the plugin
(``posecore_krita.desktop`` and the ``posecore_krita/`` package) into ``<resources>/pykrita/``,
writes ``posecore_krita/config.json`` with this environment's site-packages folders and Python
version, and enables the plugin in ``kritarc``.  At start-up the plugin adds those folders to its
``sys.path`` when Krita's Python has the same major.minor version (so numpy's and scipy's compiled
modules load); otherwise the docker says which Python it needs instead of showing its controls.
Re-run it after moving or upgrading the environment.
"""
from __future__ import annotations

import json
import os
import shutil
import site
import sys
import sysconfig
from pathlib import Path

from .errors import PosecoreError

PLUGIN_NAME = "posecore_krita"
DESKTOP = f"{PLUGIN_NAME}.desktop"
CONFIG = "config.json"


def plugin_source() -> Path:
    """The folder holding ``posecore_krita.desktop`` and ``posecore_krita/``."""
    here = Path(__file__).resolve().parent
    for c in (here / "data" / "krita", here.parent / "plugins" / "krita"):
        if (c / DESKTOP).is_file() and (c / PLUGIN_NAME / "__init__.py").is_file():
            return c
    raise PosecoreError("the Krita plugin files are not part of this posecore installation "
                        "(install posecore from a source checkout: pip install -e .)")


def default_resources() -> Path:
    """Krita's per-user resource folder."""
    if sys.platform == "win32":
        return Path(os.environ.get("APPDATA", Path.home() / "AppData" / "Roaming")) / "krita"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Application Support" / "krita"
    return Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share") / "krita"


def default_kritarc() -> Path:
    """Krita's settings file."""
    if sys.platform == "win32":
        return Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local")) / "kritarc"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Preferences" / "kritarc"
    return Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config") / "kritarc"


def environment_paths() -> list[str]:
    """Folders Krita's Python needs on sys.path to import posecore and its dependencies."""
    import posecore
    paths = []
    for p in (sysconfig.get_paths().get("purelib"), sysconfig.get_paths().get("platlib"),
              *(site.getsitepackages() if hasattr(site, "getsitepackages") else ()),
              site.getusersitepackages() if site.ENABLE_USER_SITE else None):
        if p and os.path.isdir(p) and p not in paths:
            paths.append(p)
    # posecore run from a checkout that was never installed: its parent folder
    root = str(Path(posecore.__file__).resolve().parent.parent)
    if not any(Path(p, "posecore").exists() or any(Path(p).glob("__editable__*posecore*"))
               for p in paths) and root not in paths:
        paths.append(root)
    return paths


def enable_in_kritarc(kritarc: Path, name: str = PLUGIN_NAME) -> None:
    """Set ``enable_<name>=true`` in the ``[python]`` group, keeping everything else as it is."""
    key = f"enable_{name}"
    lines = kritarc.read_text(encoding="utf-8").splitlines() if kritarc.exists() else []
    out, in_python, done = [], False, False
    for line in lines:
        stripped = line.strip()
        if stripped.startswith("[") and stripped.endswith("]"):
            if in_python and not done:
                out.append(f"{key}=true")
                done = True
            in_python = stripped == "[python]"
        elif in_python and stripped.split("=", 1)[0].strip() == key:
            if not done:
                out.append(f"{key}=true")
                done = True
            continue
        out.append(line)
    if not done:
        if not in_python:
            if out and out[-1].strip():
                out.append("")
            out.append("[python]")
        out.append(f"{key}=true")
    kritarc.parent.mkdir(parents=True, exist_ok=True)
    tmp = kritarc.with_name(kritarc.name + ".posecore-tmp")
    tmp.write_text("\n".join(out) + "\n", encoding="utf-8")
    os.replace(tmp, kritarc)


def install(resources: str | None = None, kritarc: str | None = None) -> str:
    """Install the docker into Krita's resource folder ``resources`` (default: the user's).

    Returns a short report for the user.  ``kritarc`` defaults to Krita's settings file.
    """
    src = plugin_source()
    res = Path(resources).expanduser() if resources else default_resources()
    if res.exists() and not res.is_dir():
        raise PosecoreError(f"not a folder: {res}")
    pykrita = res / "pykrita"
    target = pykrita / PLUGIN_NAME
    try:
        pykrita.mkdir(parents=True, exist_ok=True)
        if target.exists():
            shutil.rmtree(target)
        shutil.copytree(src / PLUGIN_NAME, target,
                        ignore=shutil.ignore_patterns("__pycache__", "*.pyc", CONFIG))
        shutil.copy2(src / DESKTOP, pykrita / DESKTOP)
        import posecore
        config = {
            "python_version": f"{sys.version_info[0]}.{sys.version_info[1]}",
            "python": sys.executable,
            "site_packages": environment_paths(),
            "posecore_version": getattr(posecore, "__version__", "?"),
        }
        (target / CONFIG).write_text(json.dumps(config, indent=1) + "\n", encoding="utf-8")
        rc = Path(kritarc).expanduser() if kritarc else default_kritarc()
        enable_in_kritarc(rc)
    except OSError as exc:
        raise PosecoreError(f"cannot install the Krita plugin into {res}: {exc.strerror or exc}") from None
    return (f"installed the Krita plugin in {pykrita} (enabled in {rc}); it uses posecore from "
            f"{sys.executable} (Python {config['python_version']}): Krita's Python must be the same "
            f"version. Restart Krita, then open Settings > Dockers > Pose.")
