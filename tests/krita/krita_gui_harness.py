"""The real Krita GUI under Xvfb, driven with xdotool, for the GUI tests.

:class:`KritaGUI` starts ``Xvfb`` and ``krita`` (the normal application, not kritarunner) with a
throw-away HOME where ``posecore install krita`` put the plugin and the test-only driver plugin
(``gui_driver/``) is enabled.  ``run(code)`` executes Python inside Krita (through the driver)
and returns its ``result``; mouse and keys go through xdotool to the X server, as a user's would.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
DRIVER = HERE / "gui_driver"
KRITA = shutil.which("krita")
XVFB = shutil.which("Xvfb")
XDOTOOL = shutil.which("xdotool")


def free_display() -> int:
    """``$POSECORE_GUI_DISPLAY`` (a number) when set and free, else the first free one from :80."""
    wanted = os.environ.get("POSECORE_GUI_DISPLAY", "").lstrip(":")
    if wanted.isdigit() and not Path(f"/tmp/.X{wanted}-lock").exists():
        return int(wanted)
    for n in range(80, 200):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return n
    raise RuntimeError("no free X display")


class KritaGUI:
    def __init__(self, root: Path, size=(1600, 1000), extra_env=None):
        from posecore.install_krita import enable_in_kritarc, install
        self.root = Path(root)
        self.home = self.root / "home"
        self.data = self.home / ".local" / "share"
        self.config = self.home / ".config"
        self.run_dir = self.root / "xdg-run"
        self.cmd_dir = self.root / "cmd"
        for d in (self.data, self.config, self.run_dir, self.cmd_dir):
            d.mkdir(parents=True, exist_ok=True)
        os.chmod(self.run_dir, 0o700)
        resources = self.data / "krita"
        rc = self.config / "kritarc"
        rc.write_text("[General]\nshowWelcomePage=false\n[MainWindow]\nState=\n", encoding="utf-8")
        # no OpenGL under Xvfb: Krita's QPainter canvas (its OpenGL probe aborts without GLX)
        (self.config / "kritadisplayrc").write_text("[General]\nOpenGLRenderer=none\n", encoding="utf-8")
        self.install_report = install(str(resources), str(rc))
        shutil.copytree(DRIVER / "posecore_gui_driver", resources / "pykrita" / "posecore_gui_driver")
        shutil.copy(DRIVER / "posecore_gui_driver.desktop", resources / "pykrita")
        enable_in_kritarc(rc, "posecore_gui_driver")
        self.pykrita = resources / "pykrita"
        self.display = free_display()
        self.size = size
        self.log = self.root / "krita.log"
        self._n = 0
        self.xvfb = subprocess.Popen([XVFB, f":{self.display}", "-screen", "0",
                                      f"{size[0]}x{size[1]}x24", "-nolisten", "tcp"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(100):
            if Path(f"/tmp/.X11-unix/X{self.display}").exists():
                break
            time.sleep(0.05)
        env = {k: v for k, v in os.environ.items()
               if not k.startswith(("PYTHON", "VIRTUAL_ENV", "QT_", "XDG_"))}
        env.update({"HOME": str(self.home), "XDG_DATA_HOME": str(self.data),
                    "XDG_CONFIG_HOME": str(self.config), "XDG_RUNTIME_DIR": str(self.run_dir),
                    "DISPLAY": f":{self.display}", "POSECORE_GUI_DIR": str(self.cmd_dir),
                    "QT_XCB_GL_INTEGRATION": "none", "LIBGL_ALWAYS_SOFTWARE": "1",
                    "OMP_NUM_THREADS": "2", **(extra_env or {})})
        self.env = env
        self.krita = None

    def start(self, *files, timeout=240):
        for old in self.cmd_dir.iterdir():  # a restarted driver must not run old commands
            old.unlink()
        with open(self.log, "ab") as fh:
            self.krita = subprocess.Popen([KRITA, "--nosplash", *map(str, files)], env=self.env,
                                          stdin=subprocess.DEVNULL, stdout=fh, stderr=subprocess.STDOUT,
                                          cwd=self.root)
        t0 = time.time()
        while not (self.cmd_dir / "started").exists():
            if self.krita.poll() is not None:
                raise RuntimeError(f"krita exited ({self.krita.returncode}); log:\n{self.log_tail()}")
            if time.time() - t0 > timeout:
                raise RuntimeError(f"krita did not start in {timeout} s; log:\n{self.log_tail()}")
            time.sleep(0.2)
        (self.cmd_dir / "started").unlink()
        self.wait_for("Krita.instance().activeWindow() is not None and "
                      "Krita.instance().activeWindow().qwindow().isVisible()", timeout)

    def log_tail(self, n=4000) -> str:
        return self.log.read_text(errors="replace")[-n:] if self.log.exists() else ""

    # ------------------------------------------------------------------ inside Krita
    def run(self, code: str, timeout: float = 300):
        self._n += 1
        n = self._n
        tmp = self.cmd_dir / f"tmp-{n:05d}"
        tmp.write_text(json.dumps({"code": code}))
        os.replace(tmp, self.cmd_dir / f"cmd-{n:05d}.json")
        reply = self.cmd_dir / f"reply-{n:05d}.json"
        t0 = time.time()
        while not reply.exists():
            if self.krita.poll() is not None:
                raise RuntimeError(f"krita exited ({self.krita.returncode}); log:\n{self.log_tail()}")
            if time.time() - t0 > timeout:
                raise RuntimeError(f"no reply to {code[:200]!r} in {timeout} s")
            time.sleep(0.02)
        data = json.loads(reply.read_text())
        if not data["ok"]:
            raise RuntimeError(f"in Krita: {data['error']}")
        return data["result"]

    def wait_for(self, expr: str, timeout: float = 120, every: float = 0.2):
        t0 = time.time()
        while True:
            value = self.run(f"result = bool({expr})")
            if value:
                return
            if time.time() - t0 > timeout:
                raise RuntimeError(f"timed out waiting for {expr}")
            time.sleep(every)

    # ------------------------------------------------------------------ the X server
    def xdo(self, *args):
        subprocess.run([XDOTOOL, *map(str, args)], env=self.env, check=True, timeout=30)

    def click(self, x, y, button=1):
        self.xdo("mousemove", "--sync", int(round(x)), int(round(y)))
        self.xdo("click", button)

    def drag(self, start, end, steps=12, pause=0.03):
        self.xdo("mousemove", "--sync", int(round(start[0])), int(round(start[1])))
        self.xdo("mousedown", 1)
        for i in range(1, steps + 1):
            t = i / steps
            self.xdo("mousemove", int(round(start[0] + t * (end[0] - start[0]))),
                     int(round(start[1] + t * (end[1] - start[1]))))
            time.sleep(pause)
        self.xdo("mouseup", 1)

    def key(self, *keys):
        self.xdo("key", *keys)

    def screenshot(self, path: Path):
        """The whole X screen as a PNG (ImageMagick's import)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        subprocess.run(["import", "-display", f":{self.display}", "-window", "root", str(path)],
                       env=self.env, check=True, timeout=60)
        return path

    def close(self):
        if self.krita is not None and self.krita.poll() is None:
            self.krita.terminate()
            try:
                self.krita.wait(20)
            except subprocess.TimeoutExpired:
                self.krita.kill()
                self.krita.wait(10)
        if self.xvfb.poll() is None:
            self.xvfb.terminate()
            self.xvfb.wait(10)
