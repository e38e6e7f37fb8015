"""``posecore batch`` on Dask (issue 17): a 2-worker LocalCluster gives the serial run's bytes,
a failing job does not stop the others, re-runs skip finished jobs, a killed worker's jobs
are re-run elsewhere, and an existing scheduler (``dask scheduler`` / ``dask worker``) works."""
from __future__ import annotations

import copy
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from posecore.batch import Job, jobs_from, run_batch
from posecore.animated_files import AnimateOptions
from posecore.errors import PosecoreError
from test_bad_input import GOOD, bar_pixels, rotated, run_cli, write_png

SCALE = 3


def scaled(points):
    return [[x * SCALE, y * SCALE] for x, y in points]


def make_inputs(d: Path, count: int) -> list[dict]:
    """``count`` bar pictures, each with its own spec; two of them animated (WebP, a PNG sequence)."""
    (d / "in").mkdir()
    rows = []
    for i in range(count):
        write_png(d / "in" / f"b{i}.png", bar_pixels(120 * SCALE, 80 * SCALE))
        spec = copy.deepcopy(GOOD)
        part = spec["parts"][0]
        part["selection"][0]["polygon"] = scaled(part["selection"][0]["polygon"])
        part["bones"] = scaled(part["bones"])
        part["pose"] = scaled(rotated(4 * i - 20))
        row = {"input": f"in/b{i}.png", "spec": f"in/b{i}.pose.json", "output": f"b{i}.png"}
        if i in (0, 1):
            part["keys"] = [{"t": 0, "pose": part["bones"], "ease": "ease-in-out"},
                            {"t": 0.5, "pose": part["pose"]}]
            row.update(output=["anim.webp", "seq_%02d.png"][i], animate={"fps": 12})
        (d / "in" / f"b{i}.pose.json").write_text(json.dumps(spec))
        rows.append(row)
    return rows


def manifest(d: Path, rows: list[dict], outdir: str) -> Path:
    (d / outdir).mkdir(exist_ok=True)
    path = d / f"{outdir}.json"
    path.write_text(json.dumps([{**r, "output": f"{outdir}/{r['output']}"} for r in rows]))
    return path


