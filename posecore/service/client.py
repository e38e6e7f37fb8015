"""The posecore service client: the only part of posecore an application's Python imports.

Standard library only, Python 3.8+ (Krita 5's Python, GIMP 3's, or anything else): it starts
``python -m posecore.service`` in posecore's own environment and talks to it over the worker's
stdin/stdout (JSON lines, protocol in :mod:`posecore.service`), with pixels in shared memory
blocks the worker owns.  ``posecore install krita|gimp`` copies this one file into the plug-in
as ``posecore_client.py``; it must keep working as a single file.

    client = Client(python)                       # the interpreter posecore is installed in
    info = client.info                            # fills, modes, defaults, versions
    client.open_layer("L", size, FORMAT)           # the layer's size and pixel format
    part = client.rig("L", "p1", "left arm", bones, sel_rect, sel_bytes, read_layer)
    frame = client.preview("L", [{"part": "p1", "joints": joints, "mode": "natural"}], read_layer)
    result = client.apply("L", parts, "auto", read_layer)

``read_layer(x, y, w, h) -> bytes`` gives the application's pixels of a rectangle of the layer
(in the layer's format), so the service asks for exactly the windows it needs.
"""
from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
import threading

PROTOCOL = 1
#: bytes per channel of each pixel type
CHANNEL_BYTES = {"uint8": 1, "uint16": 2, "half": 2, "float": 4}
ORDERS = ("RGBA", "BGRA")
ENV_PYTHON = "POSECORE_PYTHON"


class ServiceError(Exception):
    """A one-line message from the service (bad input, or the worker stopped); show it as is."""

    def __init__(self, message: str, kind: str = "input"):
        super().__init__(message)
        self.kind = kind


def pixel_bytes(fmt: dict) -> int:
    """Bytes per pixel of a format ``{"dtype": ..., "order": ...}`` (4 channels)."""
    return 4 * CHANNEL_BYTES[fmt["dtype"]]


def _attach(name: str):
    """Map a worker-owned shared memory block without registering it with a resource tracker.

    The worker owns (and unlinks) every block.  Before Python 3.13, attaching registers the
    block with ``multiprocessing``'s resource tracker, which would start a tracker process
    from ``sys.executable`` - inside an application that is the application itself - and
    unlink the worker's block when this process exits.
    """
    from multiprocessing import shared_memory
    if sys.version_info >= (3, 13):
        return shared_memory.SharedMemory(name=name, track=False)
    from multiprocessing import resource_tracker
    saved = resource_tracker.register
    resource_tracker.register = lambda *args, **kwargs: None
    try:
        return shared_memory.SharedMemory(name=name)
    finally:
        resource_tracker.register = saved


def _child_env(extra=None) -> dict:
    env = dict(os.environ)
    for key in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "PYTHONEXECUTABLE"):  # the host's
        env.pop(key, None)
    env["PYTHONIOENCODING"] = "utf-8"
    env.setdefault("OMP_NUM_THREADS", "2")
    if extra:
        env.update(extra)
    return env


