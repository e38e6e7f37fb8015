"""Helpers: run the GIMP plug-in in the real GIMP 3 (Debian trixie chroot made by .ci/setup-gimp.sh).

Every GIMP run happens in a private mount namespace (``unshare``) with /proc, /dev, a tmpfs
/tmp and the test's work folder bind-mounted at /mnt/work, so nothing stays mounted after it.
The plug-in is installed with ``posecore.install_gimp.install`` run by the chroot's posecore
venv, into a GIMP profile inside the work folder.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zlib
import struct
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
CHROOT = Path(os.environ.get("POSECORE_GIMP_CHROOT", "/var/cache/posecore/gimp-trixie"))
VENV_PY = "/opt/posecore-venv/bin/python"
WORK_IN_CHROOT = "/mnt/work"
HERE = Path(__file__).resolve().parent


def chroot_ready() -> str | None:
    """None when GIMP can run, else why not."""
    if os.geteuid() != 0:
        return "the GIMP tests need root (chroot, mounts)"
    if not (CHROOT / "usr/bin/gimp-console-3.0").exists():
        return f"no GIMP 3 chroot at {CHROOT} (run .ci/setup-gimp.sh)"
    for tool in ("usr/bin/gimp-3.0", "usr/bin/Xvfb", "usr/bin/xdotool"):
        if not (CHROOT / tool).exists():
            return f"no {Path(tool).name} in {CHROOT} (run .ci/setup-gimp.sh: its package list has it)"
    if not (CHROOT / VENV_PY.lstrip("/")).exists():
        return f"no posecore venv in {CHROOT} (run .ci/setup-gimp.sh)"
    if shutil.which("unshare") is None:
        return "unshare (util-linux) is missing"
    return None


CHROOT_SCRIPT = r'''
set -e
r="$1"; w="$2"; shift 2
mount -t proc proc "$r/proc"
mount --rbind /dev "$r/dev"
mount -t tmpfs tmpfs "$r/tmp"
mkdir -p "$r/mnt/work"
mount --bind "$w" "$r/mnt/work"
exec chroot "$r" "$@"
'''


def chroot_argv(work: Path, argv: list[str], env: dict[str, str]) -> list[str]:
    """The command line running argv inside the chroot with ``work`` at /mnt/work."""
    full_env = ["/usr/bin/env", "-i", "PATH=/usr/local/bin:/usr/bin:/bin", "HOME=/mnt/work/home",
                "LANG=C.UTF-8", "TMPDIR=/tmp"] + [f"{k}={v}" for k, v in env.items()]
    return ["unshare", "--mount", "--propagation", "private", "--", "bash", "-c", CHROOT_SCRIPT,
            "in_chroot", str(CHROOT), str(work), *full_env, *argv]


def in_chroot(work: Path, argv: list[str], env: dict[str, str], timeout: float = 900):
    """Run argv inside the chroot with ``work`` at /mnt/work; returns CompletedProcess."""
    return subprocess.run(chroot_argv(work, argv, env), capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def install_plugin(work: Path, env: dict[str, str]) -> str:
    """``posecore install gimp`` by the chroot's posecore into the profile; the plug-in file."""
    (work / "home").mkdir(parents=True, exist_ok=True)
    out = in_chroot(work, [VENV_PY, "-m", "posecore", "install", "gimp",
                           "--plug-ins", f"{WORK_IN_CHROOT}/gimp3/plug-ins"], env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "restart GIMP" in out.stderr, out.stderr
    for helper in ("gimp_side.py",):
        shutil.copy(HERE / helper, work / helper)
    return out.stdout.strip().splitlines()[-1]


class Gimp:
    """A GIMP profile with the plug-in installed, in one work folder."""

    def __init__(self, work: Path):
        self.work = work
        self.env = {"GIMP3_DIRECTORY": f"{WORK_IN_CHROOT}/gimp3",
                    "POSECORE_GIMP_TEST_STATE": f"{WORK_IN_CHROOT}/reads.json"}
        self.plugin_file = install_plugin(work, self.env)

    def batch(self, script: Path, job: dict, timeout: float = 900) -> dict:
        """Run ``script`` in gimp-console with ``job`` (JSON) and return what it wrote."""
        name = script.stem
        shutil.copy(script, self.work / f"{name}.py")
        (self.work / f"{name}.job.json").write_text(json.dumps(job))
        result_file = self.work / f"{name}.result.json"
        result_file.unlink(missing_ok=True)
        code = (f"JOB = '{WORK_IN_CHROOT}/{name}.job.json'; "
                f"exec(open('{WORK_IN_CHROOT}/{name}.py').read())")
        out = in_chroot(self.work, ["gimp-console-3.0", "-i", "--batch-interpreter=python-fu-eval",
                                    "-b", code, "--quit"], self.env, timeout=timeout)
        (self.work / f"{name}.gimp.log").write_text(out.stdout + "\n--- stderr ---\n" + out.stderr)
        assert out.returncode == 0, f"GIMP batch failed ({out.returncode}):\n{out.stderr[-4000:]}"
        assert result_file.exists(), f"the batch wrote no result:\n{out.stderr[-4000:]}"
        return json.loads(result_file.read_text())


# ---------------------------------------------------------------------- pixels on the host

def write_png16(path: Path, pixels: np.ndarray) -> None:
    """(H, W, C) float in [0, 1] -> 16-bit PNG (C = 1 grey, 2 grey+alpha, 4 RGBA)."""
    h, w, c = pixels.shape
    data = np.round(np.clip(pixels, 0, 1) * 65535).astype(">u2").reshape(h, w * c)
    rows = b"".join(b"\x00" + data[y].tobytes() for y in range(h))

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))
    color = {1: 0, 2: 4, 4: 6}[c]
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 16, color, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(rows, 3)) + chunk(b"IEND", b""))


def write_lasso_mask(path: Path, part, layer: np.ndarray, scale: int = 1) -> None:
    """The GIMP selection for ``part``: posecore's own coverage of its lasso (scaled), as a PNG's alpha."""
    import posecore
    step = part.selection[0]
    params = tuple((x * scale, y * scale) for x, y in step.params)
    source = posecore.registry().families["selection_sources"][step.source].strategy
    cov = source.coverage(params, layer, "test")
    write_png16(path, np.dstack([np.ones_like(cov), cov]))
    return cov


def read_raw_layer(work: Path, entry: dict) -> np.ndarray:
    """A layer the batch dumped as straight R'G'B'A u16 -> premultiplied float32 (h, w, 4)."""
    raw = np.frombuffer((work / entry["raw"]).read_bytes(), dtype=np.uint16)
    px = raw.reshape(entry["height"], entry["width"], 4).astype(np.float32) / 65535.0
    px[..., :3] *= px[..., 3:4]
    return px
