"""Canvas scale: a fixed pair of parts on growing canvases, and growing parts on one canvas.

End to end (read, pose, fill, write), each run in its own process so its peak RSS is its own
(GNU ``time``): the CLI (``posecore pose``), the API (``read_document`` / ``apply_spec`` /
``write_document``, with its stages timed), the same API on whole float canvases
(``apply_spec(windows=False)``, the path before windows; small canvases only) and, beside them,
reading and writing the file alone (what no pose can avoid).  The parts are the sample
``kid_01``'s two arms with its spec; a seed places the picture on the canvas.

Records: ``pose-canvas-<MP>`` per canvas (wall, CPU, peak RSS side by side), ``pose-canvas-fit``
(exponents in canvas pixels of time and peak beyond reading and writing), ``pose-kid-2896x4096``
(kid_01 resampled, spec scaled) and ``pose-part-<px>`` (kid_01 scaled on a fixed canvas).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .common import fit_exponent, record

#: canvas sizes (megapixels) of ``pose-canvas-<MP>``; A4's aspect (the last is A4 at 600 dpi)
CANVAS_MP = (1, 4, 16, 35)
QUICK_MP = (1, 2)
#: the old whole-canvas path runs up to this size (it needs ~200 bytes a canvas pixel)
FULL_PATH_MP = 4

API_SCRIPT = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import posecore
from posecore import apply_spec, load_spec, read_document, write_document
from posecore.fillers.base import FillerBase
mode, src, spec_path, out = sys.argv[1:5]
t_import = time.perf_counter() - t0
def cpu():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime
fill = {"cpu": 0.0, "depth": 0}
inner = FillerBase.fill
def timed_fill(self, *args):  # the hole-filler's CPU (outermost call: auto calls illustration)
    fill["depth"] += 1
    c = cpu()
    try:
        return inner(self, *args)
    finally:
        fill["depth"] -= 1
        if not fill["depth"]:
            fill["cpu"] += cpu() - c
FillerBase.fill = timed_fill
t, c = time.perf_counter(), cpu()
doc = read_document(src)
t_read, c_read = time.perf_counter() - t, cpu() - c
t_pose = c_pose = 0.0
if mode != "rw":
    t, c = time.perf_counter(), cpu()
    result = apply_spec(doc, load_spec(spec_path), windows=(mode == "api"))
    doc = result.flat_document()
    t_pose, c_pose = time.perf_counter() - t, cpu() - c
t, c = time.perf_counter(), cpu()
write_document(out, doc)
t_write, c_write = time.perf_counter() - t, cpu() - c
print(json.dumps({"import_s": t_import, "read_s": t_read, "pose_s": t_pose, "write_s": t_write,
                  "read_cpu_s": c_read, "pose_cpu_s": c_pose, "write_cpu_s": c_write,
                  "fill_cpu_s": fill["cpu"], "pose_cpu_s_without_fill": c_pose - fill["cpu"]}))
"""


TIME = "/usr/bin/time"


