"""The reliability rows of the bad-input catalogue (issue 18; tests/test_bad_input.py adds
them to CASES): full disks (a small tmpfs mounted in the test folder), signals sent to the
real process while its output's temp file exists, a FIFO, bombs and odd files built here.

Each row reproduces one probe of the adversarial pass: on any refusal the previous
output is intact and no temp file is left (the catalogue's runner checks both).
"""
from __future__ import annotations

import atexit
import contextlib
import json
import os
import signal
import subprocess
import threading
import time
import zipfile
import zlib
from pathlib import Path

import numpy as np

MOUNTS: list[Path] = []
MB = 1024 * 1024


@atexit.register
def _unmount() -> None:
    for m in MOUNTS:
        subprocess.run(["umount", "-l", str(m)], capture_output=True)


def full_disk(d: Path, name="full", keep=None, free=2048) -> Path:
    """A 1 MB tmpfs at ``d/name`` (root mounts it), holding ``keep`` files and filled up to
    ``free`` bytes of room."""
    m = d / name
    m.mkdir()
    subprocess.run(["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(m)], check=True)
    MOUNTS.append(m)
    for fname, data in (keep or {}).items():
        (m / fname).write_bytes(data)
    st = os.statvfs(m)
    room = st.f_bavail * st.f_frsize - free
    if room > 0:
        with open(m / "filler.bin", "wb") as f:
            f.write(b"\x00" * room)
    return m


def noise(w=120, h=80, seed=18) -> np.ndarray:
    a = np.random.default_rng(seed).integers(0, 256, (h, w, 4), dtype=np.uint8)
    a[..., 3] = 255
    return a


def oiio_write(path: Path, values: np.ndarray, dtype: str, names=None) -> None:
    import OpenImageIO as oiio
    h, w, c = values.shape
    spec = oiio.ImageSpec(w, h, c, dtype)
    if names:
        spec.channelnames = names
    if names and names[:4] == ("C", "M", "Y", "K"):
        spec.attribute("oiio:ColorSpace", "CMYK")  # a separated (PhotometricInterpretation 5) TIFF
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec)
    assert out.write_image(np.ascontiguousarray(values))
    out.close()


def ora(path: Path, w: int, h: int, layers, extra=()) -> None:
    """An OpenRaster file with ``layers`` as (name, PNG bytes) and extra (member, bytes)."""
    xml = f'<image version="0.0.5" w="{w}" h="{h}"><stack>' + "".join(
        f'<layer name="{n}" src="data/{n}.png"/>' for n, _ in layers) + "</stack></image>"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("mimetype", "image/openraster", zipfile.ZIP_STORED)
        zf.writestr("stack.xml", xml)
        for n, data in layers:
            zf.writestr(f"data/{n}.png", data)
        for member, data in extra:
            zf.writestr(member, data)


def ora_ok(path: Path) -> None:
    import posecore
    doc = posecore.read_document(path)
    assert (doc.width, doc.height) == (120, 80) and doc.root.children


def nothing_written(d: Path) -> None:
    """After a signal mid-write: no output and no temp file, only the inputs."""
    assert sorted(p.name for p in d.iterdir()) == ["in.png", "spec.json"]


def kill_when_writing(d: Path, out: str, sig: int) -> None:
    """Send ``sig`` to the posecore process working in ``d`` once its temp file for ``out``
    exists (that is, in the middle of writing the output).

    The process is looked up (a scan of /proc, tens of ms on a loaded machine) while it is still
    reading and posing, before its temp file appears; from then on the watcher only lists ``d``,
    so the signal lands within one poll of the temp file's creation and not after the rename
    (under load, a lookup made only then let the write finish first).
    """
    def find_pid():
        for p in Path("/proc").iterdir():
            if p.name.isdigit():
                try:
                    if Path(os.readlink(p / "cwd")) == d and b"posecore" in (p / "cmdline").read_bytes():
                        return int(p.name)
                except OSError:
                    continue
        return None

    def watch():
        # this thread first when it wakes (root may raise its priority; CI runs as root): on a
        # loaded machine a watcher at the test run's own priority could sleep through the write
        with contextlib.suppress(OSError):
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), -10)
        end = time.monotonic() + 300
        pid, scanned = None, 0.0
        while time.monotonic() < end:
            writing = any(name.startswith(f".{out}.") for name in os.listdir(d))
            if pid is None and (writing or time.monotonic() - scanned > 0.02):  # a scan every 20 ms at most
                pid, scanned = find_pid(), time.monotonic()
            if writing and pid:
                os.kill(pid, sig)
                return
            time.sleep(0.0005)
    threading.Thread(target=watch, daemon=True).start()