class Client:
    """One posecore worker process and the requests to it (thread-safe: one at a time)."""

    def __init__(self, python: str | None = None, env: dict | None = None, start: bool = True):
        self.python = python or os.environ.get(ENV_PYTHON) or sys.executable
        self._env = env
        self._lock = threading.RLock()
        self._proc = None
        self._next_id = 0
        self._stderr = collections.deque(maxlen=40)
        self._maps = {}  # block name -> SharedMemory
        self._upload = None  # (name, size) of the worker's upload block
        self._layers = {}  # layer key -> {"size", "format", "window"}
        self.info: dict = {}
        if start:
            self.start()

    # ------------------------------------------------------------------ process
    def start(self) -> dict:
        """Start the worker and check that it speaks this protocol; returns its ``hello``."""
        with self._lock:
            if self._proc is not None and self._proc.poll() is None:
                return self.info
            if not self.python or not os.path.exists(self.python):
                raise ServiceError(f"posecore's Python {self.python!r} does not exist: run "
                                   "'posecore install' again from the environment posecore is installed in")
            flags = getattr(subprocess, "CREATE_NO_WINDOW", 0) if sys.platform == "win32" else 0
            try:
                self._proc = subprocess.Popen(
                    [self.python, "-m", "posecore.service"], stdin=subprocess.PIPE,
                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=_child_env(self._env),
                    creationflags=flags)
            except OSError as exc:
                raise ServiceError(f"cannot start posecore's worker with {self.python}: {exc}") from None
            threading.Thread(target=self._drain, args=(self._proc.stderr,), daemon=True,
                             name="posecore-stderr").start()
            self._maps.clear()
            self._upload = None
            self._layers.clear()
            info = self.call("hello", {"protocol": PROTOCOL})
            if info.get("protocol") != PROTOCOL:
                self.close()
                raise ServiceError(f"posecore's worker speaks protocol {info.get('protocol')}, this plug-in "
                                   f"{PROTOCOL}: run 'posecore install' again")
            self.info = info
            return info

    def _drain(self, stream) -> None:
        for raw in iter(stream.readline, b""):
            self._stderr.append(raw.decode("utf-8", "replace").rstrip())

    @property
    def alive(self) -> bool:
        return self._proc is not None and self._proc.poll() is None

    def stderr_tail(self) -> str:
        return "\n".join(self._stderr)

    def close(self) -> None:
        """Stop the worker (it frees its shared memory) and unmap every block."""
        with self._lock:
            proc, self._proc = self._proc, None
            for shm in self._maps.values():
                try:
                    shm.close()
                except Exception:
                    pass
            self._maps.clear()
            self._upload = None
            if proc is None:
                return
            try:
                if proc.poll() is None:
                    proc.stdin.write(b'{"id": 0, "op": "shutdown"}\n')
                    proc.stdin.flush()
                    proc.wait(5)
            except Exception:
                pass
            if proc.poll() is None:
                proc.kill()
                proc.wait(5)
            for stream in (proc.stdin, proc.stdout):
                try:
                    stream.close()
                except Exception:
                    pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---------------------------------------------------------------- requests
    def call(self, op: str, payload: dict | None = None, on_progress=None) -> dict:
        """Send one request and return its reply; raises ServiceError with the worker's message."""
        with self._lock:
            proc = self._proc
            if proc is None or proc.poll() is not None:
                raise self._stopped()
            self._next_id += 1
            rid = self._next_id
            line = json.dumps({"id": rid, "op": op, **(payload or {})}, allow_nan=False)
            try:
                proc.stdin.write(line.encode("utf-8") + b"\n")
                proc.stdin.flush()
                while True:
                    raw = proc.stdout.readline()
                    if not raw:
                        raise self._stopped()
                    reply = json.loads(raw)
                    if "progress" in reply and "ok" not in reply:
                        if on_progress is not None:
                            on_progress(float(reply["progress"]), reply.get("message", ""))
                        continue
                    break
            except (OSError, ValueError):
                raise self._stopped() from None
            if reply.get("id") != rid:
                raise ServiceError(f"posecore's worker answered request {reply.get('id')} to {rid}", "internal")
            if not reply.get("ok"):
                raise ServiceError(reply.get("error") or "posecore's worker failed", reply.get("kind", "input"))
            return reply

    def _stopped(self) -> ServiceError:
        proc = self._proc
        code = proc.poll() if proc is not None else None
        if proc is not None:
            try:
                proc.wait(2)
                code = proc.returncode
            except Exception:
                pass
        lines = [ln.strip() for ln in self._stderr if ln.strip()]
        last = next((ln for ln in reversed(lines) if ln.startswith("posecore:") or "Error" in ln), "")
        why = f": {last}" if last else ""
        return ServiceError(f"posecore's worker stopped (status {code}){why}", "internal")

    # ------------------------------------------------------------- shared memory
    def _map(self, name: str):
        shm = self._maps.get(name)
        if shm is None:
            if len(self._maps) >= 8:  # blocks the worker replaced: let them go
                for old in list(self._maps)[:4]:
                    self._maps.pop(old).close()
            shm = self._maps[name] = _attach(name)
        return shm

    def upload(self, data) -> dict:
        """Put ``data`` (bytes-like) into the worker's upload block; returns its reference."""
        n = len(data)
        with self._lock:
            if self._upload is None or self._upload[1] < n:
                reply = self.call("buffer", {"size": max(n, 1 << 16)})
                if self._upload is not None and self._upload[0] in self._maps:
                    self._maps.pop(self._upload[0]).close()
                self._upload = (reply["buffer"], reply["size"])
            shm = self._map(self._upload[0])
            shm.buf[:n] = data
            return {"buffer": self._upload[0], "offset": 0, "nbytes": n}

    def fetch(self, ref: dict) -> bytes:
        """The bytes a reply refers to (``{"buffer", "offset", "nbytes"}``), copied out."""
        shm = self._map(ref["buffer"])
        a = int(ref["offset"])
        return bytes(shm.buf[a:a + int(ref["nbytes"])])

    # ------------------------------------------------------------- high level
    def open_layer(self, layer: str, size, fmt: dict, window=None, data=None, keep: bool = True) -> None:
        """Tell the worker about a layer of ``size`` (W, H) in ``fmt``; with ``window`` (x, y, w, h)
        and ``data`` (its bytes) also give it those pixels.  ``keep=False``: the application
        shows the layer afresh (the next preview sends every changed pixel again)."""
        payload = {"layer": layer, "size": [int(v) for v in size], "format": dict(fmt), "keep": keep}
        with self._lock:
            if window is not None:
                x, y, w, h = (int(v) for v in window)
                if len(data) != w * h * pixel_bytes(fmt):
                    raise ServiceError(f"layer window {w}x{h} needs {w * h * pixel_bytes(fmt)} bytes, "
                                       f"got {len(data)}")
                payload.update(window=[x, y, w, h], **self.upload(data))
            self.call("layer_open", payload)
            self._layers[layer] = {"size": payload["size"], "format": dict(fmt), "window": payload.get("window")}

    def _with_window(self, layer: str, op: str, payload: dict, read_layer, on_progress=None,
                     upload=None) -> dict:
        """Call ``op``; when the worker needs a larger window of the layer, read and send it first.

        ``upload``: (key, bytes) to put into the upload block before each try, referred to as
        ``payload[key]`` (the layer window travels through the same block).
        """
        for _ in range(4):
            if upload is not None:
                payload[upload[0]].update(self.upload(upload[1]))
            reply = self.call(op, payload, on_progress)
            need = reply.get("need")
            if not need:
                return reply
            known = self._layers.get(layer)
            if known is None or read_layer is None:
                raise ServiceError(f"the worker needs pixels of layer {layer!r} that were never sent")
            x, y, w, h = need
            self.open_layer(layer, known["size"], known["format"], need, read_layer(x, y, w, h))
        raise ServiceError(f"{op}: the worker kept asking for more of layer {layer!r}", "internal")

    def rig(self, layer: str, part: str, name: str, bones, selection_rect, selection, read_layer=None,
            options: dict | None = None) -> dict:
        """Build a part's cage and weights from a ready selection.

        ``selection_rect`` (x, y, w, h) and ``selection`` (w*h bytes of coverage, 0-255) are the
        selection's bounding box; returns the rest ``cage`` and the part's ``box``.
        """
        x, y, w, h = (int(v) for v in selection_rect)
        if len(selection) != w * h:
            raise ServiceError(f"selection {w}x{h} needs {w * h} bytes, got {len(selection)}")
        payload = {"layer": layer, "part": part, "name": name, "bones": [list(b) for b in bones],
                   "selection": {"rect": [x, y, w, h]}, "options": options or {}}
        with self._lock:
            return self._with_window(layer, "rig", payload, read_layer, upload=("selection", selection))

    def pose(self, part: str, joints, mode: str = "natural") -> dict:
        """The posed cage (and whether it folds) for new joints of a rigged part."""
        return self.call("pose", {"part": part, "joints": [list(j) for j in joints], "mode": mode})

    def preview(self, layer: str, parts, read_layer=None, full: bool = False, draft: bool = False,
                split: bool = False, step: int | None = None) -> dict:
        """The layer with its parts posed (vacated area unfilled) over the rectangle that changed.

        ``parts``: ``[{"part", "joints", "mode"}]`` bottom first; ``full``: the application shows
        the layer afresh (send every pixel that differs from it); ``draft``: the user is dragging
        (large parts may come at half resolution, ``"draft": true``).  Returns ``rect`` (x, y, w, h),
        ``pixels`` (bytes in the layer's format), ``cages`` and ``folded`` per part.  ``split``: the
        posed parts alone over ``rect`` (``pixels``) and, when they changed, the layer with the
        parts taken off over ``base_rect`` (``base_pixels``), for two layers.  ``step`` (a draft,
        not split): the application shows the layer at 1/step of its pixels; the reply's ``step``
        k says the frame is at 1/k (``rect`` in layer pixels, multiples of k, ``pixels``
        (w/k) x (h/k)); a worker that predates ``step`` leaves it out (full resolution).
        """
        payload = {"layer": layer, "parts": _parts(parts), "full": bool(full), "draft": bool(draft),
                   "split": bool(split)}
        if step is not None:
            payload["step"] = int(step)
        with self._lock:
            reply = self._with_window(layer, "preview", payload, read_layer)
            reply["pixels"] = self.fetch(reply) if reply.get("nbytes") else b""
            reply["base_pixels"] = self.fetch(reply["base"]) if reply.get("base") else b""
            return reply

    def apply(self, layer: str, parts, fill: str | None = None, read_layer=None, on_progress=None,
              name: str | None = None) -> dict:
        """Pose every part, fill the vacated area, and return the new layers' windows.

        Returns ``layers``: ``[{"role": "part"|"filled", "name", "rect", "pixels"}]`` (parts top
        first, then the filled layer: the layer's pixels over ``rect`` with the parts taken off
        and the vacated area filled) and ``warnings`` (one line each).
        """
        payload = {"layer": layer, "parts": _parts(parts), "fill": fill, "name": name}
        with self._lock:
            reply = self._with_window(layer, "apply", payload, read_layer, on_progress)
            for lay in reply["layers"]:
                lay["pixels"] = self.fetch(lay)
            return reply

    def animate(self, layer: str, parts, fps: float = 12, loop: bool = True, fill: str | None = None,
                read_layer=None, on_progress=None, name: str | None = None) -> dict:
        """Render the keyframed animation of rigged parts; every frame's pixels over one window.

        ``parts``: ``[{"part", "name"?, "keys": [{"t", "joints", "mode"?, "ease"?}]}]``.
        Returns ``window`` (x, y, w, h), ``frames``: ``[{"t", "duration_ms", "pixels"}]`` (the
        layer's pixels over ``window`` in each frame) and ``warnings`` (one line each).
        """
        items = [{"part": p["part"], **({"name": p["name"]} if p.get("name") else {}),
                  "keys": [{"t": k["t"], "joints": [list(j) for j in k["joints"]],
                            "mode": k.get("mode", "natural"), "ease": k.get("ease", "linear")}
                           for k in p["keys"]]} for p in parts]
        payload = {"layer": layer, "parts": items, "fps": fps, "loop": loop, "fill": fill, "name": name}
        with self._lock:
            reply = self._with_window(layer, "animate", payload, read_layer, on_progress)
            for frame in reply["frames"]:
                frame["pixels"] = self.fetch(frame)
            return reply

    def drop(self, part: str | None = None, layer: str | None = None) -> None:
        """Forget a part (and / or a layer) in the worker."""
        with self._lock:
            if self.alive:
                self.call("drop", {"part": part, "layer": layer})
            if layer is not None:
                self._layers.pop(layer, None)


def _parts(parts) -> list:
    out = []
    for p in parts:
        item = {"part": p["part"], "joints": [list(j) for j in p["joints"]], "mode": p.get("mode", "natural")}
        if p.get("name"):
            item["name"] = p["name"]
        out.append(item)
    return out
