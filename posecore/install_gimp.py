"""Install posecore's GIMP 3 plug-in: ``posecore install gimp [--plug-ins DIR]``.

GIMP runs Python plug-ins with its own Python (3.13 on Debian trixie, something else on
Windows/macOS builds), which usually cannot import posecore's compiled dependencies.  So the
plug-in holds no engine: it runs posecore's worker process (``python -m posecore.service``) in
*this* environment.  Installing copies the plug-in folder ``posecore_pose/`` (its ``.py`` files,
plus the service's standard-library client as ``posecore_client.py``) into GIMP's plug-ins
folder and writes ``posecore_pose/posecore.json``: this interpreter (``sys.executable``, the one
the worker runs under) and what the service offers (modes, hole-fillers and the default fill),
so that GIMP can register the procedure without starting posecore.  Re-run it after moving the environment or
installing posecore plugins, then restart GIMP.
"""
from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

from .errors import PosecoreError

PLUGIN_NAME = "posecore_pose"
#: GIMP runs the file named like its folder
MAIN_FILE = "posecore_pose.py"


def plugin_source() -> Path:
    """The folder holding the plug-in's files (``plugins/gimp/posecore_pose`` in a checkout)."""
    here = Path(__file__).resolve().parent
    candidates = [here / "data" / "gimp" / PLUGIN_NAME,              # the wheel's copy (setup.py)
                  here.parent / "plugins" / "gimp" / PLUGIN_NAME]    # source checkout
    for c in candidates:
        if (c / MAIN_FILE).is_file():
            return c
    raise PosecoreError("the GIMP plug-in files are not part of this posecore installation "
                        "(reinstall posecore: its wheel ships them as posecore/data/gimp)")


def default_plugins_dir() -> Path:
    """GIMP 3's per-user plug-ins folder (honours GIMP3_DIRECTORY, like GIMP does)."""
    override = os.environ.get("GIMP3_DIRECTORY")
    if override:
        return Path(override) / "plug-ins"
    if sys.platform.startswith("win"):
        base = Path(os.environ.get("APPDATA") or Path.home() / "AppData" / "Roaming")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Application Support"
    else:
        base = Path(os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config")
    return base / "GIMP" / "3.0" / "plug-ins"


def chain_source() -> Path:
    """How dragging a joint moves the chain (FK / IK / free): one module, shared with the Krita
    docker (standard library only), copied into the plug-in as ``posecore_chain.py``."""
    here = Path(__file__).resolve().parent
    for c in (here / "service" / "chain.py", here / "data" / "krita" / "posecore_krita" / "chain.py",
              here.parent / "plugins" / "krita" / "posecore_krita" / "chain.py"):
        if c.is_file():
            return c
    raise PosecoreError("the joint-chain module (chain.py) is not part of this posecore installation")


def _files(src: Path):
    """(source, name in the plug-in folder): the plug-in's files, the service's client, the chain."""
    from .service import client_source
    yield from ((p, p.name) for p in sorted(src.glob("*.py")))
    yield client_source(), "posecore_client.py"
    yield chain_source(), "posecore_chain.py"


def install(plugins_dir: str | None = None) -> str:
    """Install the plug-in into ``plugins_dir`` (default: GIMP 3's user plug-ins folder).

    Returns the installed plug-in file's path.  Raises PosecoreError on failure.
    """
    src = plugin_source()
    target_root = Path(plugins_dir).expanduser() if plugins_dir else default_plugins_dir()
    dest = target_root / PLUGIN_NAME
    try:
        dest.mkdir(parents=True, exist_ok=True)
        for path, name in _files(src):
            tmp = dest / (name + ".tmp")
            shutil.copyfile(path, tmp)
            os.replace(tmp, dest / name)
        main = dest / MAIN_FILE
        main.chmod(0o755)
        from .service.specs import choices
        config = {"python": sys.executable, "posecore": str(Path(__file__).resolve().parent),
                  "choices": choices()}
        tmp = dest / "posecore.json.tmp"
        tmp.write_text(json.dumps(config, indent=1) + "\n", encoding="utf-8")
        os.replace(tmp, dest / "posecore.json")
    except OSError as exc:
        raise PosecoreError(f"cannot install the GIMP plug-in into {dest}: {exc.strerror or exc}") from None
    print(f"posecore: installed the GIMP plug-in in {dest}; restart GIMP, then use "
          f"Filters > Distorts > Pose...", file=sys.stderr)
    return str(main)


if __name__ == "__main__":   # python -m posecore.install_gimp [DIR]
    try:
        print(install(sys.argv[1] if len(sys.argv) > 1 else None))
    except PosecoreError as exc:
        print(f"posecore: {exc}", file=sys.stderr)
        sys.exit(1)
