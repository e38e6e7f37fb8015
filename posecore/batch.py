"""Batch posing on Dask: many (input, spec, output) jobs, and the frames of animations.

    jobs_from()   a folder, a glob or a manifest -> jobs
    run_batch()   jobs -> a Dask cluster (a LocalCluster by default, or a running
                  scheduler) -> outputs, one result per job

A still job is one task (read, pose, write).  An animation is a small graph: one task
prepares it (rigs built once per part, the vacated area filled once), tasks render
chunks of its frames from that one prepared animation (Dask moves it to the workers
that need it: rigs are shared by the frames, never rebuilt), and one task writes the
file.  Every task runs the very functions a serial run does, so the bytes are the same.

A job that fails reports its one-line error and the others go on; a worker that dies
has its tasks re-run on another worker by the scheduler.  Outputs are written
atomically, so a job whose output files exist and are newer than its input and spec
is finished: a re-run skips it (``force`` redoes it).
"""
from __future__ import annotations

import contextlib
import glob as globbing
import json
import logging
import math
import os
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Iterable, Sequence

from .animated_files import AnimateOptions
from .errors import PosecoreError, PosecoreWarning

JOB_KEYS = {"input", "spec", "output", "animate"}
ANIMATE_KEYS = {"fps", "fill", "size", "quality", "once"}


@dataclass(frozen=True)
class Job:
    """One input posed (or animated) by one spec into one output."""

    input: Path
    spec: Path
    output: Path
    animate: AnimateOptions | None = None
    force: bool = False          # the output may be the input
    name: str = ""               # how messages name the job (the paths as the user gave them)

    def label(self) -> str:
        return self.name or f"{self.input} -> {self.output}"


@dataclass(frozen=True)
class Result:
    job: Job
    status: str                  # "done", "skipped" or "failed"
    message: str = ""
    warnings: tuple = ()


@dataclass
class Summary:
    results: list = field(default_factory=list)
    seconds: float = 0.0

    def count(self, status: str) -> int:
        return sum(r.status == status for r in self.results)

    def line(self) -> str:
        return (f"batch: {self.count('done')} done, {self.count('skipped')} skipped, "
                f"{self.count('failed')} failed in {self.seconds:.1f} s")


# --------------------------------------------------------------------------- jobs

def jobs_from(source: str, spec: str | None = None, outdir: str | None = None, ext: str | None = None,
              animate: AnimateOptions | None = None, force: bool = False) -> list[Job]:
    """Jobs from a folder of images, a glob, or a manifest (``.json``).

    Folder and glob: every image (hidden files aside) is posed by ``spec`` (default: the
    ``NAME.pose.json`` beside it) into ``outdir/NAME.EXT`` (``ext`` default: the input's,
    ``webp`` for animations).  A manifest is a JSON list (or ``{"jobs": [...]}``) of
    ``{"input", "spec", "output", "animate"?}`` with paths relative to its folder;
    ``animate`` is ``true`` or an object of ``fps``, ``fill``, ``size``, ``quality``, ``once``
    over the command line's defaults.
    """
    path = Path(source)
    if path.suffix.lower() == ".json" and path.is_file():
        if spec is not None or outdir is not None or ext is not None:
            raise PosecoreError("batch: a manifest names every job's spec and output; "
                                "-s, -o and --ext are for folders and globs")
        jobs = manifest_jobs(path, animate or AnimateOptions(), force)
    else:
        if path.is_dir():
            files = sorted(p for p in path.iterdir() if p.is_file() and _is_image(p))
            if not files:
                raise PosecoreError(f"batch: no images in the folder {source}")
        elif any(c in source for c in "*?["):
            files = sorted(Path(p) for p in globbing.glob(source) if Path(p).is_file() and _is_image(Path(p)))
            if not files:
                raise PosecoreError(f"batch: no images match {source!r}")
        else:
            raise PosecoreError(f"batch: {source} is not a folder, a glob or a manifest (.json) file")
        if outdir is None:
            raise PosecoreError("batch: give -o OUTDIR, the folder for the outputs of a folder or a glob")
        out = Path(outdir)
        if not out.is_dir():
            raise PosecoreError(f"output folder does not exist: {out}")
        suffix = "." + (ext or ("webp" if animate else "")).lstrip(".") if (ext or animate) else None
        jobs = [Job(f, Path(spec) if spec else f.with_name(f.stem + ".pose.json"),
                    out / (f.stem + (suffix or f.suffix)), animate, force) for f in files]
    seen: dict[Path, Job] = {}
    for job in jobs:
        key = Path(os.path.abspath(job.output))
        if key in seen:
            raise PosecoreError(f"batch: {seen[key].input} and {job.input} would both write {job.output}")
        seen[key] = job
    # workers elsewhere (--scheduler) have another working folder: give them absolute paths
    return [replace(j, input=_absolute(j.input), spec=_absolute(j.spec), output=_absolute(j.output),
                    name=j.label()) for j in jobs]


