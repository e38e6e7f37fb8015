"""Animate and batch (issue 17): rig reuse against separate ``posecore pose`` calls, and a
2-worker Dask LocalCluster against the serial run.

* ``animate-1mp-48``: the demo figure scaled to 1 MP, its right arm waving for 2 s at 24 fps
  (48 frames): one ``posecore animate ... -o frame_%04d.png`` against 48 ``posecore pose``
  calls writing the same 48 PNGs (each call builds the rig and fills again); the
  ``-webp`` row writes one animated WebP instead.  Both sides are whole commands
  (process start included), as a user would run them.
* ``batch-N``: N still jobs (the figure at 0.5 MP, both arms posed, seeded random poses)
  through ``run_batch`` on a warm 2-worker LocalCluster against the same jobs one after
  another in this process; ``-cold`` includes starting the cluster.  This needs a quiet
  machine: the load average is recorded with the figures.
"""
from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from .common import interleaved, record


def _scaled_sample(folder: Path, pixels: int, parts=(1,)) -> tuple[Path, dict]:
    """The demo figure resized to about ``pixels`` pixels, and its waving spec scaled to it."""
    from skimage.transform import resize

    import posecore
    from posecore.demo import sample_paths
    from posecore.document import Document
    image, _ = sample_paths()
    doc = posecore.read_document(image)
    s = math.sqrt(pixels / (doc.width * doc.height))
    w, h = round(doc.width * s), round(doc.height * s)
    big = resize(doc.composite(), (h, w, 4), order=1, preserve_range=True).astype(np.float32)
    path = folder / "figure.png"
    posecore.write_document(path, Document.single(np.clip(big, 0, 1), doc.pixel_format))
    spec = json.loads((image.parent / "kid_01.wave.json").read_text())
    spec["parts"] = [spec["parts"][i] for i in parts]

    def scale(v):
        if isinstance(v, list) and len(v) == 2 and all(isinstance(c, (int, float)) for c in v):
            return [round(v[0] * w / doc.width, 2), round(v[1] * h / doc.height, 2)]
        if isinstance(v, list):
            return [scale(x) for x in v]
        if isinstance(v, dict):
            return {k: (x if k == "t" else scale(x)) for k, x in v.items()}
        return v
    return path, scale(spec)


def _cli(*args) -> None:
    proc = subprocess.run([sys.executable, "-m", "posecore", *map(str, args)], capture_output=True, text=True)
    if proc.returncode:
        raise RuntimeError(proc.stderr)


def bench_animate(quick: bool) -> list[dict]:
    from posecore import load_spec
    from posecore.animate import frame_times, spec_at
    pixels, fps, seconds = (256 * 256, 8, 0.5) if quick else (1_000_000, 24, 2.0)
    out = []
    with tempfile.TemporaryDirectory() as t:
        d = Path(t)
        image, spec = _scaled_sample(d, pixels)
        if quick:
            for p in spec["parts"]:
                p["keys"] = [dict(k, t=k["t"] * seconds / 2.0) for k in p["keys"]]
        (d / "wave.json").write_text(json.dumps(spec))
        loaded = load_spec(d / "wave.json")
        times = frame_times(seconds, fps)
        for i, t_ in enumerate(times):
            (d / f"still_{i:04d}.json").write_text(json.dumps(spec_at(loaded, t_).to_json(), default=list))

        def calls():
            for i in range(len(times)):
                _cli("pose", image, "-s", d / f"still_{i:04d}.json", "-o", d / f"call_{i:04d}.png")

        for name, target in (("", d / "frame_%04d.png"), ("-webp", d / "wave.webp")):
            ours = lambda target=target: _cli("animate", image, "-s", d / "wave.json", "-o", target,  # noqa: E731
                                             "--fps", fps)
            t_o, t_b = interleaved(ours, calls if not name else None, runs=2 if quick else 3,
                                   baseline_runs=1, warmup=True)
            if name:
                t_b = out[0]["baseline_s"]
            ratio = t_b / t_o
            out.append(record(f"animate-1mp-{len(times)}{name}", "pose-calls", t_o, t_b,
                              "ratio >= 10", bool(ratio >= 10), frames=len(times), output_pixels=pixels,
                              note=("quick: a 256² figure, 4 frames; " if quick else "")
                              + f"one `posecore animate -o {target.name}` vs {len(times)} `posecore pose` calls "
                              "(same PNGs); fill union; whole commands"))
    return out


def bench_batch(quick: bool) -> list[dict]:
    from distributed import Client

    from posecore.batch import jobs_from, local_cluster, run_batch
    count, pixels = (4, 128 * 128) if quick else (20, 500_000)
    rng = np.random.default_rng(17)
    with tempfile.TemporaryDirectory() as t:
        d = Path(t)
        image, spec = _scaled_sample(d, pixels, parts=(0, 1))
        for p in spec["parts"]:
            p["pose"] = p["keys"][1]["pose"]
            del p["keys"]
        rows = []
        for i in range(count):
            s = copy.deepcopy(spec)
            for p in s["parts"]:  # each job its own pose: the tip a few pixels off
                p["pose"][-1] = [c + float(rng.uniform(-3, 3)) for c in p["pose"][-1]]
            (d / f"spec_{i}.json").write_text(json.dumps(s))
            rows.append({"input": image.name, "spec": f"spec_{i}.json", "output": f"out/job_{i}.png"})
        (d / "out").mkdir()
        (d / "jobs.json").write_text(json.dumps(rows))
        jobs = jobs_from(str(d / "jobs.json"), force=True)
        load = os.getloadavg()[0]
        with local_cluster(2) as cluster, Client(cluster) as client:
            t_o, t_s = interleaved(lambda: run_batch(jobs, client=client, force=True),
                                   lambda: run_batch(jobs, workers=0, force=True), runs=2 if quick else 3)
            # CPU seconds per job, here and in both workers at once: what a quiet machine would give
            cpu_here = _cpu_per_job(jobs)
            cpu_workers = list(client.run(_cpu_per_job, jobs).values())
        cpu_estimate = cpu_here / (max(cpu_workers) / 2)
        t_cold, _ = interleaved(lambda: run_batch(jobs, workers=2, force=True), None, runs=1, warmup=False)
        note = (f"{count} still jobs of {pixels / 1e6:.2g} MP, 2 parts each; load average {load:.2f} "
                f"at the start (2 cores)")
        return [record(f"batch-{count}", "serial", t_o, t_s, "ratio >= 1.7", bool(t_s / t_o >= 1.7),
                       jobs=count, load=load, cpu_per_job_serial=cpu_here, cpu_per_job_workers=max(cpu_workers),
                       cpu_estimate=cpu_estimate,
                       note=f"warm 2-worker LocalCluster; CPU-time estimate for a quiet machine "
                            f"{cpu_estimate:.2f}x (serial CPU s/job over half the busier worker's, both "
                            f"workers posing at once); " + note),
                record(f"batch-{count}-cold", "serial", t_cold, t_s, "", None, jobs=count, load=load,
                       note="LocalCluster started and stopped within the run; " + note)]


def _cpu_per_job(jobs, runs: int = 4) -> float:
    """CPU seconds (this process) per still job, after one warm-up."""
    import time

    from posecore.batch import pose_job
    pose_job(jobs[0])
    t = time.process_time()
    for i in range(runs):
        pose_job(jobs[i % len(jobs)])
    return (time.process_time() - t) / runs


#: (section name, function(quick) -> records), run in this order by `posecore bench`
SECTIONS = (("animate", bench_animate), ("batch", bench_batch))
