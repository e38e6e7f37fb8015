"""``posecore bench``: posecore's stages against the paper's method and peer libraries.

Every figure is the median of several runs; ours and the baseline run interleaved
(ours, baseline, ours, baseline, ...) in this one process on the same inputs, so
machine noise hits both alike.  ``--quick`` shrinks the inputs (seconds, for the
tests); the full run takes some minutes.  ``--json FILE`` writes the records::

    {"case": "weights-512-20", "baseline": "paper-grid", "ours_s": ..., "baseline_s": ...,
     "ratio": baseline_s / ours_s, "target": "...", "met": true, ...}

Cases: ``weights-<box>-<cage vertices>`` (baselines ``paper-grid``, ``libigl``),
``render-<box>`` (``skimage``, ``remap``), ``drag-1mp`` (``remap``), ``fill-<name>``
(``inpaint-biharmonic``), ``scale-*`` (fitted exponents) and ``memory-<box>`` (peak RSS
of a subprocess).  Records whose baseline was not run in full say so in ``note``
(``extrapolated: true``).
"""
from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import sys
import time
from typing import Callable

import numpy as np

from .data import Cage, Patch, Selection

# ----------------------------------------------------------------------------- helpers


def _timeit(fn: Callable[[], object]) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def interleaved(ours: Callable, baseline: Callable | None, runs: int, baseline_runs: int | None = None,
                warmup: bool = True) -> tuple[float, float | None]:
    """Median seconds of ``ours`` and ``baseline``, run alternately (after one warm-up of ours)."""
    if warmup:
        ours()
    baseline_runs = runs if baseline_runs is None else baseline_runs
    a, b = [], []
    for i in range(max(runs, baseline_runs)):
        if i < runs:
            a.append(_timeit(ours))
        if baseline is not None and i < baseline_runs:
            b.append(_timeit(baseline))
    return float(np.median(a)), (float(np.median(b)) if b else None)


def record(case: str, baseline: str, ours_s: float | None, baseline_s: float | None,
           target: str = "", met: bool | None = None, **extra) -> dict:
    ratio = baseline_s / ours_s if (ours_s and baseline_s is not None) else None
    rec = {"case": case, "baseline": baseline, "ours_s": ours_s, "baseline_s": baseline_s,
           "ratio": ratio, "target": target, "met": met}
    rec.update(extra)
    return rec


def single_thread_blas() -> list[str]:
    """Limit every loaded OpenBLAS to one thread (the kernels compared are single-threaded).

    On a small, busy machine OpenBLAS's spinning worker threads can make the level-1
    calls inside an iterative solver a hundred times slower; one thread keeps the
    comparison about the algorithms.  Returns the libraries changed.
    """
    import ctypes
    changed = []
    try:
        with open("/proc/self/maps") as fh:
            libs = sorted({ln.split()[-1] for ln in fh if "openblas" in ln.lower() and ".so" in ln})
    except OSError:
        return changed
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for sym in ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
                    "openblas_set_num_threads64_", "openblas_set_num_threads"):
            fn = getattr(lib, sym, None)
            if fn is not None:
                fn(1)
                changed.append(os.path.basename(path))
                break
    return changed


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    mem = ""
    try:
        pages = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        mem = f", {pages / 2**30:.0f} GB RAM"
    except (ValueError, OSError, AttributeError):
        pass
    import scipy
    return (f"{cpu}, {os.cpu_count()} cores{mem}; {platform.system()} {platform.release()}; "
            f"Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}")


def blob_cage(k: int, box: int) -> np.ndarray:
    """A non-convex blob polygon with ``k`` vertices filling most of a ``box``-pixel square."""
    t = np.linspace(0.0, 2.0 * np.pi, k, endpoint=False)
    r = 0.5 * box * (0.8 + 0.15 * np.sin(3.0 * t))
    return np.column_stack([box / 2 + r * np.cos(t), box / 2 + r * np.sin(t)])


def as_cage(vertices: np.ndarray) -> Cage:
    k = len(vertices)
    return Cage(vertices=vertices, owners=np.zeros(k, int), frames=np.zeros(k, int),
                local=np.zeros((k, 2)), extra=np.zeros(k, bool), generator="bench")


