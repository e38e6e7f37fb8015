"""GIMP 3's GUI (``gimp-3.0``) under Xvfb in the trixie chroot, driven by xdotool.

One :class:`GimpGui` is one GIMP session: Xvfb (``-displayfd``: it picks a free display, so
other Xvfb servers on the machine are no bother) and ``gimp-3.0`` run inside one chroot
namespace; GIMP starts with a controller script (``gimp_gui_ctl.py``, via ``-b``) that loads
pictures with their selection and bone paths on request and dumps layers, while the test moves
the mouse and types with xdotool (each call its own short chroot run; X clients reach the server
through its abstract socket).  Screenshots are PNGs of the whole screen.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

from gimp_harness import HERE, WORK_IN_CHROOT, chroot_argv, in_chroot, install_plugin

SCREEN = (1600, 1000)
GIMPRC = """(show-welcome-dialog no)
(show-tips no)
(check-updates no)
(save-session-info no)
(config-version "3.0.4")
"""
START = r"""
cd /mnt/work
rm -f display
Xvfb -displayfd 3 -screen 0 {w}x{h}x24 -nolisten tcp 3>/mnt/work/display 2>/mnt/work/xvfb.log &
xvfb=$!
for i in $(seq 100); do [ -s /mnt/work/display ] && break; sleep 0.1; done
export DISPLAY=":$(cat /mnt/work/display)"
gimp-3.0 --no-splash --batch-interpreter=python-fu-eval \
  -b "exec(open('/mnt/work/gimp_gui_ctl.py').read())" >/mnt/work/gimp-gui.log 2>&1 || true
kill $xvfb
"""
SHOT = """
import sys
import gi
gi.require_version("Gdk", "3.0")
from gi.repository import Gdk
root = Gdk.get_default_root_window()
x, y, w, h = [int(v) for v in sys.argv[2:6]] if len(sys.argv) > 2 else (0, 0, root.get_width(), root.get_height())
Gdk.pixbuf_get_from_window(root, x, y, w, h).savev(sys.argv[1], "png", [], [])
"""


class GimpGui:
    def __init__(self, work: Path, env: dict[str, str] | None = None):
        self.work = work
        self.env = {"GIMP3_DIRECTORY": f"{WORK_IN_CHROOT}/gimp3", **(env or {})}
        (work / "gimp3").mkdir(parents=True, exist_ok=True)
        (work / "gimp3" / "gimprc").write_text(GIMPRC)
        self.plugin_file = install_plugin(work, self.env)
        for helper in ("gimp_gui_ctl.py",):
            (work / helper).write_text((HERE / helper).read_text())
        (work / "shot.py").write_text(SHOT)
        self.proc = None
        self.display = None
        self._n = 0

    # ------------------------------------------------------------------ life cycle

    def start(self, timeout: float = 240):
        ctl = self.work / "ctl"
        ctl.mkdir(exist_ok=True)
        for f in ctl.iterdir():
            f.unlink()
        (self.work / "start.sh").write_text(START.format(w=SCREEN[0], h=SCREEN[1]))
        self.proc = subprocess.Popen(chroot_argv(self.work, ["bash", "/mnt/work/start.sh"], self.env),
                                     stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, start_new_session=True)
        t0 = time.monotonic()
        while not (ctl / "ready").exists():
            if self.proc.poll() is not None:
                raise RuntimeError(f"GIMP stopped before it was ready:\n{self.log()[-3000:]}")
            if time.monotonic() - t0 > timeout:
                raise TimeoutError(f"GIMP did not start in {timeout} s:\n{self.log()[-3000:]}")
            time.sleep(0.2)
        self.display = ":" + (self.work / "display").read_text().strip()
        return self

    def stop(self):
        if self.proc is None:
            return
        if self.proc.poll() is None:
            try:
                self.cmd("quit", wait=False)
                self.proc.wait(timeout=60)
            except (subprocess.TimeoutExpired, OSError):
                os.killpg(self.proc.pid, signal.SIGTERM)
                self.proc.wait(timeout=30)
        self.proc = None

    def log(self) -> str:
        path = self.work / "gimp-gui.log"
        return path.read_text(errors="replace") if path.exists() else ""

    # ------------------------------------------------------------------ the controller in GIMP

    def cmd(self, op: str, wait: bool = True, timeout: float = 300, **args):
        n, self._n = self._n, self._n + 1
        ctl = self.work / "ctl"
        tmp = ctl / f"cmd-{n}.json.tmp"
        tmp.write_text(json.dumps({"op": op, **args}))
        tmp.rename(ctl / f"cmd-{n}.json")
        if not wait:
            return None
        answer = ctl / f"res-{n}.json"
        t0 = time.monotonic()
        while not answer.exists():
            if self.proc.poll() is not None:
                raise RuntimeError(f"GIMP stopped during {op}:\n{self.log()[-3000:]}")
            if time.monotonic() - t0 > timeout:
                raise TimeoutError(f"no answer to {op} in {timeout} s")
            time.sleep(0.05)
        got = json.loads(answer.read_text())
        if "error" in got:
            raise RuntimeError(f"{op} failed in GIMP:\n{got['error']}")
        return got["ok"]

    # ------------------------------------------------------------------ the X side

    def x(self, *argv: str, timeout: float = 120) -> str:
        """Run an X client (xdotool, xwininfo, ...) on GIMP's display; its stdout."""
        out = in_chroot(self.work, list(argv), {"DISPLAY": self.display}, timeout=timeout)
        if out.returncode != 0:
            raise RuntimeError(f"{' '.join(argv)} failed ({out.returncode}): {out.stderr.strip()}")
        return out.stdout

    def windows(self, name: str) -> list[int]:
        try:
            return [int(w) for w in self.x("xdotool", "search", "--onlyvisible", "--name", name).split()]
        except RuntimeError:       # xdotool exits 1 when nothing matches
            return []

    def wait_window(self, name: str, timeout: float = 120) -> int:
        t0 = time.monotonic()
        while True:
            found = self.windows(name)
            if found:
                return found[-1]
            if time.monotonic() - t0 > timeout:
                raise TimeoutError(f"no window named like {name!r} in {timeout} s")
            time.sleep(0.3)

    def geometry(self, window: int) -> tuple[int, int, int, int]:
        out = self.x("xdotool", "getwindowgeometry", "--shell", str(window))
        v = dict(line.split("=", 1) for line in out.split() if "=" in line)
        return int(v["X"]), int(v["Y"]), int(v["WIDTH"]), int(v["HEIGHT"])

    def keys(self, window: int, *keys: str):
        self.x("xdotool", "windowfocus", "--sync", str(window), "key", "--clearmodifiers", *keys)

    def screenshot(self, path: Path, rect=None) -> Path:
        """A PNG of the screen (or of ``rect`` = x, y, w, h) at ``path`` (inside the work folder)."""
        rel = path.relative_to(self.work)
        extra = [str(int(v)) for v in rect] if rect else []
        self.x("python3", "/mnt/work/shot.py", f"{WORK_IN_CHROOT}/{rel}", *extra)
        return path
