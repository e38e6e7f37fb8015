"""Scale: fitted exponents of time in pixels and cage size, and peak memory of a big part."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np

from .common import as_cage, blob_cage, fit_exponent, interleaved, record
from .render import render_setup


def bench_scale(quick: bool) -> list[dict]:
    from posecore.solvers.harmonic import HarmonicSolver
    from posecore.warpers.mesh import MeshWarper
    warper = MeshWarper()
    out = []
    boxes = (128, 256, 512) if quick else (256, 512, 1024, 2048)
    px, ts = [], []
    for box in boxes:
        w, part, posed, order, canvas, bx, _, _ = render_setup(box)
        t, _ = interleaved(lambda: warper.warp(part, w.points, posed, w.triangles, order, canvas), None, 5)
        px.append((bx[2] - bx[0]) * (bx[3] - bx[1]))
        ts.append(t)
    e = fit_exponent(px, ts)
    out.append(record("scale-render-pixels", "fit", None, None, "exponent <= 1.1", bool(e <= 1.1),
                      exponent=e, pixels=px, seconds=ts))
    solver = HarmonicSolver()
    ks = (10, 20, 40) if quick else (10, 20, 40, 80)
    tk = []
    for k in ks:
        cage = as_cage(blob_cage(k, 512))
        tk.append(interleaved(lambda: solver.solve(cage), None, 5)[0])
    out.append(record("scale-weights-cage", "fit", None, None, "", None, exponent=fit_exponent(ks, tk),
                      cage_vertices=list(ks), seconds=tk))
    tb = []
    for box in boxes:
        cage = as_cage(blob_cage(20, box))
        tb.append(interleaved(lambda: solver.solve(cage), None, 5)[0])
    out.append(record("scale-weights-pixels", "fit", None, None, "", None,
                      exponent=fit_exponent([b * b for b in boxes], tb), pixels=[b * b for b in boxes],
                      seconds=tb, note="the mesh is sized to the part: ~constant vertex count"))
    return out


MEMORY_SCRIPT = r"""
import resource, sys, time
import numpy as np
from posecore_bench.render import render_setup
from posecore.warpers.mesh import MeshWarper
box = int(sys.argv[1])
t = time.perf_counter()
w, part, posed, order, canvas, bx, coords, hit = render_setup(box)
del coords, hit
out = MeshWarper().warp(part, w.points, posed, w.triangles, order, canvas)
t = time.perf_counter() - t
try:  # this process's own high-water mark (kB)
    peak_kb = next(int(l.split()[1]) for l in open("/proc/self/status") if l.startswith("VmHWM:"))
except (OSError, StopIteration):
    peak_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
print(peak_kb, len(w.points), w.values.shape[1],
      w.values.nbytes, part.pixels.nbytes, out.pixels.nbytes, t)
"""


def bench_memory(quick: bool) -> list[dict]:
    """Peak resident memory of one big part's rig and warp, in a fresh process.

    The peak is the child's ``VmHWM`` (the high-water mark of its own address space): Linux
    carries a parent's resident size into ``ru_maxrss`` across the ``exec`` of a child spawned
    from it, so under ``posecore bench`` (a process of a few GB by then) ``ru_maxrss`` reported
    the bench's own size, not the warp's.
    """
    box = 2048 if quick else 4096
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    proc = subprocess.run([sys.executable, "-c", MEMORY_SCRIPT, str(box)], capture_output=True, text=True, env=env)
    if proc.returncode != 0:
        return [record(f"memory-{box}", "limit-2GB", None, None, "peak < 2048 MB", False,
                       note=f"subprocess failed: {proc.stderr.strip().splitlines()[-1:]}")]
    rss_kb, m, k, wbytes, inbytes, outbytes, t = proc.stdout.split()
    peak_mb = int(rss_kb) / 1024.0
    return [record(f"memory-{box}", "limit-2GB", float(t), None, "peak < 2048 MB", bool(peak_mb < 2048),
                   peak_mb=peak_mb, mesh_vertices=int(m), cage_vertices=int(k),
                   weights_mb=int(wbytes) / 2**20, part_mb=int(inbytes) / 2**20, output_mb=int(outbytes) / 2**20,
                   note="subprocess VmHWM: rest pixels + rig (mesh, weights) + one mesh warp; "
                        "ours_s is that whole run")]



#: (section name, function(quick) -> records), run in this order by `posecore bench`
SECTIONS = (("scale", bench_scale), ("memory", bench_memory))
