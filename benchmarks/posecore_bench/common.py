"""Shared helpers of the benchmarks: interleaved timing, records, test inputs, tables."""
from __future__ import annotations

import math
import os
import platform
import time
from typing import Callable

import numpy as np

from posecore.data import Cage


def _timeit(fn: Callable[[], object]) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


class Timing(float):
    """A median in seconds (use it as a float) that also carries its runs: min, max and each one.

    :func:`record` stores ``min`` / ``max`` / ``runs`` and the runs themselves (``samples``, in
    the order they ran) beside the median, so every row of every table shows the spread of its
    interleaved repetitions, and the ratio's range can pair run *i* of ours with run *i* of the
    baseline (measured back to back: see :mod:`.reproduce`).
    """

    min: float
    max: float
    runs: int
    samples: list[float]

    def __new__(cls, samples):
        samples = [float(s) for s in samples]
        self = super().__new__(cls, float(np.median(samples)))
        self.min, self.max, self.runs, self.samples = min(samples), max(samples), len(samples), samples
        return self

    def scaled(self, factor: float) -> "Timing":
        """The same runs times ``factor`` (an extrapolation)."""
        return Timing([s * factor for s in self.samples])


def interleaved(ours: Callable, baseline: Callable | None, runs: int, baseline_runs: int | None = None,
                warmup: bool = True) -> tuple[Timing, Timing | None]:
    """Median seconds of ``ours`` and ``baseline``, run alternately (after one warm-up of ours).

    The medians are :class:`Timing` floats that also carry the min and max of the runs.
    """
    if warmup:
        ours()
    baseline_runs = runs if baseline_runs is None else baseline_runs
    a, b = [], []
    for i in range(max(runs, baseline_runs)):
        if i < runs:
            a.append(_timeit(ours))
        if baseline is not None and i < baseline_runs:
            b.append(_timeit(baseline))
    return Timing(a), (Timing(b) if b else None)


def _spread_fields(prefix: str, t) -> dict:
    if not isinstance(t, Timing):
        return {}
    return {f"{prefix}_min_s": t.min, f"{prefix}_max_s": t.max, f"{prefix}_runs": t.runs,
            f"{prefix}_samples": [float(f"{s:.4g}") for s in t.samples]}


def record(case: str, baseline: str, ours_s: float | None, baseline_s: float | None,
           target: str = "", met: bool | None = None, **extra) -> dict:
    """One row: ``ours_s`` / ``baseline_s`` medians (with ``*_min_s``, ``*_max_s``, ``*_runs`` and
    ``*_samples``, the runs in order, when they are :class:`Timing`), ``ratio = baseline_s / ours_s``, target and whether met."""
    ratio = baseline_s / ours_s if (ours_s and baseline_s is not None) else None
    rec = {"case": case, "baseline": baseline,
           "ours_s": None if ours_s is None else float(ours_s),
           "baseline_s": None if baseline_s is None else float(baseline_s),
           "ratio": ratio, "target": target, "met": met}
    rec.update(_spread_fields("ours", ours_s))
    rec.update(_spread_fields("baseline", baseline_s))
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


def fit_exponent(x, y) -> float:
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])
