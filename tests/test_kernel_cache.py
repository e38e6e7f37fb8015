"""Compiled kernels come from numba's on-disk cache in a second process, not from a new compile.

A kernel numba cannot find in its cache is compiled again by every process that calls it
(the fold check took 0.5 s a process that way) and adds an entry to the cache index each time.
"""
import importlib
import os
import pkgutil
import subprocess
import sys

import posecore

FOLD_CHECK = """
import numpy as np
from posecore import geometry
tri = np.array([[0, 1, 2]])
assert geometry.turns_over(np.array([[0, 0], [1, 0], [0, 1.0]]), np.array([[0, 0], [0, 1], [1, 0.0]]), tri)
stats = geometry._turns_over.stats
print(sum(stats.cache_hits.values()), sum(stats.cache_misses.values()))
"""


def test_the_fold_check_is_loaded_from_the_cache_by_a_second_process(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    runs = [subprocess.run([sys.executable, "-c", FOLD_CHECK], env=env, capture_output=True, text=True,
                           check=True).stdout.split() for _ in range(2)]
    assert runs[0] == ["0", "1"]          # compiled and written on the first run
    assert runs[1] == ["1", "0"]          # the second run loads it
    assert len([p for p in tmp_path.rglob("*.nbc")]) == 1


def _cached_kernels():
    from numba.core.registry import CPUDispatcher
    for info in pkgutil.walk_packages(posecore.__path__, "posecore."):
        if info.name.startswith(("posecore.service.__main__", "posecore.__main__")):
            continue
        try:
            module = importlib.import_module(info.name)
        except ImportError:       # an optional dependency this environment lacks
            continue
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value._cache.__class__.__name__ == "FunctionCache":
                yield f"{info.name}.{name}", value


def test_no_cached_kernel_is_a_closure():
    """numba keys a closure's cache entry on the objects it closes over: a closure built at import
    time never matches the entry an earlier process wrote."""
    kernels = dict(_cached_kernels())
    assert "posecore.geometry._turns_over" in kernels
    closures = [name for name, k in kernels.items() if k.py_func.__closure__]
    assert closures == []