def reliability_cases(t) -> list:
    """The rows; ``t`` is the catalogue module (tests/test_bad_input.py) for its helpers."""
    Case, E, GOOD, CMD = t.Case, t.E, t.GOOD, t.CMD

    def files(write, argv=CMD, spec=GOOD):
        return t.files_row(write, argv, spec)

    def noisy(d: Path, name="in.png"):
        t.write_png(d / name, noise())

    def previous(d: Path, name="out.png"):
        return {name: (d / "prev.png").read_bytes()} if (d / "prev.png").exists() else {}

    def disk_full(ext):
        def write(d: Path):
            noisy(d)
            t.write_png(d / "prev.png", t.bar_pixels())
            full_disk(d, keep={f"out.{ext}": (d / "prev.png").read_bytes()})
        return files(write, ["pose", "in.png", "-s", "spec.json", "-o", f"full/out.{ext}"])

    def tmpdir_full_ora(d: Path):
        import posecore
        noisy(d)
        doc = posecore.read_document(d / "in.png")
        posecore.write_document(d / "in.ora", doc)
        full_disk(d, "tmp", free=0)

    def deep_rig(d: Path):
        import posecore
        doc = posecore.read_document(d / "bar.png")
        deep = ("[" * 100_000 + "]" * 100_000).encode()
        posecore.write_document(d / "in.ora", posecore.Document(
            doc.width, doc.height, doc.root, doc.pixel_format, {"rig.json": deep}))
        (d / "bar.png").unlink()

    def many_members(d: Path):
        with zipfile.ZipFile(d / "in.ora", "w") as zf:
            zf.writestr("mimetype", "image/openraster", zipfile.ZIP_STORED)
            for i in range(60_000):
                zf.writestr(f"data/m{i}.txt", b"")
            zf.writestr("data/m59999.txt", b"")

    def hdr(d: Path):
        v = np.zeros((t.H, t.W, 4), np.float16)
        v[..., :3], v[..., 3] = 0.2, 1.0
        v[30:50, 20:100] = (0.8, 0.3, 0.1, 1.0)
        v[5, 5] = (3.0, 1.0, 0.5, 1.0)
        oiio_write(d / "in.exr", v, "half")

    def hdr_kept(d: Path):
        import OpenImageIO as oiio
        out = np.asarray(oiio.ImageBuf(str(d / "out.exr")).get_pixels(oiio.FLOAT)).reshape(t.H, t.W, 4)
        assert np.allclose(out[5, 5], (3.0, 1.0, 0.5, 1.0)), out[5, 5]

    def nan_exr(d: Path):
        hdr(d)
        import OpenImageIO as oiio
        v = np.asarray(oiio.ImageBuf(str(d / "in.exr")).get_pixels(oiio.HALF)).reshape(t.H, t.W, 4).copy()
        v[10, 10, 0] = np.nan
        oiio_write(d / "in.exr", v, "half")

    def cmyk(d: Path):
        v = np.zeros((t.H, t.W, 5), np.uint8)
        v[...] = (3, 74, 242, 0, 255)          # yellow-orange (0.99, 0.71, 0.05), opaque
        v[30:50, 20:100] = (0, 150, 200, 40, 255)
        v[:5, :5, 4] = 0                        # a transparent corner
        oiio_write(d / "in.tif", v, "uint8", ("C", "M", "Y", "K", "A"))

    def cmyk_kept(d: Path):
        import OpenImageIO as oiio
        out = np.asarray(oiio.ImageBuf(str(d / "out.png")).get_pixels(oiio.FLOAT)).reshape(t.H, t.W, -1)
        assert out.shape[2] == 4 and np.allclose(out[70, 5], (0.988, 0.710, 0.051, 1.0), atol=0.01), out[70, 5]
        assert out[0, 0, 3] == 0

    def ora_bomb(d: Path):
        blank = t.png_bytes(10_000, 10_000, zlib.compress(b"\x00" * 64))
        ora(d / "in.ora", 10_000, 10_000, [(f"l{i}", blank) for i in range(4)])

    def psd_rect(w, h):
        def write(d: Path):
            from psd_bad_input import good_psd, with_rect
            (d / "in.psd").write_bytes(with_rect(good_psd(), "Figure", 0, 0, h, w))
        return write

    def signal_row(sig):
        def make(d: Path):
            t.write_png(d / "in.png", noise(1600, 1200))
            t.write_spec(d, GOOD)
            kill_when_writing(d, "out.png", sig)
            return list(CMD)
        return make

    def mask_spec():
        return t.with_part(selection=[{"op": "add", "mask": "mask.png"}])

    long_name = "o" * 246 + ".png"
    deep_text = json.dumps(GOOD)[:-1] + ', "version": 1}'
    lasso = [[60 + 20 * np.cos(a), 40 + 12 * np.sin(a)] for a in np.linspace(0, 6.28, 200_001)]
    dense = [[round(82 + 22 * np.cos(a), 3), round(40 + 14 * np.sin(a), 3)]
             for a in np.linspace(0, 2 * np.pi, 100_000, endpoint=False)]
    mem = {"POSECORE_MAX_MEMORY": str(1024 * MB)}
    return [
        # 1-3: a full disk never costs the previous output
        Case("disk-full-png", "reliability", "`-o full/out.png` on a full 1 MB tmpfs holding an earlier out.png",
             E + "cannot write full/out.png: No space left on device", disk_full("png")),
        Case("disk-full-jpeg", "reliability", "`-o full/out.jpg` on a full disk (libjpeg used to end the process)",
             E + "cannot write full/out.jpg: No space left on device", disk_full("jpg")),
        Case("disk-full-webp", "reliability", "`-o full/out.webp` on a full disk (libwebp used to spin)",
             E + "cannot write full/out.webp: No space left on device", disk_full("webp")),
        Case("disk-full-tmpdir-ora", "reliability",
             "`TMPDIR` on a full disk, an ORA read and written (works: layers are coded in memory)",
             "", files(tmpdir_full_ora, ["pose", "in.ora", "-s", "spec.json", "-o", "out.ora"]),
             code=0, changes=("out.ora",), env={"TMPDIR": "tmp"},
             check=lambda d: ora_ok(d / "out.ora")),
        # 4: the output may not be the spec or its mask
        Case("output-is-mask", "reliability", "`-o mask.png` where the spec selects with `{\"mask\": \"mask.png\"}`",
             E + "output mask.png is the spec's mask mask.png; refusing to overwrite it",
             files(t.mask_png((t.W, t.H)), ["pose", "in.png", "-s", "spec.json", "-o", "mask.png"], mask_spec())),
        Case("output-is-spec", "reliability", "`-s job.png -o job.png`: the output is the spec file",
             E + "output job.png is the spec file; refusing to overwrite it",
             files(lambda d: (t.bar(d), t.write_spec(d, GOOD, "job.png")), ["pose", "in.png", "-s", "job.png", "-o", "job.png"])),
        # 5: one line, whatever the names hold
        Case("newline-in-path", "reliability", "an input path `nope\\nposecore: error: forged.png`",
             E + "input file not found: nope\\nposecore: error: forged.png",
             files(lambda d: None, ["pose", "nope\nposecore: error: forged.png", "-s", "spec.json", "-o", "out.png"])),
        Case("newline-in-part-name", "reliability", "a part named `bar\\nposecore: error: forged` (in a warning)",
             "posecore: warning: spec parts[0] (bar\\nposecore: error: forged): the pose folds the cage over itself; "
             "where the part overlaps itself the part nearer the chain's tip is shown",
             t.spec_row(t.with_part(name="bar\nposecore: error: forged", pose=[[62, 40], [78, 48], [64, 52]])),
             code=0, changes=("out.png",), check=t.moved),
        # 6: bad input, not an internal error
        Case("rig-nested-deep", "reliability", "an ORA whose posecore rig record is nested 100 000 deep",
             E + "the posecore rig record inside the file is malformed: nested too deeply",
             files(lambda d: (t.bar(d, "bar.png"), deep_rig(d)), ["pose", "in.ora", "-s", "spec.json", "-o", "out.ora"])),
        # 7: lassos
        Case("lasso-too-many-points", "reliability", "a lasso of 200 001 points",
             E + "spec parts[0].selection[0].polygon: 200001 lasso points, over the cap of 100000 "
                 "(set POSECORE_MAX_LASSO_POINTS to raise it)",
             t.spec_row(t.with_part(selection=[{"op": "add", "polygon": lasso}]))),
        Case("lasso-dense", "reliability", "a lasso of 100 000 points (works; linear in the crossings)",
             "", t.spec_row(t.with_part(selection=[{"op": "add", "polygon": dense}])),
             code=0, changes=("out.png",), check=t.moved),
        # 8: ORA member table
        Case("ora-duplicate-among-60k", "reliability", "an ORA of 60 000 members, one of them twice",
             E + "cannot read OpenRaster file in.ora: the archive holds 'data/m59999.txt' twice",
             files(many_members, ["pose", "in.ora", "-s", "spec.json", "-o", "out.png"])),
        # 9-10: HDR and CMYK
        Case("hdr-exr-kept", "reliability", "a half-float EXR with a pixel (3, 1, 0.5, 1) outside the part (works: kept)",
             "", files(hdr, ["pose", "in.exr", "-s", "spec.json", "-o", "out.exr"]),
             code=0, changes=("out.exr",), check=hdr_kept),
        Case("cmyk-tiff", "reliability", "a CMYK+alpha TIFF (works: converted, with a warning)",
             "posecore: warning: image in.tif is CMYK: converted to RGB without its colour profile (colours may shift)",
             files(cmyk, ["pose", "in.tif", "-s", "spec.json", "-o", "out.png"]),
             code=0, changes=("out.png",), check=cmyk_kept),
        Case("nan-exr", "reliability", "an EXR holding a NaN",
             E + "cannot read image in.exr: 1 of its samples is NaN or infinite (posecore needs finite values)",
             files(nan_exr, ["pose", "in.exr", "-s", "spec.json", "-o", "out.exr"])),
        # 11: the memory budget
        Case("memory-ora-bomb", "reliability",
             "a 1 KB ORA with four blank 10000x10000 layers, `POSECORE_MAX_MEMORY=4294967296`",
             E + "cannot read OpenRaster file in.ora: it would need about 6492 MB to pose (10000x10000 canvas, "
                 "4 layers), over the memory budget of 4096 MB (set POSECORE_MAX_MEMORY, in bytes, to raise it)",
             files(ora_bomb, ["pose", "in.ora", "-s", "spec.json", "-o", "out.png"]),
             env={"POSECORE_MAX_MEMORY": str(4096 * MB)}),
        Case("memory-psd-layer", "reliability", "a PSD whose layer record claims 30000x30000, `POSECORE_MAX_PIXELS=1000000`",
             E + "layer 'Figure' of in.psd is 30000x30000 = 900000000 pixels, over the pixel cap of 1000000 "
                 "(set POSECORE_MAX_PIXELS to raise it)",
             files(psd_rect(30_000, 30_000), t.psd_cmd()), env={"POSECORE_MAX_PIXELS": "1000000"}),
        Case("memory-psd-budget", "reliability", "a 120x80 PSD whose layer record claims 9000x9000, 1 GiB budget",
             E + "image in.psd would need about 1548 MB to pose (120x80 canvas, 3 layers), over the memory "
                 "budget of 1024 MB (set POSECORE_MAX_MEMORY, in bytes, to raise it)",
             files(psd_rect(9000, 9000), t.psd_cmd()), env=mem),
        Case("memory-png", "reliability", "a PNG header claiming 9000x9000 (under the pixel cap), 512 MiB budget",
             E + "image in.png would need about 625 MB to pose (9000x9000 canvas, 1 layer), over the memory "
                 "budget of 512 MB (set POSECORE_MAX_MEMORY, in bytes, to raise it)",
             files(lambda d: (d / "in.png").write_bytes(t.png_bytes(9000, 9000, zlib.compress(b"\x00" * 64)))),
             env={"POSECORE_MAX_MEMORY": str(512 * MB)}),
        # 12: long names
        Case("output-name-250", "reliability", "`-o` a legal 250-character name (works)",
             "", files(t.bar, ["pose", "in.png", "-s", "spec.json", "-o", long_name]),
             code=0, changes=(long_name,), check=lambda d: t.output_ok(d, long_name)),
        # 13: signals mid-write
        Case("sigterm-mid-write", "reliability", "SIGTERM while the output's temp file exists",
             E + "terminated by SIGTERM", signal_row(signal.SIGTERM), code=128 + signal.SIGTERM,
             check=nothing_written),
        Case("sighup-mid-write", "reliability", "SIGHUP while the output's temp file exists",
             E + "terminated by SIGHUP", signal_row(signal.SIGHUP), code=128 + signal.SIGHUP,
             check=nothing_written),
        # 14: no hanging on what is not a file
        Case("fifo-input", "reliability", "in.png is a named pipe (FIFO)",
             E + "input in.png is a named pipe (FIFO), not a regular file",
             files(lambda d: os.mkfifo(d / "in.png"))),
        Case("fifo-spec", "reliability", "spec.json is a named pipe (FIFO)",
             E + "spec file spec.json is a named pipe (FIFO), not a regular file",
             files(lambda d: (t.bar(d), os.mkfifo(d / "spec.json")), spec=None)),
        # notes of the pass
        Case("spec-duplicate-key", "reliability", "a spec object holding `version` twice",
             E + "spec is not valid: the key 'version' appears twice in one object",
             t.spec_row(deep_text)),
        Case("spec-too-big", "reliability", "a spec file over `POSECORE_MAX_SPEC_BYTES=200`",
             E + f"spec file spec.json is {len(json.dumps(GOOD))} bytes, over the cap of 200 "
                 f"(set POSECORE_MAX_SPEC_BYTES to raise it)",
             t.spec_row(GOOD), env={"POSECORE_MAX_SPEC_BYTES": "200"}),
    ]
