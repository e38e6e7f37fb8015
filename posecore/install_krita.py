"""Install posecore's "Pose" docker into Krita: ``posecore install krita [--resources DIR] [--zip FILE]``.

Krita runs Python plugins in its own Python (the system Python 3 on Linux, a bundled one on
Windows, macOS and the AppImage), which cannot import posecore's compiled dependencies.  So the
docker imports only the standard library and ``posecore_client.py`` (the service's client, copied
in here), and the engine runs as ``python -m posecore.service`` in *this* environment, whose
interpreter is recorded in ``posecore_krita/config.json``: any Krita 5 Python (3.8+) works with
any posecore environment.  Installing copies ``posecore_krita.desktop`` and ``posecore_krita/``
into ``<resources>/pykrita/`` and enables the plugin in ``kritarc``; ``--zip FILE`` instead writes
the same files as a zip for Krita's *Tools > Scripts > Import Python Plugin from File*.
Re-run it after moving or upgrading the environment.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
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


def _files(src: Path):
    """(source, path in the plugin folder) of every file the plugin is made of."""
    from .service import client_source
    yield src / DESKTOP, DESKTOP
    for p in sorted((src / PLUGIN_NAME).rglob("*")):
        if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc" and p.name != CONFIG:
            yield p, f"{PLUGIN_NAME}/{p.relative_to(src / PLUGIN_NAME).as_posix()}"
    yield client_source(), f"{PLUGIN_NAME}/posecore_client.py"


def _config() -> str:
    import posecore
    return json.dumps({"python": sys.executable, "posecore_version": getattr(posecore, "__version__", "?"),
                       "python_version": f"{sys.version_info[0]}.{sys.version_info[1]}"}, indent=1) + "\n"


def build_zip(path: str) -> str:
    """The plugin as a zip for *Tools > Scripts > Import Python Plugin from File* (written atomically)."""
    import zipfile
    out = Path(path).expanduser()
    tmp = out.with_name(out.name + ".posecore-tmp")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            for src, name in _files(plugin_source()):
                z.write(src, name)
            z.writestr(f"{PLUGIN_NAME}/{CONFIG}", _config())
        os.replace(tmp, out)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise PosecoreError(f"cannot write {out}: {exc.strerror or exc}") from None
    return (f"wrote {out}: in Krita use Tools > Scripts > Import Python Plugin from File, restart "
            f"Krita, then Settings > Dockers > Pose. The engine runs in {sys.executable}.")


def install(resources: str | None = None, kritarc: str | None = None, zip_path: str | None = None) -> str:
    """Install the docker into Krita's resource folder ``resources`` (default: the user's).

    Returns a short report for the user.  ``kritarc`` defaults to Krita's settings file;
    ``zip_path``: write the plugin zip there instead.
    """
    if zip_path:
        return build_zip(zip_path)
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
        for path, name in _files(src):
            (pykrita / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, pykrita / name)
        (target / CONFIG).write_text(_config(), encoding="utf-8")
        rc = Path(kritarc).expanduser() if kritarc else default_kritarc()
        enable_in_kritarc(rc)
    except OSError as exc:
        raise PosecoreError(f"cannot install the Krita plugin into {res}: {exc.strerror or exc}") from None
    return (f"installed the Krita plugin in {pykrita} (enabled in {rc}); its engine runs in "
            f"{sys.executable}. Restart Krita, then open Settings > Dockers > Pose.")
