"""Jobs: the worker's calls run on one background thread, results come back to Qt's thread.

Krita never waits for posecore: :meth:`Jobs.submit` queues a call (a rig, a preview, an Apply)
and the docker's timer collects finished ones with :meth:`Jobs.poll`, on Krita's main thread.
Previews coalesce - only the newest waiting one runs.  When the worker asks for pixels of the
layer, :meth:`Jobs.on_main` reads them on the main thread (Krita's API is not thread-safe),
which a queued Qt signal brings about while this thread waits.
"""
from __future__ import annotations

import queue
import threading

from .qt import QObject, pyqtSignal


class Job:
    def __init__(self, kind, fn, done):
        self.kind, self.fn, self.done = kind, fn, done
        self.result = self.error = None
        self.finished = threading.Event()


class _Hop(QObject):
    call = pyqtSignal(object)

    def __init__(self):
        super().__init__()
        self.call.connect(lambda box: box())


class Jobs:
    def __init__(self):
        self._queue: queue.Queue = queue.Queue()
        self._done: list[Job] = []
        self._lock = threading.Lock()
        self._preview = None  # the newest preview job not yet started
        self._running = None
        self._hop = _Hop()
        self.on_done = None  # called on Qt's thread as soon as a job finished (the docker's tick)
        self._main = threading.current_thread()
        self._thread = threading.Thread(target=self._loop, name="posecore-jobs", daemon=True)
        self._thread.start()

    def submit(self, kind: str, fn, done=None) -> Job:
        """Run ``fn()`` on the jobs thread; ``done(job)`` is called by :meth:`poll` afterwards."""
        job = Job(kind, fn, done)
        with self._lock:
            if kind == "preview":
                if self._preview is not None:
                    self._preview = job  # the waiting one is replaced, never run
                    return job
                self._preview = job
        self._queue.put(job)
        return job

    def _loop(self):
        while True:
            job = self._queue.get()
            if job is None:
                return
            with self._lock:
                if job.kind == "preview":
                    job, self._preview = self._preview, None
                self._running = job
            try:
                job.result = job.fn()
            except BaseException as exc:  # delivered to the docker by poll()
                job.error = exc
            with self._lock:
                self._running = None
                self._done.append(job)
            job.finished.set()
            if self.on_done is not None:  # collected at once, not at the timer's next beat
                self._hop.call.emit(self.on_done)

    def poll(self) -> list:
        """Finished jobs (their ``done`` callbacks run here, on the caller's thread)."""
        with self._lock:
            done, self._done = self._done, []
        for job in done:
            if job.done is not None:
                job.done(job)
        return done

    def busy(self, kind: str | None = None) -> bool:
        with self._lock:
            jobs = [self._running, self._preview] + list(self._queue.queue)
        return any(j is not None and (kind is None or j.kind == kind) for j in jobs)

    def on_main(self, fn):
        """``fn()`` on Qt's main thread (waiting for it when called from the jobs thread)."""
        if threading.current_thread() is self._main:
            return fn()
        box, done = {}, threading.Event()

        def run():
            try:
                box["value"] = fn()
            except BaseException as exc:  # re-raised on the jobs thread
                box["error"] = exc
            done.set()
        self._hop.call.emit(run)
        if not done.wait(120):
            raise RuntimeError("Krita did not hand over the layer's pixels")
        if "error" in box:
            raise box["error"]
        return box["value"]

    def close(self):
        self._queue.put(None)