def measure(argv: list[str]) -> dict:
    """``argv`` in a child process: wall, CPU (user + sys) and peak RSS (MB) of that child alone.

    Under GNU ``time`` where there is one: a child forked straight from this (large) process
    would report this process's resident size as its own peak (Linux keeps the high-water mark
    across ``exec``); ``time`` is small, so its child's peak is the command's."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    with tempfile.TemporaryDirectory() as tmp:
        usage = Path(tmp) / "usage"
        wrapped = [TIME, "-f", "%e %U %S %M", "-o", str(usage)] + argv if os.path.exists(TIME) else argv
        import resource
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t = time.perf_counter()
        proc = subprocess.run(wrapped, capture_output=True, text=True, env=env)
        wall = time.perf_counter() - t
        res = {"wall_s": wall, "stdout": proc.stdout, "stderr": proc.stderr, "returncode": proc.returncode}
        if usage.exists():
            e, u, s_, m = usage.read_text().split()[-4:]
            res.update(wall_s=float(e), cpu_s=float(u) + float(s_), peak_mb=int(m) / 1024.0)
        else:  # no GNU time: the children's CPU since, and their largest peak so far
            ru = resource.getrusage(resource.RUSAGE_CHILDREN)
            res.update(cpu_s=ru.ru_utime + ru.ru_stime - before.ru_utime - before.ru_stime,
                       peak_mb=ru.ru_maxrss / 1024.0)
        return res


def a4_size(mp: float) -> tuple[int, int]:
    """(width, height) of an A4-shaped canvas of ``mp`` megapixels."""
    w = int(round((mp * 1e6 / 2 ** 0.5) ** 0.5))
    return w, int(round(w * 2 ** 0.5))


def _kid(scale: float = 1.0) -> tuple[np.ndarray, dict]:
    from PIL import Image
    import posecore
    folder = Path(posecore.__file__).parent / "samples"
    img = Image.open(folder / "kid_01.png").convert("RGBA")
    spec = json.loads((folder / "kid_01.pose.json").read_text())
    if scale != 1.0:
        img = img.resize((round(img.width * scale), round(img.height * scale)), Image.LANCZOS)
        spec = shifted_spec(spec, 0, 0, scale)
    return np.asarray(img), spec


def shifted_spec(spec: dict, dx: float, dy: float, scale: float = 1.0) -> dict:
    """``spec`` with every point scaled by ``scale`` then moved by ``(dx, dy)``."""
    def move(points):
        return [[p[0] * scale + dx, p[1] * scale + dy] for p in points]
    out = json.loads(json.dumps(spec))
    for part in out["parts"]:
        part["bones"], part["pose"] = move(part["bones"]), move(part["pose"])
        for step in part["selection"]:
            if "polygon" in step:
                step["polygon"] = move(step["polygon"])
    return out


def make_case(folder: Path, name: str, picture: np.ndarray, spec: dict, size: tuple[int, int],
              seed: int) -> tuple[Path, Path]:
    """``picture`` at a seeded place on a white ``size`` canvas (PNG) and its moved spec."""
    from posecore.data import PixelFormat
    from posecore.formats.oiio import write_flat
    from posecore.pixels import to_working
    w, h = size
    ph, pw = picture.shape[:2]
    rng = np.random.default_rng(seed)
    x, y = int(rng.integers(0, w - pw + 1)), int(rng.integers(0, h - ph + 1))
    canvas = np.full((h, w, 4), 255, np.uint8)
    a = picture[..., 3:4].astype(np.float32) / 255.0
    canvas[y:y + ph, x:x + pw, :3] = np.rint(picture[..., :3] * a + 255.0 * (1.0 - a)).astype(np.uint8)
    src = folder / f"{name}.png"
    fmt = PixelFormat("uint8", 4, True)
    write_flat(src, to_working(canvas, fmt), fmt)
    spec_path = folder / f"{name}.json"
    spec_path.write_text(json.dumps(shifted_spec(spec, x, y)))
    return src, spec_path


def run_case(folder: Path, src: Path, spec: Path, modes=("cli", "api", "rw")) -> dict:
    """Every mode on one input: {mode: {wall_s, cpu_s, peak_mb, stages}}."""
    res = {}
    for mode in modes:
        out = folder / f"{src.stem}-{mode}.png"
        if mode == "cli":
            argv = [sys.executable, "-m", "posecore", "pose", str(src), "-s", str(spec), "-o", str(out)]
        else:
            argv = [sys.executable, "-c", API_SCRIPT, mode, str(src), str(spec), str(out)]
        r = measure(argv)
        if r["returncode"] != 0:
            raise RuntimeError(f"{mode} on {src.name} failed: {r['stderr'].strip()[-400:]}")
        if mode != "cli":
            r.update(json.loads(r["stdout"].strip().splitlines()[-1]))
        res[mode] = {k: v for k, v in r.items() if k not in ("stdout", "stderr", "returncode")}
    return res


def _flat(res: dict) -> dict:
    out = {}
    for mode, r in res.items():
        for k, v in r.items():
            out[f"{mode}_{k}"] = round(v, 3) if isinstance(v, float) else v
    return out


def bench_canvas(quick: bool, seed: int = 2) -> list[dict]:
    """``pose-canvas-<MP>``: the kid's two arms on A4 canvases of growing size."""
    picture, spec = _kid()
    out = []
    sizes = QUICK_MP if quick else CANVAS_MP
    rows = []
    with tempfile.TemporaryDirectory(prefix="posecore-canvas-") as tmp:
        folder = Path(tmp)
        for mp in sizes:
            size = a4_size(mp)
            src, spec_path = make_case(folder, f"canvas-{mp}", picture, spec, size, seed + mp)
            modes = ("cli", "api", "rw") + (("full",) if mp <= FULL_PATH_MP else ())
            res = run_case(folder, src, spec_path, modes)
            rows.append((size[0] * size[1], res))
            full = res.get("full")
            a4 = mp == 35  # the A4 page at 600 dpi: <= 8 s and <= 2 GB
            cli = res["cli"]
            out.append(record(f"pose-canvas-{mp}", "whole-canvas" if full else "read-write",
                              res["api"]["wall_s"], (full or res["rw"])["wall_s"],
                              "<= 8 s CPU and <= 2 GB" if a4 else "",
                              bool(cli["cpu_s"] <= 8 and cli["peak_mb"] <= 2048) if a4 else None,
                              canvas=f"{size[0]}x{size[1]}", peak_mb=cli["peak_mb"],
                              load=os.getloadavg()[0], **_flat(res),
                              note="CLI and API end to end, each its own process (wall, cpu, peak RSS)"))
            for f in folder.glob(f"canvas-{mp}*-*.png"):
                f.unlink()
    out.append(fit_record("pose-canvas-fit", rows))
    return out


