"""posecore's benchmarks: posecore's stages against the paper's method and peer libraries.

Not part of the runtime package: installed from a source checkout (``./dev`` installs it
editable) as the ``posecore-bench`` distribution.  ``posecore bench`` runs it.

Every timing is the median of several runs, with their min and max (``ours_min_s``,
``ours_max_s``, ``ours_runs``, same for ``baseline``); ours and the baseline run interleaved
(ours, baseline, ours, baseline, ...) in one process on the same inputs, so machine
noise hits both alike.  The first record (``kind: "meta"``) holds the command, machine,
date, load and how long each section took (``sections``, ``total_s``).  ``python -m
posecore_bench.tables FILE`` turns the records into every benchmark figure of README.md,
benchmarks/RESULTS.md, benchmarks/README.md, benchmarks/fill/README.md and
benchmarks/pose/README.md.  ``--quick`` shrinks the inputs (seconds, for the tests).
``--json FILE`` writes the records::

    {"case": "weights-512-20", "baseline": "paper-grid", "ours_s": ..., "baseline_s": ...,
     "ratio": baseline_s / ours_s, "target": "...", "met": true, ...}

Each topic is one module with a ``SECTIONS`` tuple of ``(name, function(quick))``;
:data:`MODULES` lists them in the order they run.  Records with a ``kind`` (e.g. the
pose-accuracy records, ``kind: "pose"``) carry their own fields and print as their own table.
"""
from __future__ import annotations

import importlib
import json
import os
import sys
import time

from .common import machine, single_thread_blas

#: the benchmark modules, in the order they run
MODULES = ("weights", "render", "fill", "scale", "canvas", "pose", "animate")


def sections() -> list[tuple[str, object]]:
    """Every (name, function) of every benchmark module, in order."""
    out = []
    for name in MODULES:
        out.extend(importlib.import_module(f"{__name__}.{name}").SECTIONS)
    return out


def run_bench(quick: bool, json_path: str | None, only: tuple[str, ...] | None = None) -> int:
    """Run the benchmarks, print markdown tables, optionally write the records as JSON."""
    import scipy.sparse.linalg  # noqa: F401 - load scipy's OpenBLAS too before limiting it
    blas = single_thread_blas()
    print(f"posecore bench{' --quick' if quick else ''}: {machine()}; "
          f"OpenBLAS threads: {'1' if blas else 'default'}", flush=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    command = "posecore bench" + (" --quick" if quick else "") + (" --only " + " ".join(only) if only else "")
    records: list[dict] = [{"kind": "meta", "case": "meta", "baseline": "", "ours_s": None, "baseline_s": None,
                            "ratio": None, "command": command, "quick": quick, "only": list(only or ()),
                            "machine": machine() + f"; OpenBLAS threads: {'1' if blas else 'default'}",
                            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                            "load": None if load is None else round(load, 1)}]
    timed = records[0]["sections"] = []
    start = time.perf_counter()
    for name, fn in sections():
        if only and name not in only:
            continue
        t = time.perf_counter()
        recs = fn(quick)
        records.extend(recs)
        timed.append({"name": name, "records": len(recs), "seconds": round(time.perf_counter() - t, 1)})
        print(f"  {name}: {len(recs)} records in {timed[-1]['seconds']:.1f} s", file=sys.stderr, flush=True)
    records[0]["total_s"] = round(time.perf_counter() - start, 1)
    from .tables import kind_table, speed_table
    print(speed_table([r for r in records if not r.get("kind")]))
    for kind in sorted({r["kind"] for r in records if r.get("kind")} - {"meta"}):
        print()
        print(kind_table([r for r in records if r.get("kind") == kind]))
    if json_path:
        with open(json_path, "w") as fh:
            json.dump(records, fh, indent=1, default=float)
    return 0