def texture(h: int, w: int, seed: int = 0) -> np.ndarray:
    """Smooth premultiplied RGBA test pixels (float32)."""
    rng = np.random.default_rng(seed)
    small = rng.random((max(h // 8, 2), max(w // 8, 2), 4)).astype(np.float32)
    from scipy import ndimage
    img = ndimage.zoom(small, (h / small.shape[0], w / small.shape[1], 1), order=1)[:h, :w]
    img[..., 3] = 1.0
    return np.ascontiguousarray(img, np.float32)


def posed_cage(cage: np.ndarray, box: int) -> np.ndarray:
    """Bend the cage: turn the vertices right of the centre by 20 degrees about the centre."""
    c = np.array([box / 2, box / 2])
    out = cage.copy()
    right = cage[:, 0] > c[0] + 0.1 * box
    a = math.radians(20)
    rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    out[right] = (cage[right] - c) @ rot.T + c
    return out


# ----------------------------------------------------------------------------- 1. weights


def paper_grid_solver(cage: np.ndarray, rtol: float = 1e-6, columns: int | None = None):
    """The paper's method: 5-point Laplacian on the pixel grid, one CG solve per cage vertex.

    Unknowns are the pixel centres inside the cage; their outside 4-neighbours carry
    the boundary value of their nearest point on the cage (the paper's Dirichlet ring).

    Returns a callable running setup + ``columns`` of the K per-vertex solves (all when
    None) and the number of unknowns.  scipy's CG (compiled sparse mat-vec, vectorised
    vector updates) to ``rtol`` relative residual, started from zero.
    """
    import scipy.sparse as sp
    from scipy.sparse.linalg import cg

    from .geometry import points_in_polygon
    from .solvers.boundary import boundary_values

    def grid_system(cage):
        """Pixel centres of the cage's box, those inside, and their outside 4-neighbours."""
        x0, y0 = np.floor(cage.min(axis=0)) - 1
        x1, y1 = np.ceil(cage.max(axis=0)) + 2
        gx, gy = np.meshgrid(np.arange(x0, x1) + 0.5, np.arange(y0, y1) + 0.5)
        h, w = gx.shape
        pts = np.column_stack([gx.ravel(), gy.ravel()])
        inside = points_in_polygon(pts, cage).reshape(h, w)
        ring = np.zeros_like(inside)
        ring[1:] |= inside[:-1]
        ring[:-1] |= inside[1:]
        ring[:, 1:] |= inside[:, :-1]
        ring[:, :-1] |= inside[:, 1:]
        ring &= ~inside
        return pts, inside, ring, (h, w)

    def run():
        pts, inside, ring, (h, w) = grid_system(cage)
        unknown = np.flatnonzero(inside.ravel())
        uidx = -np.ones(h * w, np.int64)
        uidx[unknown] = np.arange(len(unknown))
        ring_flat = np.flatnonzero(ring.ravel())
        known = -np.ones(h * w, np.int64)
        known[ring_flat] = np.arange(len(ring_flat))
        g_ring = boundary_values(pts[ring_flat], cage)
        r, c = np.divmod(unknown, w)
        rows, cols = [np.arange(len(unknown))], [np.arange(len(unknown))]
        vals = [np.full(len(unknown), 4.0)]
        brow, bcol = [], []
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            nb = (r + dr) * w + (c + dc)
            isu = uidx[nb] >= 0
            rows.append(np.flatnonzero(isu))
            cols.append(uidx[nb[isu]])
            vals.append(np.full(int(isu.sum()), -1.0))
            brow.append(np.flatnonzero(~isu))
            bcol.append(known[nb[~isu]])
        n = len(unknown)
        A = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
        brow, bcol = np.concatenate(brow), np.concatenate(bcol)
        B = sp.csr_matrix((np.ones(len(brow)), (brow, bcol)), shape=(n, len(ring_flat)))
        k = len(cage) if columns is None else min(columns, len(cage))
        out = np.empty((n, k))
        for j in range(k):  # one solve per cage vertex, as the paper does
            b = B @ g_ring[:, j]
            out[:, j], info = cg(A, b, rtol=rtol, atol=0.0, maxiter=20 * int(math.sqrt(n)) + 1000)
        return out

    pts, inside, _, _ = grid_system(cage)
    return run, int(inside.sum())


def bench_weights(quick: bool) -> list[dict]:
    from .solvers.harmonic import HarmonicSolver
    boxes = (256,) if quick else (256, 512, 1024)
    sizes = (10,) if quick else (10, 20, 40)
    runs = 3 if quick else 5
    out = []
    solver = HarmonicSolver()
    for box in boxes:
        for k in sizes:
            C = blob_cage(k, box)
            cage = as_cage(C)
            cols = None if box <= 512 else 4
            grid_run, unknowns = paper_grid_solver(C, columns=cols)
            ours = lambda: solver.solve(cage)  # noqa: E731
            w = ours()
            grid_runs = 1 if (quick or box >= 512) else 3
            t_ours, t_grid = interleaved(ours, grid_run, runs, grid_runs)
            solved = k if cols is None else min(cols, k)
            note = ""
            if solved < k:  # the K per-vertex solves are alike: scale the measured ones
                # setup is counted once; it is cheap next to the CG solves
                t_grid = t_grid * k / solved
                note = f"extrapolated: {solved} of {k} per-vertex CG solves timed, scaled by {k}/{solved}"
            target = "ratio >= 300" if (box, k) == (512, 20) else ""
            met = (t_grid / t_ours >= 300) if target else None
            out.append(record(f"weights-{box}-{k}", "paper-grid", t_ours, t_grid, target, met,
                              mesh_vertices=len(w.points), grid_unknowns=unknowns, cg_rtol=1e-6,
                              baseline_runs=grid_runs, extrapolated=solved < k, note=note))
    return out


def bench_weights_igl(quick: bool) -> list[dict]:
    """Our solve step versus ``igl.harmonic`` on the very same mesh and boundary values."""
    from .solvers.boundary import boundary_values
    from .solvers.harmonic import solve_harmonic, triangulate
    try:
        import igl
    except ImportError:  # libigl is a benchmark-only dependency
        igl = None
    boxes = (256,) if quick else (256, 512, 1024)
    sizes = (10,) if quick else (10, 20, 40)
    runs = 5 if quick else 15
    out = []
    for box in boxes:
        for k in sizes:
            C = blob_cage(k, box)
            if igl is None:
                out.append(record(f"weights-{box}-{k}", "libigl", None, None, "", None,
                                  note="libigl not installed (pip install posecore[bench])"))
                continue
            P, T, B = triangulate(C)
            bv = boundary_values(P[B], C)
            b = np.flatnonzero(B).astype(np.int64)
            F = np.ascontiguousarray(T, np.int64)
            ours_solve = lambda: solve_harmonic(P, T, B, bv)  # noqa: E731
            igl_solve = lambda: igl.harmonic(P, F, b, bv, 1)  # noqa: E731
            igl_solve()
            t_o, t_i = interleaved(ours_solve, igl_solve, runs)
            diff = float(np.abs(ours_solve() - igl_solve()).max())
            ratio = t_i / t_o
            out.append(record(f"weights-{box}-{k}", "libigl", t_o, t_i, "ratio >= 1/1.2; max|diff| <= 1e-8",
                              bool(ratio >= 1 / 1.2 and diff <= 1e-8), max_abs_diff=diff,
                              mesh_vertices=len(P), mesh_triangles=len(T),
                              note="solve step only: Laplacian + factorisation + solve, same V, F, b, bc"))
    return out


# ----------------------------------------------------------------------------- 2. render


def render_setup(box: int, k: int = 20, max_area: float | None = None):
    from .solvers.harmonic import HarmonicSolver
    from .warpers.mesh import posed_box
    from .warpers.raster import rasterize
    C = blob_cage(k, box)
    w = HarmonicSolver().solve(as_cage(C), max_area)
    img = texture(box, box)
    part = Patch(img, 0, 0)
    posed = w.deform(posed_cage(C, box))
    canvas = (2 * box, 2 * box)
    order = np.arange(len(w.triangles))
    bx = posed_box(posed, canvas[1], canvas[0])
    coords, hit = rasterize(posed, w.triangles, order, w.points, bx)
    return w, part, posed, order, canvas, bx, coords, hit


def remap_fn(img: np.ndarray, coords: np.ndarray):
    """One bilinear remap (``map_coordinates``, order 1) of every channel at ``coords``."""
    from scipy import ndimage
    cy = np.ascontiguousarray(coords[..., 1] - 0.5)
    cx = np.ascontiguousarray(coords[..., 0] - 0.5)
    h, w = cy.shape

    def run():
        o = np.empty((h, w, img.shape[2]), np.float32)
        for c in range(img.shape[2]):
            o[..., c] = ndimage.map_coordinates(img[..., c], [cy, cx], order=1, mode="constant", cval=0.0)
        return o
    return run


def skimage_fn(img, rest, posed, bx):
    """scikit-image's piecewise-affine backward warp from the posed to the rest mesh."""
    import warnings

    from skimage.transform import PiecewiseAffineTransform, warp

    src = posed - np.array([bx[0], bx[1]]) - 0.5    # output pixel centres at integers
    dst = rest - 0.5
    shape = (bx[3] - bx[1], bx[2] - bx[0])

    def run():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            if hasattr(PiecewiseAffineTransform, "from_estimate"):
                tf = PiecewiseAffineTransform.from_estimate(src, dst)
            else:
                tf = PiecewiseAffineTransform()
                tf.estimate(src, dst)
        return warp(img, tf, output_shape=shape, order=1, mode="constant", cval=0.0)
    return run


def bench_render(quick: bool) -> list[dict]:
    from .warpers.mesh import MeshWarper
    warper = MeshWarper()
    out = []
    boxes = (256,) if quick else (512, 1024, 2048)
    for box in boxes:
        # quick: a coarse mesh (both sides use it) so that skimage's per-triangle setup stays short
        max_area = (box * box) / 300.0 if quick else None
        w, part, posed, order, canvas, bx, coords, hit = render_setup(box, max_area=max_area)
        ours = lambda: warper.warp(part, w.points, posed, w.triangles, order, canvas)  # noqa: E731
        px = (bx[2] - bx[0]) * (bx[3] - bx[1])
        sk_runs = 1 if (quick or box >= 1024) else 3
        t_o, t_s = interleaved(ours, skimage_fn(part.pixels, w.points, posed, bx), 5, sk_runs)
        t_o2, t_r = interleaved(ours, remap_fn(part.pixels, coords), 9)
        common = dict(output_pixels=px, covered_pixels=int(hit.sum()), mesh_vertices=len(w.points),
                      mesh_triangles=len(w.triangles))
        out.append(record(f"render-{box}", "skimage", t_o, t_s, "ratio >= 50", bool(t_s / t_o >= 50),
                          baseline_runs=sk_runs,
                          note="PiecewiseAffineTransform (Delaunay of the same posed vertices) + warp order 1",
                          **common))
        out.append(record(f"render-{box}", "remap", t_o2, t_r, "ratio >= 0.5", bool(t_r / t_o2 >= 0.5),
                          note="map_coordinates order 1, 4 channels, at our rest coordinates", **common))
    return out


# ----------------------------------------------------------------------------- 3. drag


def drag_setup(side: int = 1024):
    """A round part of ``side`` pixels on a canvas, with a 3-joint chain across it: a real rig."""
    from .pipeline import build_rig
    from .spec import PartSpec, Spec
    H = W = side + 256
    yy, xx = np.mgrid[0:H, 0:W]
    c = (H / 2, W / 2)
    cov = (((yy + 0.5 - c[0]) ** 2 + (xx + 0.5 - c[1]) ** 2) < (side / 2 - 8) ** 2).astype(np.float32)
    layer = texture(H, W) * cov[..., None]
    bones = ((c[1] - side * 0.42, c[0]), (c[1], c[0]), (c[1] + side * 0.42, c[0]))
    part = PartSpec(name="disc", selection=(), bones=bones, pose=bones)
    spec = Spec(parts=(part,))
    rig = build_rig(layer, part, spec, selection=Selection(cov))
    return rig, np.asarray(bones), (H, W)


def bench_drag(quick: bool) -> list[dict]:
    from .pipeline import pose_part
    from .warpers.raster import rasterize
    rig, bones, canvas = drag_setup(512 if quick else 1024)
    poses = []
    for deg in (25.0, 30.0):  # alternate: every drag moves to new pixels
        a = math.radians(deg)
        j = bones.copy()
        d = bones[2] - bones[1]
        j[2] = bones[1] + [d[0] * math.cos(a) - d[1] * math.sin(a), d[0] * math.sin(a) + d[1] * math.cos(a)]
        poses.append(j)
    state = {"i": 0}

    def ours():
        state["i"] += 1
        return pose_part(rig, poses[state["i"] % 2], canvas=canvas)

    p = pose_part(rig, poses[0], canvas=canvas)
    box = (p.patch.x, p.patch.y, p.patch.x + p.patch.pixels.shape[1], p.patch.y + p.patch.pixels.shape[0])
    coords, hit = rasterize(p.points, rig.weights.triangles, rig.draw_order, rig.weights.points, box)
    coords = coords - np.array([rig.part.x, rig.part.y])
    t_o, t_r = interleaved(ours, remap_fn(rig.part.pixels, coords), 9)
    px = p.patch.pixels.shape[0] * p.patch.pixels.shape[1]
    name = "drag-1mp" if not quick else "drag-1mp"
    return [record(name, "remap", t_o, t_r, "ratio >= 1/3", bool(t_r / t_o >= 1 / 3), output_pixels=px,
                   mesh_vertices=len(rig.weights.points), cage_vertices=len(rig.cage.vertices),
                   note=("quick: a 512 px part, not 1 MP; " if quick else "")
                   + "pose_part: cage update + deform + fold check + mesh warp")]


# ----------------------------------------------------------------------------- 4. fill


def bench_fill(quick: bool) -> list[dict]:
    from skimage.restoration import inpaint_biharmonic

    from . import plugins
    n, r = (128, 20) if quick else (512, 80)
    layer = texture(n, n, seed=3)
    yy, xx = np.mgrid[0:n, 0:n]
    hole = ((yy + 0.5 - n / 2) ** 2 + (xx + 0.5 - n / 2) ** 2) < r * r
    layer[hole] = 0.0
    out = []
    try:
        names = plugins.registry().names("hole_fillers")
    except Exception as exc:  # another team's module failing to load must not stop the bench
        return [record("fill-*", "inpaint-biharmonic", None, None, note=f"fillers unavailable: {exc}")]

    def baseline():
        return inpaint_biharmonic(layer, hole, channel_axis=-1)

    for name in names:
        try:
            filler = plugins.get("hole_fillers", name)
            ours = lambda f=filler: f.fill(layer.copy(), hole.copy(), hole.copy())  # noqa: E731
            t_o, t_b = interleaved(ours, baseline, 3)
            out.append(record(f"fill-{name}", "inpaint-biharmonic", t_o, t_b, "", None,
                              hole_pixels=int(hole.sum()), layer=f"{n}x{n}"))
        except Exception as exc:
            out.append(record(f"fill-{name}", "inpaint-biharmonic", None, None,
                              note=f"failed: {type(exc).__name__}: {exc}"))
    return out


# ----------------------------------------------------------------------------- 5. scale


def fit_exponent(x, y) -> float:
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


def bench_scale(quick: bool) -> list[dict]:
    from .solvers.harmonic import HarmonicSolver
    from .warpers.mesh import MeshWarper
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
from posecore.bench import render_setup
from posecore.warpers.mesh import MeshWarper
box = int(sys.argv[1])
t = time.perf_counter()
w, part, posed, order, canvas, bx, coords, hit = render_setup(box)
del coords, hit
out = MeshWarper().warp(part, w.points, posed, w.triangles, order, canvas)
t = time.perf_counter() - t
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, len(w.points), w.values.shape[1],
      w.values.nbytes, part.pixels.nbytes, out.pixels.nbytes, t)
"""


def bench_memory(quick: bool) -> list[dict]:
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
                   note="subprocess ru_maxrss: rest pixels + rig (mesh, weights) + one mesh warp; "
                        "ours_s is that whole run")]


# ----------------------------------------------------------------------------- driver


def _fmt_s(s):
    if s is None:
        return "-"
    return f"{s * 1e3:.2f} ms" if s < 1 else f"{s:.2f} s"


def table(records: list[dict]) -> str:
    lines = ["| case | baseline | ours | baseline | ratio (baseline/ours) | target | met | notes |",
             "|---|---|---|---|---|---|---|---|"]
    for r in records:
        extra = []
        for key in ("max_abs_diff", "exponent", "peak_mb", "mesh_vertices", "grid_unknowns", "output_pixels",
                    "hole_pixels"):
            if r.get(key) is not None:
                v = r[key]
                extra.append(f"{key}={v:.3g}" if isinstance(v, float) else f"{key}={v}")
        if r.get("note"):
            extra.append(str(r["note"]))
        ratio = "-" if r.get("ratio") is None else f"{r['ratio']:.3g}x"
        met = {True: "yes", False: "**no**", None: ""}[r.get("met")]
        lines.append(f"| {r['case']} | {r['baseline']} | {_fmt_s(r.get('ours_s'))} | {_fmt_s(r.get('baseline_s'))} "
                     f"| {ratio} | {r.get('target', '')} | {met} | {'; '.join(extra)} |")
    return "\n".join(lines)


def pose_table(records: list[dict]) -> str:
    """The pose-accuracy records (posecore.bench_pose) as a markdown table of their own fields."""
    skip = {"baseline", "ours_s", "baseline_s", "ratio", "kind"}
    keys = []
    for r in records:
        keys += [k for k in r if k not in skip and k not in keys]
    fmt = lambda v: f"{v:.3g}" if isinstance(v, float) else ("" if v is None else str(v))  # noqa: E731
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(fmt(r.get(k)) for k in keys) + " |" for r in records]
    return "\n".join(lines)


SECTIONS = (("weights", bench_weights), ("weights-igl", bench_weights_igl), ("render", bench_render), ("drag", bench_drag),
            ("fill", bench_fill), ("scale", bench_scale), ("memory", bench_memory))


def run_bench(quick: bool, json_path: str | None, sections: tuple[str, ...] | None = None) -> int:
    """Run the benchmarks, print a markdown table, optionally write the records as JSON."""
    records: list[dict] = []
    import scipy.sparse.linalg  # noqa: F401 - load scipy's OpenBLAS too before limiting it
    blas = single_thread_blas()
    print(f"posecore bench{' --quick' if quick else ''}: {machine()}; "
          f"OpenBLAS threads: {'1' if blas else 'default'}", flush=True)
    for name, fn in SECTIONS:
        if sections and name not in sections:
            continue
        t = time.perf_counter()
        recs = fn(quick)
        records.extend(recs)
        print(f"  {name}: {len(recs)} records in {time.perf_counter() - t:.1f} s", file=sys.stderr, flush=True)
    pose: list[dict] = []
    if not sections or "pose" in sections:
        try:
            from .bench_pose import pose_records
        except ImportError:  # issue 8's module: optional
            pose_records = None
        if pose_records is not None:
            t = time.perf_counter()
            try:
                pose = [{"baseline": r.get("config"), "ours_s": None, "baseline_s": None, "ratio": None,
                         "kind": "pose", **r} for r in pose_records(quick)]
            except Exception as exc:  # noqa: BLE001 - report, do not lose the speed records
                pose = [record("pose-*", "", None, None, kind="pose",
                               note=f"pose benchmark failed: {type(exc).__name__}: {exc}")]
            print(f"  pose: {len(pose)} records in {time.perf_counter() - t:.1f} s", file=sys.stderr, flush=True)
    print(table(records))
    if pose:
        print()
        print(pose_table(pose))
    records.extend(pose)
    if json_path:
        with open(json_path, "w") as fh:
            json.dump(records, fh, indent=1, default=float)
    return 0
