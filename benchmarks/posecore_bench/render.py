"""Render and drag: the mesh warp against scikit-image, a plain bilinear remap and the limit.

The limit rows: OpenCV's ``cv2.remap`` (bilinear, the same output pixels, channels and dtype,
at the source coordinates the warp samples, computed beforehand), and the memory-bandwidth
floor, one ``np.copyto`` of the output.  OpenCV and numba run on one thread on both sides.
"""
from __future__ import annotations

import math

import numpy as np

from posecore.data import Patch, Selection

from .common import as_cage, blob_cage, interleaved, posed_cage, record, texture


def render_setup(box: int, k: int = 20, max_area: float | None = None):
    from posecore.solvers.harmonic import HarmonicSolver
    from posecore.warpers.mesh import posed_box
    from posecore.warpers.raster import rasterize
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


def limit_fns(img: np.ndarray, coords: np.ndarray, hit: np.ndarray):
    """``cv2.remap`` of ``img`` at ``coords`` (rest positions; unhit: outside) and a copy of its output."""
    import cv2

    from posecore.warpers.maps import OUTSIDE
    where = np.ascontiguousarray(coords - 0.5, np.float32)
    where[~hit] = OUTSIDE
    src = np.ascontiguousarray(img, np.float32)

    def remap():
        return cv2.remap(src, where, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    out = remap()
    dst = np.empty_like(out)
    return remap, (lambda: np.copyto(dst, out))


def one_thread() -> None:
    """OpenCV and numba on one thread (the kernels compared run on one)."""
    import cv2
    import numba
    cv2.setNumThreads(1)
    numba.set_num_threads(1)


def paired(ours, baseline, runs: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Wall seconds of ``runs`` pairs (ours, then the baseline), after one warm-up of each, and
    the CPU seconds of this thread in each run (what preemption by other processes leaves out)."""
    import time
    ours(), baseline()
    t = np.empty((runs, 2))
    c = np.empty((runs, 2))
    for i in range(runs):
        for j, fn in enumerate((ours, baseline)):
            c0 = time.thread_time()
            t0 = time.perf_counter()
            fn()
            t[i, j] = time.perf_counter() - t0
            c[i, j] = time.thread_time() - c0
    return t[:, 0], t[:, 1], c[:, 0], c[:, 1]


def limit_records(case: str, ours, img, coords, hit, target: float, runs: int = 15, **common) -> list[dict]:
    """The ``cv2.remap`` row (``ours`` within ``target`` times of it) and the ``np.copyto`` floor.

    The times are the fastest of ``runs`` interleaved pairs: on a shared 2-core machine a run
    of a few milliseconds is often preempted for tens of milliseconds, more often the longer
    it runs, which skews medians against the slower side.  min / p10 / median of both sides
    are in the note; ``cpu_ratio`` is the same comparison in this thread's CPU time (both
    sides run on this one thread), which preemption does not inflate.
    """
    out = []
    remap, copy = limit_fns(img, coords, hit)
    for name, fn, note in (("cv2.remap", remap, "the limit: cv2.remap bilinear, same output pixels, 4 ch float32, 1 thread"),
                           ("copyto", copy, "memory-bandwidth floor: one np.copyto of the output")):
        t_o, t_b, c_o, c_b = paired(ours, fn, runs)
        spread = "; ".join(f"{side} min / p10 / median {t.min() * 1e3:.3g} / {np.percentile(t, 10) * 1e3:.3g} / "
                           f"{np.median(t) * 1e3:.3g} ms" for side, t in (("ours", t_o), (name, t_b)))
        met = bool(t_b.min() / t_o.min() >= 1 / target) if name == "cv2.remap" else None
        out.append(record(case, name, float(t_o.min()), float(t_b.min()),
                          f"ratio >= 1/{target:g}" if met is not None else "", met,
                          ours_cpu_s=float(c_o.min()), baseline_cpu_s=float(c_b.min()),
                          cpu_ratio=float(c_b.min() / c_o.min()),
                          note=f"{note}; fastest of {runs} pairs; {spread}", **common))
    return out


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
    from posecore.warpers.mesh import MeshWarper
    one_thread()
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
        out += limit_records(f"render-{box}", ours, part.pixels, coords - np.array([part.x, part.y]), hit, 2.0,
                             **common)
    return out


def drag_setup(side: int = 1024):
    """A round part of ``side`` pixels on a canvas, with a 3-joint chain across it: a real rig."""
    from posecore.pipeline import build_rig
    from posecore.spec import PartSpec, Spec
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
    one_thread()
    out = []
    for name, side in ((("drag-1mp", 512),) if quick else (("drag-1mp", 1024), ("drag-4mp", 2048))):
        out += drag_records(name, side, quick)
    return out


def drag_records(name: str, side: int, quick: bool) -> list[dict]:
    from posecore.pipeline import pose_part
    from posecore.warpers.raster import rasterize
    rig, bones, canvas = drag_setup(side)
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
    t_o, t_r = interleaved(ours, remap_fn(rig.part.pixels, coords), 5)
    px = p.patch.pixels.shape[0] * p.patch.pixels.shape[1]
    common = dict(output_pixels=px, mesh_vertices=len(rig.weights.points), cage_vertices=len(rig.cage.vertices))
    note = ("quick: a 512 px part, not 1 MP; " if quick else "") + "pose_part: cage update + deform + fold check + mesh warp"
    return [record(name, "remap", t_o, t_r, "ratio >= 1/3", bool(t_r / t_o >= 1 / 3), note=note, **common),
            *limit_records(name, ours, rig.part.pixels, coords, hit, 3.0, **common)]


#: (section name, function(quick) -> records), run in this order by `posecore bench`
SECTIONS = (("render", bench_render), ("drag", bench_drag))
