"""posecore as a user gets it: a built wheel pip-installed into a clean venv, then
``posecore install krita|gimp`` from that venv (the adapters ship as package data)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import ROOT

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """A fresh venv with nothing but the wheel built from this tree (and its dependencies)."""
    base = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(base / "dist"),
                    str(ROOT)], check=True, capture_output=True, text=True, timeout=1200)
    wheel, = (base / "dist").glob("posecore-*.whl")
    env_dir = base / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(env_dir)], check=True, timeout=600)
    py = env_dir / "bin" / "python"
    proc = subprocess.run([str(py), "-m", "pip", "install", "-q", str(wheel)],
                          capture_output=True, text=True, timeout=2400)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return env_dir


def run(venv, *argv, env_extra=None):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("POSECORE_", "PYTHON", "VIRTUAL_ENV"))}
    env.update(env_extra or {})
    # from a neutral folder: nothing of the source tree can be imported by accident
    return subprocess.run([str(venv / "bin" / "posecore"), *argv], env=env, cwd=venv,
                          capture_output=True, text=True, timeout=600)


def test_the_wheel_holds_posecore_not_the_source_tree(venv):
    proc = subprocess.run([str(venv / "bin" / "python"), "-c", "import posecore; print(posecore.__file__)"],
                          cwd=venv, capture_output=True, text=True, check=True)
    assert proc.stdout.startswith(str(venv)) and "site-packages" in proc.stdout
    assert not Path(proc.stdout.strip()).is_relative_to(ROOT / "posecore")
    assert run(venv, "plugins").returncode == 0


def test_install_krita_from_the_wheel(venv, tmp_path):
    res = tmp_path / "krita"
    proc = run(venv, "install", "krita", "--resources", str(res),
               env_extra={"XDG_CONFIG_HOME": str(tmp_path / "config")})
    assert proc.returncode == 0, proc.stderr
    plugin = res / "pykrita" / "posecore_krita"
    assert (res / "pykrita" / "posecore_krita.desktop").is_file()
    shipped = {p.name for p in (ROOT / "plugins" / "krita" / "posecore_krita").glob("*.py")}
    assert shipped and shipped <= {p.name for p in plugin.glob("*.py")}, sorted(shipped)  # every module of the docker
    config = json.loads((plugin / "config.json").read_text())
    assert config["python"].startswith(str(venv))
    assert "enable_posecore_krita=true" in (tmp_path / "config" / "kritarc").read_text()


def test_install_gimp_from_the_wheel_and_the_worker_answers(venv, tmp_path):
    proc = run(venv, "install", "gimp", "--plug-ins", str(tmp_path / "plug-ins"))
    assert proc.returncode == 0, proc.stderr
    plugin = tmp_path / "plug-ins" / "posecore_pose"
    for name in ("posecore_pose.py", "engine.py", "posecore_client.py", "posecore_chain.py"):
        assert (plugin / name).is_file(), name
    config = json.loads((plugin / "posecore.json").read_text())
    assert config["python"].startswith(str(venv))
    assert "auto" in config["choices"]["fills"]
    # the installed plug-in's client starts the wheel's worker (standard library only, any Python)
    probe = ("import sys, json; sys.path.insert(0, sys.argv[1]); import posecore_client; "
             "c = posecore_client.Client(sys.argv[2]); print(json.dumps(c.info)); c.close()")
    out = subprocess.run([sys.executable, "-c", probe, str(plugin), config["python"]], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1])["fills"] == config["choices"]["fills"]