def files(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    d = tmp_path_factory.mktemp("batch")
    rows = make_inputs(d, 8)
    summary = run_batch(jobs_from(str(manifest(d, rows, "serial"))), workers=0)
    assert summary.count("done") == 8, [r.message for r in summary.results]
    return d, rows, files(d / "serial")


def test_jobs_from_folder_glob_and_manifest(serial, tmp_path):
    d, rows, _ = serial
    (tmp_path / "out").mkdir()
    folder = jobs_from(str(d / "in"), outdir=str(tmp_path / "out"))
    assert [j.input.name for j in folder] == [f"b{i}.png" for i in range(8)]
    assert all(j.spec == j.input.with_name(j.input.stem + ".pose.json") for j in folder)
    assert [j.output.name for j in jobs_from(str(d / "in" / "b[23].png"), spec="x.json",
                                              outdir=str(tmp_path / "out"), ext="tif")] == ["b2.tif", "b3.tif"]
    animated = jobs_from(str(d / "in"), outdir=str(tmp_path / "out"), animate=AnimateOptions(fps=5))
    assert animated[0].output.name == "b0.webp" and animated[0].animate.fps == 5
    m = jobs_from(str(manifest(tmp_path, rows, "m")))
    assert m[0].animate == AnimateOptions(fps=12) and m[2].animate is None
    assert m[0].input == tmp_path / "in/b0.png"       # relative to the manifest's folder
    with pytest.raises(PosecoreError, match="would both write"):
        jobs_from(str(manifest(tmp_path, [rows[2], rows[2]], "dup")))


def test_two_worker_cluster_equals_the_serial_run_byte_for_byte(serial):
    d, rows, expected = serial
    assert len(expected) == 7 + 6                       # 6 stills + webp + 6 frames
    summary = run_batch(jobs_from(str(manifest(d, rows, "dask"))), workers=2)
    assert summary.count("done") == 8 and summary.count("failed") == 0
    assert files(d / "dask") == expected
    # and the serial run is what `posecore pose` / `posecore animate` write
    proc = run_cli(["pose", "in/b3.png", "-s", "in/b3.pose.json", "-o", "cli.png"], d)
    proc2 = run_cli(["animate", "in/b0.png", "-s", "in/b0.pose.json", "-o", "cli.webp", "--fps", "12"], d)
    assert proc.returncode == proc2.returncode == 0, proc.stderr + proc2.stderr
    assert (d / "cli.png").read_bytes() == expected["b3.png"]
    assert (d / "cli.webp").read_bytes() == expected["anim.webp"]


def test_a_failing_job_reports_one_line_and_the_others_finish_then_reruns_skip(serial, tmp_path):
    d, rows, expected = serial
    bad = dict(rows[4], spec="in/bad.pose.json", output="bad.png")
    (d / "in" / "bad.pose.json").write_text(json.dumps({**GOOD, "version": 7}))
    m = manifest(d, rows[2:5] + [bad], "partial")
    proc = run_cli(["batch", str(m.name), "--workers", "2"], d)
    assert proc.returncode == 2
    assert proc.stderr == ("posecore: error: in/b4.png -> partial/bad.png: spec version: unsupported version 7 "
                           "(this posecore reads version 1)\n")
    assert proc.stdout.startswith("batch: 3 done, 0 skipped, 1 failed in ")
    assert files(d / "partial") == {k: expected[k] for k in ("b2.png", "b3.png", "b4.png")}
    again = run_cli(["batch", str(m.name), "--workers", "0"], d)
    assert again.stdout.startswith("batch: 0 done, 3 skipped, 1 failed")
    os.utime(d / "in" / "b3.pose.json")                 # a changed spec: that job is redone
    assert run_cli(["batch", str(m.name), "--workers", "0"], d).stdout.startswith("batch: 1 done, 2 skipped, 1 failed")
    forced = run_cli(["batch", str(m.name), "--workers", "0", "--force"], d)
    assert forced.stdout.startswith("batch: 3 done, 0 skipped, 1 failed")


#: whether Dask's statistical profiler is switched on in a worker (a lambda: sent by value)
_profiling = lambda: bool(__import__("dask").config.get("distributed.worker.profile.enabled"))  # noqa: E731


def test_the_local_clusters_workers_run_without_malloc_trim_or_profiler():
    from distributed import Client

    from posecore.batch import local_cluster
    with local_cluster(2) as cluster, Client(cluster) as client:
        trim = client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_", "unset"))
        profiled = client.run(_profiling)
        # a profiling worker files its stack samples once a second (3 cycles in 3 s, busy or not)
        client.gather(client.map(time.sleep, [1.5, 1.5], pure=False))
        time.sleep(1.5)
        samples = client.run(lambda dask_worker: len(dask_worker.profile_history))
    assert set(trim.values()) == {"unset"} and len(trim) == 2
    assert set(profiled.values()) == {False}
    assert set(samples.values()) == {0}


def test_a_killed_workers_jobs_are_rerun_elsewhere_with_nothing_lost(serial):
    from distributed import Client

    from posecore.batch import local_cluster
    d, rows, expected = serial
    jobs = jobs_from(str(manifest(d, rows, "killed")))
    killed = {}
    with local_cluster(2) as cluster, Client(cluster) as client:
        def on_result(result):
            if killed:
                return
            busy = {w: keys for w, keys in client.processing().items() if keys}
            if not busy:
                return                      # try again at the next result
            victim = next(iter(busy))
            pid = client.run(os.getpid, workers=[victim])[victim]
            killed.update(address=victim, tasks=len(busy[victim]))
            os.kill(pid, signal.SIGKILL)
        summary = run_batch(jobs, client=client, on_result=on_result)
        deadline = time.time() + 30
        while killed["address"] in client.scheduler_info()["workers"] and time.time() < deadline:
            time.sleep(0.2)
        assert killed and killed["address"] not in client.scheduler_info()["workers"]   # it really died
    assert killed["tasks"] >= 1
    assert summary.count("done") == 8, [r.message for r in summary.results]
    assert files(d / "killed") == expected
    assert not [p for p in (d / "killed").iterdir() if p.name.startswith(".")]   # no partial files


def test_an_existing_scheduler_with_dask_worker_processes(serial, tmp_path):
    d, rows, expected = serial
    bin_dir = Path(sys.executable).parent
    sched_file = tmp_path / "scheduler.json"
    env = {k: v for k, v in os.environ.items() if not k.startswith("POSECORE_")}
    procs = [subprocess.Popen([str(bin_dir / "dask"), "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", str(sched_file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)]
    try:
        deadline = time.time() + 60
        while not sched_file.exists() and time.time() < deadline:
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        (tmp_path / "dask").mkdir()                    # the README's worker configuration
        (tmp_path / "dask" / "posecore.yaml").write_text(
            "distributed: {nanny: {pre-spawn-environ: {MALLOC_TRIM_THRESHOLD_: null}}, "
            "worker: {profile: {enabled: false}}}\n")
        worker_env = dict(env, DASK_CONFIG=str(tmp_path / "dask"))
        procs.append(subprocess.Popen([str(bin_dir / "dask"), "worker", address, "--nworkers", "2",
                                       "--nthreads", "1", "--no-dashboard"],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=worker_env))
        m = manifest(d, rows, "remote")
        proc = run_cli(["batch", m.name, "--scheduler", address], d)
        from distributed import Client
        with Client(address, timeout=30) as client:
            seen = client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_", "unset"))
            profiled = client.run(_profiling)
        assert len(seen) == 2 and set(seen.values()) == {"unset"}
        assert set(profiled.values()) == {False}      # the README's yaml reaches the workers
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith("batch: 8 done, 0 skipped, 0 failed")
        assert files(d / "remote") == expected
        bad = run_cli(["batch", m.name, "--scheduler", "tcp://127.0.0.1:9", "--force"], d)
        assert bad.returncode == 2 and bad.stderr == ("posecore: error: cannot reach the Dask scheduler at "
                                                      "tcp://127.0.0.1:9 (is `dask scheduler` running there?)\n")
    finally:
        for p in reversed(procs):
            p.terminate()
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()


def test_temporary_files_of_killed_writers_are_swept_when_the_job_is_done(serial):
    d, rows, expected = serial
    m = manifest(d, rows[:3], "swept")
    stale = [d / "swept" / ".b2.png.k1ll3d.png", d / "swept" / ".seq_03.png.x7y8z9.png",
             d / "swept" / ".anim.webp.abcdef.webp"]
    for p in stale:
        p.write_bytes(b"partial")
    (d / "swept" / ".keep.png").write_bytes(b"not ours")
    assert run_batch(jobs_from(str(m)), workers=0).count("done") == 3
    assert not any(p.exists() for p in stale) and (d / "swept" / ".keep.png").exists()