def _absolute(path: Path) -> Path:
    return Path(os.path.abspath(path))


def _is_image(path: Path) -> bool:
    from .formats import format_for
    if path.name.startswith(".") or path.suffix.lower() == ".json":
        return False
    try:
        format_for(path, "read")
    except PosecoreError:
        return False
    return True


def manifest_jobs(path: Path, defaults: AnimateOptions, force: bool) -> list[Job]:
    from .spec import _kind, number, parse_json
    try:
        data = parse_json(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise PosecoreError(f"cannot read manifest {path}: {exc}") from None
    except PosecoreError as exc:
        raise PosecoreError(str(exc).replace("spec", f"manifest {path}", 1)) from None
    where = f"manifest {path.name}"
    if isinstance(data, dict) and set(data) == {"jobs"}:
        data, where = data["jobs"], f"{where} jobs"
    if not isinstance(data, list):
        raise PosecoreError(f"{where}: expected a list of jobs (or {{\"jobs\": [...]}}), got {_kind(data)}")
    if not data:
        raise PosecoreError(f"{where}: the list is empty (give at least one job)")
    base = path.parent
    jobs = []
    for i, row in enumerate(data):
        here = f"{where}[{i}]"
        if not isinstance(row, dict):
            raise PosecoreError(f"{here}: expected an object {{\"input\", \"spec\", \"output\"}}, got {_kind(row)}")
        unknown = sorted(set(row) - JOB_KEYS)
        if unknown:
            raise PosecoreError(f"{here}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(JOB_KEYS))})")
        paths = {}
        for key in ("input", "spec", "output"):
            if key not in row:
                raise PosecoreError(f"{here}: missing key {key!r}")
            if not isinstance(row[key], str) or not row[key]:
                raise PosecoreError(f"{here}.{key}: expected a path (a string), got {_kind(row[key])}")
            paths[key] = base / row[key]
        options = row.get("animate", False)
        if options is False:
            animate = None
        elif options is True:
            animate = defaults
        elif isinstance(options, dict):
            bad = sorted(set(options) - ANIMATE_KEYS)
            if bad:
                raise PosecoreError(f"{here}.animate: unknown key {bad[0]!r} (allowed: {', '.join(sorted(ANIMATE_KEYS))})")
            fields = dict(fps=defaults.fps, fill=defaults.fill, size=defaults.size,
                          quality=defaults.quality, loop=defaults.loop)
            if "fps" in options:
                fields["fps"] = number(options["fps"], f"{here}.animate.fps")
            for key in ("fill", "size"):
                if key in options:
                    if not isinstance(options[key], str):
                        raise PosecoreError(f"{here}.animate.{key}: expected a string, got {_kind(options[key])}")
                    fields[key] = options[key]
            if "quality" in options:
                fields["quality"] = int(number(options["quality"], f"{here}.animate.quality"))
            if "once" in options:
                if not isinstance(options["once"], bool):
                    raise PosecoreError(f"{here}.animate.once: expected true or false, got {_kind(options['once'])}")
                fields["loop"] = not options["once"]
            animate = AnimateOptions(**fields)
        else:
            raise PosecoreError(f"{here}.animate: expected true, false or an object, got {_kind(options)}")
        jobs.append(Job(paths["input"], paths["spec"], paths["output"], animate, force))
    return jobs


# --------------------------------------------------------------------------- what a job does

def check_output(job: Job):
    """The job's output, checked before any work (an animation's :class:`Output`, or its format)."""
    from .cli import same_file
    from .formats import format_for
    if same_file(job.input, job.output) and not job.force:
        raise PosecoreError(f"output {job.output} is the input file; refusing to overwrite it (use --force)")
    if job.animate is not None:
        return job.animate.output(job.output)
    fmt = format_for(job.output, "write")
    folder = job.output.parent if str(job.output.parent) else Path(".")
    if not folder.is_dir():
        raise PosecoreError(f"output folder does not exist: {job.output.parent}")
    if job.output.is_dir():
        raise PosecoreError(f"output {job.output} is a folder, not a file")
    return fmt


def _spec(job: Job):
    from .spec import load_spec
    if not job.spec.exists() and job.spec == job.input.with_name(job.input.stem + ".pose.json"):
        raise PosecoreError(f"no spec: give -s SPEC, or put {job.spec.name} beside {job.input.name}")
    return load_spec(job.spec)


def pose_job(job: Job, progress=None) -> list[str]:
    """A still: read, pose, write (as ``posecore pose``).  Returns the warnings."""
    from . import apply_spec, read_document, write_document
    with _recorded() as caught:
        fmt = check_output(job)
        spec = _spec(job)
        result = apply_spec(read_document(job.input), spec, progress=progress)
        write_document(job.output, result.document if getattr(fmt, "layered", False) else result.flat_document())
    return caught


def frame_count(job: Job) -> int:
    from .animate import duration_of, frame_times
    return len(frame_times(duration_of(_spec(job)), job.animate.fps, job.animate.loop))


def prepare_job(job: Job, progress=None):
    """An animation's shared part: read, rigs, the filled background (:func:`posecore.animate.prepare`)."""
    from . import read_document
    from .animate import prepare
    check_output(job)
    spec = _spec(job)
    o = job.animate
    return prepare(read_document(job.input), spec, o.fps, loop=o.loop, fill=o.fill, progress=progress)


def frames_job(job: Job, anim, indices: Sequence[int], progress=None) -> list:
    """Render some frames of a prepared animation: [(index, payload, folded), ...]."""
    from .animated_files import frame_payload
    output = check_output(job)
    out = []
    for frame in anim.frames(indices):
        out.append((frame.index, frame_payload(output, frame.index, frame.composite, anim.document.pixel_format),
                    frame.folded))
        if progress:
            progress(0.5 + 0.45 * len(out) / len(indices), f"frame {len(out)} of {len(indices)}")
    return out


def finish_job(job: Job, anim, chunks: Sequence[list]) -> list[str]:
    """Write an animation from its rendered chunks; return the warnings."""
    from .animate import fold_messages
    from .animated_files import finish
    rows = sorted((row for chunk in chunks for row in chunk), key=lambda r: r[0])
    with _recorded() as caught:
        finish(check_output(job), [r[1] for r in rows], anim.fps, anim.document.pixel_format, anim.durations())
    return list(anim.messages) + fold_messages(anim.spec, [(r[0], r[2]) for r in rows]) + caught


def animate_job(job: Job, progress=None) -> list[str]:
    """An animation in this process (as ``posecore animate``).  Returns the warnings."""
    anim = prepare_job(job, progress)
    return finish_job(job, anim, [frames_job(job, anim, range(len(anim)), progress)])


def run_job(job: Job, progress=None) -> list[str]:
    return animate_job(job, progress) if job.animate else pose_job(job, progress)


@contextlib.contextmanager
def _recorded():
    """Collect posecore's warnings (as strings) instead of printing them."""
    caught: list[str] = []
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always", PosecoreWarning)
        yield caught
    caught.extend(str(w.message) for w in seen if issubclass(w.category, PosecoreWarning))


# --------------------------------------------------------------------------- running

def finished(job: Job) -> bool:
    """Whether the job's output files all exist and are newer than its input and spec."""
    try:
        count = frame_count(job) if job.animate else 1
        files = check_output(job).files(count) if job.animate else [job.output]
        stamps = [p.stat().st_mtime for p in files]
        sources = [job.input.stat().st_mtime, job.spec.stat().st_mtime]
    except (OSError, PosecoreError):
        return False
    return min(stamps) >= max(sources)


def run_batch(jobs: Sequence[Job], workers: int = 2, scheduler: str | None = None, client=None,
              force: bool = False, on_result: Callable[[Result], None] | None = None) -> Summary:
    """Run the jobs; ``workers=0`` (and no scheduler or client) runs them here, one by one.

    Parameters
    ----------
    jobs : from :func:`jobs_from`.
    workers : worker processes of the LocalCluster started for the run.
    scheduler : address of a running Dask scheduler (``tcp://host:8786``) to use instead.
    client : a connected ``distributed.Client`` to use instead.
    force : redo finished jobs.
    on_result : called with each :class:`Result` as it comes.
    """
    start = time.perf_counter()
    summary = Summary()

    here = os.getcwd() + os.sep

    def report(result: Result):
        result = replace(result, message=result.message.replace(here, ""))  # paths as the user gave them
        if result.status == "done":
            _sweep(result.job)
        summary.results.append(result)
        if on_result:
            on_result(result)

    todo = []
    for job in jobs:
        if not force and finished(job):
            report(Result(job, "skipped"))
        else:
            todo.append(job)
    if workers == 0 and scheduler is None and client is None:
        for job in todo:
            report(_outcome(job, lambda job=job: run_job(job)))
    elif todo:
        with _connected(workers, scheduler, client) as c:
            for result in _run_on(c, todo):
                report(result)
    summary.seconds = time.perf_counter() - start
    return summary


def _sweep(job: Job) -> None:
    """Remove temporary files a killed worker left beside the job's output (its task was
    re-run elsewhere and is done, so nothing of this run writes them any more)."""
    name, suffix = job.output.name, globbing.escape(job.output.suffix)
    head = "." + (name.split("%", 1)[0] if "%" in name else name + ".")  # frames: .frame_0007.png.XXXX.png
    for stale in job.output.parent.glob(globbing.escape(head) + "*" + suffix):
        with contextlib.suppress(OSError):
            stale.unlink()


def _outcome(job: Job, call) -> Result:
    try:
        return Result(job, "done", warnings=tuple(call()))
    except PosecoreError as exc:
        return Result(job, "failed", str(exc))
    except MemoryError:
        return Result(job, "failed", "out of memory (try a smaller image or part)")
    except Exception as exc:  # a bug, or a worker that died too often: one line still
        if type(exc).__name__ == "KilledWorker":
            return Result(job, "failed", "the workers running it died again and again (out of memory?)")
        return Result(job, "failed", f"internal error: {type(exc).__name__}: {exc}")


def _run_on(client, jobs: Sequence[Job]) -> Iterable[Result]:
    from distributed import as_completed
    nworkers = max(1, len(client.scheduler_info().get("workers", {})))
    finals = {}
    for job in jobs:
        if job.animate is None:
            finals[client.submit(pose_job, job, pure=False)] = job
            continue
        try:
            count = frame_count(job)
            check_output(job)
        except PosecoreError as exc:
            yield Result(job, "failed", str(exc))
            continue
        prep = client.submit(prepare_job, job, pure=False)
        step = max(1, math.ceil(count / (2 * nworkers)))
        chunks = [client.submit(frames_job, job, prep, range(i, min(i + step, count)), pure=False)
                  for i in range(0, count, step)]
        finals[client.submit(finish_job, job, prep, chunks, pure=False)] = job
    for future in as_completed(list(finals)):
        yield _outcome(finals[future], future.result)
        future.release()


@contextlib.contextmanager
def _connected(workers: int, scheduler: str | None, client=None):
    if client is not None:
        yield client
        return
    from distributed import Client
    if scheduler is not None:
        try:
            c = Client(scheduler, timeout=5)
        except (OSError, TimeoutError, ValueError):
            raise PosecoreError(f"cannot reach the Dask scheduler at {scheduler} "
                                f"(is `dask scheduler` running there?)") from None
        with c:
            yield c
        return
    if workers < 1:
        raise PosecoreError(f"--workers must be at least 1 (0: no cluster, run here), got {workers}")
    with local_cluster(workers) as cluster, Client(cluster) as c:
        yield c


#: Dask settings for the worker processes of :func:`local_cluster`:
#:
#: * the nanny's environment: Dask's default MALLOC_TRIM_THRESHOLD_ turns off glibc's
#:   adaptive mmap threshold, so every large numpy temporary is a fresh mmap with its page
#:   faults (posecore's jobs ran ~40 % slower); keep one thread per process;
#: * no statistical profiler: each worker samples its stacks every 10 ms for a dashboard the
#:   cluster does not serve, which cost 15-20 % of a worker's CPU per job (and the
#:   scheduler's time to take in the samples).
WORKER_CONFIG = {"distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
                 "distributed.worker.profile.enabled": False}


@contextlib.contextmanager
def local_cluster(workers: int):
    """A LocalCluster of ``workers`` single-threaded processes, quiet, set up for posecore."""
    import dask
    from distributed import LocalCluster
    with dask.config.set(WORKER_CONFIG), LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
            silence_logs=logging.CRITICAL) as cluster:
        yield cluster