def fit_record(case: str, rows) -> dict:
    """Exponents in canvas pixels: total, read+write alone, and what posing adds beyond them."""
    px = [p for p, _ in rows]
    fits = {}
    for what in ("wall_s", "cpu_s", "peak_mb"):
        total = [r["cli"][what] for _, r in rows]
        rw = [r["rw"][what] for _, r in rows]
        beyond = [max(t - b, 1e-3) for t, b in zip(total, rw)]
        fits[f"exponent_{what}"] = fit_exponent(px, total)
        fits[f"exponent_{what}_rw"] = fit_exponent(px, rw)
        fits[f"exponent_{what}_beyond_rw"] = fit_exponent(px, beyond)
        fits[f"growth_{what}_beyond_rw"] = beyond[-1] / beyond[0] if len(rows) > 1 else None
    growth = [fits["growth_cpu_s_beyond_rw"], fits["growth_peak_mb_beyond_rw"]]
    first_16 = [i for i, p in enumerate(px) if p <= 17e6]
    met = None
    if len(first_16) > 1:
        i = first_16[-1]
        met = all(
            (rows[i][1]["cli"][w] - rows[i][1]["rw"][w]) / max(rows[0][1]["cli"][w] - rows[0][1]["rw"][w], 1e-3)
            <= 1.5 for w in ("cpu_s", "peak_mb"))
    return record(case, "fit", None, None, "<= 1.5x beyond read+write, 1 -> 16.8 MP", met,
                  exponent=fits["exponent_cpu_s_beyond_rw"], pixels=px, growth=growth, **fits,
                  note="exponent: CLI CPU time minus read+write's, in canvas pixels (wall: shared "
                       "machine, see the records' load)")


def bench_kid_large(quick: bool, seed: int = 2) -> list[dict]:
    """kid_01 resampled to 2896x4096 with its spec scaled: the issue's case."""
    if quick:
        return []
    picture, spec = _kid(4096 / 1123)
    with tempfile.TemporaryDirectory(prefix="posecore-kid-") as tmp:
        folder = Path(tmp)
        src, spec_path = make_case(folder, "kid-2896x4096", picture, spec, picture.shape[1::-1], seed)
        res = run_case(folder, src, spec_path)
    c = res["cli"]
    return [record("pose-kid-2896x4096", "read-write", c["cpu_s"], res["rw"]["cpu_s"],
                   "<= 4 s CPU and <= 1 GB", bool(c["cpu_s"] <= 4 and c["peak_mb"] <= 1024),
                   peak_mb=c["peak_mb"], load=os.getloadavg()[0], **_flat(res),
                   note="CLI CPU time (wall beside it with the load average); api_fill_cpu_s: the "
                        "hole-filler's share")]


def bench_parts(quick: bool, seed: int = 2) -> list[dict]:
    """``pose-part-<px>``: the kid scaled (its arms grow) on one fixed canvas."""
    scales = (1.0, 1.25) if quick else (1.0, 2.0, 3.0)  # the picture fits the quick 2 MP canvas
    size = a4_size(2 if quick else 16)
    out, rows = [], []
    with tempfile.TemporaryDirectory(prefix="posecore-part-") as tmp:
        folder = Path(tmp)
        for s in scales:
            picture, spec = _kid(s)
            arm = np.asarray(spec["parts"][0]["selection"][0]["polygon"])
            px = int(round(np.ptp(arm[:, 0])))
            src, spec_path = make_case(folder, f"part-{px}", picture, spec, size, seed)
            res = run_case(folder, src, spec_path, ("cli", "api"))
            rows.append((px, res))
            out.append(record(f"pose-part-{px}", "fixed-canvas", res["api"]["wall_s"], None, "", None,
                              canvas=f"{size[0]}x{size[1]}", peak_mb=res["cli"]["peak_mb"],
                              load=os.getloadavg()[0], **_flat(res),
                              note="part width px (left arm's lasso); kid_01 scaled on a fixed canvas"))
    px = [p * p for p, _ in rows]
    out.append(record("pose-part-fit", "fit", None, None, "", None,
                      exponent=fit_exponent(px, [r["api"]["pose_s"] for _, r in rows]),
                      exponent_peak=fit_exponent(px, [r["cli"]["peak_mb"] for _, r in rows]),
                      note="exponent of the API's pose time in the part's area (width squared)"))
    return out


SECTIONS = (("pose-canvas", bench_canvas), ("pose-kid", bench_kid_large), ("pose-part", bench_parts))
