"""The docker's state and behaviour, without Qt and without Krita.

A :class:`Controller` holds the parts the user rigs on one source layer:
each part has a selection (coverage from Krita's selection), a joint chain
placed root first, a pose and a mode.  Everything geometric — cage, weights,
warp, fill — goes through posecore's public API (``load_spec``,
``build_rig``, ``pose_part``, ``apply_spec``); the controller only keeps
state, moves joints the way a hand drags them (:mod:`.chain`) and runs
posecore's slow calls on a worker thread so that Krita never freezes.

The Qt docker calls :meth:`Controller.poll` from a timer; it returns True
when something finished (a rig was built, a preview is ready) and the view
should repaint.  Tests call :meth:`Controller.wait` instead.
"""
from __future__ import annotations

import base64
import json
import shutil
import tempfile
import threading
import zlib
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import chain
from .errors import UserError  # noqa: F401  (re-exported)

RIG_VERSION = 1
MODES = ("natural", "translate")


@dataclass
class Part:
    name: str
    coverage: np.ndarray  # (H, W) float32 in [0, 1]
    bones: list = field(default_factory=list)  # rest joints, root first
    pose: list = field(default_factory=list)  # current joints (same length once rigged)
    mode: str = "natural"
    status: str = "placing"  # placing -> building -> ready | error
    error: str = ""
    rig: object = None
    future: Future | None = None

    @property
    def ready(self) -> bool:
        return self.status == "ready" and self.rig is not None

    def outline(self):
        """Boundary of the selection as a boolean edge mask (for drawing)."""
        sel = self.coverage >= 0.5
        edge = sel.copy()
        edge[1:-1, 1:-1] &= ~(sel[:-2, 1:-1] & sel[2:, 1:-1] & sel[1:-1, :-2] & sel[1:-1, 2:])
        return edge


class Controller:
    """State of the Pose docker for one source layer."""

    def __init__(self, posecore_module=None, background: bool = True):
        if posecore_module is None:
            import posecore as posecore_module
        self.pc = posecore_module
        self.background = background
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="posecore") if background else None
        self._preview_pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="posecore-preview") if background else None
        self._lock = threading.Lock()
        self._tmp = Path(tempfile.mkdtemp(prefix="posecore-krita-"))
        self.pixels: np.ndarray | None = None  # working (H, W, 4) premultiplied float32
        self.layer_name = ""
        self.layer_id = ""
        self.parts: list[Part] = []  # top-first (index 0 is drawn on top)
        self.active = -1
        self.drag_mode = "fk"
        self.fill = "auto"
        self.message = ""
        self.applied_ids: list[str] = []  # Krita node ids of the last Apply's layers
        self._drag: tuple[int, int] | None = None
        self._preview: np.ndarray | None = None
        self._preview_cages: dict[int, np.ndarray] = {}
        self._preview_future: Future | None = None
        self._preview_wanted = False
        self._preview_generation = 0
        self._remaining_cache = None
        self.progress: tuple[float, str] | None = None
        self.revision = 0  # bumped on every visible change

    # ---------------------------------------------------------------- source
    def set_source(self, pixels: np.ndarray, layer_name: str, layer_id: str = "") -> None:
        """The layer to pose, as posecore working pixels (H, W, 4) premultiplied float32."""
        pixels = np.asarray(pixels, np.float32)
        if pixels.ndim != 3 or pixels.shape[2] != 4:
            raise UserError("the layer must be RGBA")
        if self.pixels is not None and pixels.shape != self.pixels.shape:
            self.parts.clear()
            self.active = -1
        self.pixels = pixels
        self.layer_name = layer_name
        self.layer_id = layer_id
        self._preview = None
        self._changed()

    @property
    def size(self) -> tuple[int, int]:
        if self.pixels is None:
            return (0, 0)
        return (self.pixels.shape[1], self.pixels.shape[0])

    # ------------------------------------------------------------------ parts
    def use_selection(self, coverage: np.ndarray, name: str | None = None) -> Part:
        """Start a new part from a selection (coverage (H, W) in [0, 1])."""
        if self.pixels is None:
            raise UserError("no layer: open an image and pick a paint layer first")
        cov = np.clip(np.asarray(coverage, np.float32), 0.0, 1.0)
        if cov.shape != self.pixels.shape[:2]:
            raise UserError(f"the selection is {cov.shape[1]}x{cov.shape[0]}, the layer is "
                            f"{self.pixels.shape[1]}x{self.pixels.shape[0]}")
        if not (cov > 0).any():
            raise UserError("the selection is empty: select the body part with a selection tool first")
        if name is None:
            taken = {p.name for p in self.parts}
            n = len(self.parts) + 1
            while f"part {n}" in taken:
                n += 1
            name = f"part {n}"
        part = Part(name=name, coverage=cov)
        self.parts.insert(0, part)
        self.active = 0
        self.message = "Click the joints on the part, root first, then press 'Rig'."
        self._changed()
        return part

    @property
    def part(self) -> Part | None:
        return self.parts[self.active] if 0 <= self.active < len(self.parts) else None

    def select_part(self, index: int) -> None:
        if not 0 <= index < len(self.parts):
            raise UserError("no such part")
        self.active = index
        self._changed()

    def remove_part(self, index: int) -> None:
        del self.parts[index]
        self.active = min(self.active, len(self.parts) - 1)
        self._invalidate_preview()

    def move_part(self, index: int, delta: int) -> None:
        """Z-order: delta -1 raises the part (towards the top), +1 lowers it."""
        j = index + delta
        if not (0 <= index < len(self.parts) and 0 <= j < len(self.parts)):
            return
        self.parts[index], self.parts[j] = self.parts[j], self.parts[index]
        if self.active == index:
            self.active = j
        elif self.active == j:
            self.active = index
        self._invalidate_preview()

    def rename_part(self, index: int, name: str) -> None:
        name = name.strip()
        if not name:
            raise UserError("a part needs a name")
        if any(p.name == name for i, p in enumerate(self.parts) if i != index):
            raise UserError(f"there is already a part called {name!r}")
        self.parts[index].name = name
        self._changed()

    # ----------------------------------------------------------------- joints
    def add_joint(self, x: float, y: float) -> None:
        part = self._need_part()
        if part.status != "placing":
            raise UserError("this part is rigged: drag its joints, or press 'Reset joints' to place them again")
        if part.bones and np.hypot(x - part.bones[-1][0], y - part.bones[-1][1]) < 1.0:
            raise UserError("a joint must not repeat the previous one")
        part.bones.append((float(x), float(y)))
        part.pose = list(part.bones)
        self._changed()

    def undo_joint(self) -> None:
        part = self._need_part()
        if part.status == "placing" and part.bones:
            part.bones.pop()
            part.pose = list(part.bones)
            self._changed()

    def reset_joints(self) -> None:
        part = self._need_part()
        part.bones, part.pose = [], []
        part.status, part.rig, part.error = "placing", None, ""
        self._invalidate_preview()

    def rig(self, index: int | None = None) -> Future:
        """Build the part's cage and weights (in the background)."""
        part = self.parts[self.active if index is None else index]
        if len(part.bones) < 2:
            raise UserError("place at least 2 joints (root first) before rigging")
        part.status, part.error, part.rig = "building", "", None
        if not part.pose or len(part.pose) != len(part.bones):
            part.pose = list(part.bones)
        spec = self._spec([part], poses=[part.bones])
        pixels = self.pixels
        self.message = f"Building the cage and weights of {part.name}…"
        self._changed()

        selection = self.pc.Selection(part.coverage)

        def work():
            return self.pc.build_rig(pixels, spec.parts[0], spec, selection=selection)

        fut = self._submit(self._pool, work)
        part.future = fut
        return fut

    def hit(self, x: float, y: float, radius: float) -> int | None:
        part = self.part
        if part is None:
            return None
        return chain.nearest(part.pose, (x, y), radius)

    def begin_drag(self, joint: int) -> None:
        part = self._need_part()
        if not part.ready:
            raise UserError("rig the part before dragging its joints")
        self._drag = (self.active, joint)

    def drag_to(self, x: float, y: float, ik: bool | None = None) -> None:
        """Move the dragged joint; ``ik`` True forces 2-bone IK (the modifier key)."""
        if self._drag is None:
            return
        pi, joint = self._drag
        part = self.parts[pi]
        mode = "ik" if ik else self.drag_mode
        part.pose = chain.drag(part.pose, joint, (x, y), mode)
        self._invalidate_preview()

    def end_drag(self) -> None:
        self._drag = None

    @property
    def dragging(self) -> bool:
        return self._drag is not None

    def set_pose(self, index: int, joints) -> None:
        part = self.parts[index]
        joints = [(float(x), float(y)) for x, y in joints]
        if len(joints) != len(part.bones):
            raise UserError(f"{part.name} has {len(part.bones)} joints, got {len(joints)}")
        part.pose = joints
        self._invalidate_preview()

    def reset_pose(self) -> None:
        part = self._need_part()
        part.pose = list(part.bones)
        self._invalidate_preview()

    def set_mode(self, mode: str, index: int | None = None) -> None:
        if mode not in MODES:
            raise UserError(f"unknown mode {mode!r}")
        self.parts[self.active if index is None else index].mode = mode
        self._invalidate_preview()

    def set_drag_mode(self, mode: str) -> None:
        if mode not in chain.DRAG_MODES:
            raise UserError(f"unknown drag mode {mode!r}")
        self.drag_mode = mode

    # ---------------------------------------------------------------- display
    def cage(self, index: int) -> np.ndarray | None:
        """The part's cage as posed now (rest cage while placing): (K, 2) or None."""
        part = self.parts[index]
        if not part.ready:
            return None
        try:
            return np.asarray(part.rig.pose_cage(np.asarray(part.pose, np.float64), part.mode))
        except Exception:
            return np.asarray(part.rig.cage.vertices)

    def preview(self) -> np.ndarray | None:
        """The latest posed preview (H, W, 4) premultiplied, or None while none is ready."""
        return self._preview

    def request_preview(self) -> Future | None:
        """Compute the preview of the current poses in the background (latest request wins)."""
        ready = [p for p in self.parts if p.ready]
        if self.pixels is None or not ready:
            return None
        self._preview_generation += 1
        gen = self._preview_generation
        jobs = [(p.rig, list(p.pose), p.mode) for p in reversed(self.parts) if p.ready]  # bottom first
        pixels = self.pixels
        fill = self.preview_fill

        def work():
            return gen, self._compose_preview(pixels, jobs, fill)

        self._preview_wanted = False
        self._preview_future = self._submit(self._preview_pool, work)
        return self._preview_future

    #: the live preview leaves the vacated area empty (no fill: cheap); Apply fills it
    preview_fill = "none"

    def _compose_preview(self, pixels, jobs, fill):
        """The layer with the parts taken off and posed again, as posecore composes them
        (disjoint-over, later parts on top), only over each posed patch's box."""
        from posecore.pixels import disjoint_over
        h, w = pixels.shape[:2]
        key = tuple(id(rig) for rig, _pose, _mode in jobs)
        cached = self._remaining_cache
        if cached is not None and cached[0] == key and cached[1] is pixels:
            remaining = cached[2]
        else:
            remaining = pixels
            for rig, _pose, _mode in jobs:
                remaining = (remaining * (1.0 - rig.selection.coverage[..., None])).astype(np.float32)
            self._remaining_cache = (key, pixels, remaining)
        out = remaining.copy()
        for rig, pose, mode in jobs:
            patch = self.pc.pose_part(rig, np.asarray(pose, np.float64), mode=mode, canvas=(h, w)).patch
            ph, pw = patch.pixels.shape[:2]
            x0, y0 = max(patch.x, 0), max(patch.y, 0)
            x1, y1 = min(patch.x + pw, w), min(patch.y + ph, h)
            if x1 > x0 and y1 > y0:
                top = patch.pixels[y0 - patch.y:y1 - patch.y, x0 - patch.x:x1 - patch.x]
                out[y0:y1, x0:x1] = disjoint_over(top, out[y0:y1, x0:x1])
        return np.clip(out, 0.0, 1.0)

    # ------------------------------------------------------------------ apply
    def fill_strategies(self) -> list[str]:
        from posecore import plugins
        return list(plugins.registry().names("hole_fillers"))

    def set_fill(self, name: str) -> None:
        if name not in self.fill_strategies():
            raise UserError(f"unknown fill strategy {name!r}")
        self.fill = name

    def spec_parts(self) -> list[Part]:
        """The parts that go into the spec, in spec order: bottom first (later parts on top)."""
        return [p for p in reversed(self.parts) if len(p.bones) >= 2]

    def spec(self):
        """The posecore Spec of every part with a chain (spec order: bottom first)."""
        parts = self.spec_parts()
        if not parts:
            raise UserError("no rigged part: use a selection and place at least 2 joints first")
        return self._spec(parts, poses=[p.pose for p in parts])

    def spec_json(self) -> dict:
        return self.spec().to_json()

    def apply(self, progress=None):
        """Run posecore's ``apply_spec`` on the source layer: returns the Composition (blocking)."""
        if self.pixels is None:
            raise UserError("no layer to pose")
        spec = self.spec()
        parts = self.spec_parts()
        # posecore takes each part's pixels from what the parts below it left: a rig built
        # on the whole layer is valid only when its selection meets no earlier part's
        rigs, taken = [], np.zeros(self.pixels.shape[:2], bool)
        for p in parts:
            rig = p.rig if p.ready else None
            fut = p.future
            if rig is None and fut is not None:  # still building (this may run on the worker)
                try:
                    rig = fut.result()
                except Exception:
                    rig = None  # apply_spec builds it and reports the error itself
            here = p.coverage > 0
            rigs.append(rig if not (taken & here).any() else None)
            taken |= here
        document = _single_document(self.pixels, self.layer_name)
        return self.pc.apply_spec(document, spec, rigs=rigs, progress=progress)

    def apply_async(self, on_progress=None) -> Future:
        def progress(*args):
            frac = next((float(a) for a in args if isinstance(a, (int, float))), None)
            text = next((a for a in args if isinstance(a, str)), "")
            self.progress = (frac if frac is not None else -1.0, text)
            if on_progress:
                on_progress(self.progress)
        self.progress = (0.0, "starting")
        return self._submit(self._pool, lambda: self.apply(progress))

    # ---------------------------------------------------------- persistence
    def to_json(self) -> dict:
        """The rig as JSON data (selection, joints, pose, mode per part; fill; applied layers)."""
        return {
            "posecore_rig": RIG_VERSION,
            "layer": self.layer_name, "layer_id": self.layer_id,
            "size": list(self.size), "fill": self.fill, "drag_mode": self.drag_mode,
            "applied": list(self.applied_ids),
            "parts": [{"name": p.name, "mode": p.mode,
                       "bones": [list(b) for b in p.bones], "pose": [list(b) for b in p.pose],
                       "rigged": p.status in ("ready", "building"),
                       "selection": _encode_mask(p.coverage)} for p in self.parts],
        }

    def load_json(self, data: dict, rebuild: bool = True) -> None:
        """Restore a rig saved by :meth:`to_json` (needs :meth:`set_source` first)."""
        if not isinstance(data, dict) or data.get("posecore_rig") != RIG_VERSION:
            raise UserError("the saved rig is from an unknown version of the plugin")
        w, h = self.size
        if list(data.get("size", [])) != [w, h]:
            raise UserError("the saved rig was made for an image of another size")
        self.parts = []
        for raw in data.get("parts", []):
            cov = _decode_mask(raw["selection"], (h, w))
            part = Part(name=raw["name"], coverage=cov,
                        bones=[tuple(b) for b in raw["bones"]], pose=[tuple(b) for b in raw["pose"]],
                        mode=raw.get("mode", "natural"))
            self.parts.append(part)
        self.fill = data.get("fill", "auto")
        self.drag_mode = data.get("drag_mode", "fk")
        self.applied_ids = list(data.get("applied", []))
        self.active = 0 if self.parts else -1
        if rebuild:
            for i, raw in enumerate(data.get("parts", [])):
                if raw.get("rigged") and len(self.parts[i].bones) >= 2:
                    self.rig(i)
        self._changed()

    # ------------------------------------------------------------- plumbing
    def poll(self) -> bool:
        """Collect finished background work; True when the view should repaint."""
        changed = False
        for part in self.parts:
            fut = part.future
            if fut is not None and fut.done():
                part.future = None
                try:
                    part.rig = fut.result()
                    part.status = "ready"
                    self.message = f"{part.name} is rigged: drag its joints."
                    self._preview_wanted = True
                except Exception as exc:
                    part.status, part.rig = "error", None
                    part.error = _one_line(exc)
                    self.message = f"{part.name}: {part.error}"
                changed = True
        fut = self._preview_future
        if fut is not None and fut.done():
            self._preview_future = None
            try:
                gen, img = fut.result()
                self._preview = img
            except Exception as exc:
                self.message = f"preview: {_one_line(exc)}"
            changed = True
        if self._preview_wanted and self._preview_future is None:
            self.request_preview()
        if changed:
            self.revision += 1
        return changed

    def busy(self) -> bool:
        return any(p.future is not None for p in self.parts) or self._preview_future is not None

    def wait(self, fut: Future | None = None, timeout: float = 600.0) -> None:
        """Block until ``fut`` (default: all background work) is done, polling as the UI would."""
        if fut is not None:
            try:
                fut.result(timeout)
            except Exception:
                pass
        else:
            while True:
                pending = [p.future for p in self.parts if p.future is not None]
                if self._preview_future is not None:
                    pending.append(self._preview_future)
                if not pending and not self._preview_wanted:
                    break
                for f in pending:
                    try:
                        f.result(timeout)
                    except Exception:
                        pass
                self.poll()
        self.poll()

    def close(self) -> None:
        for pool in (self._pool, self._preview_pool):
            if pool is not None:
                pool.shutdown(wait=False, cancel_futures=True)
        shutil.rmtree(self._tmp, ignore_errors=True)

    def _need_part(self) -> Part:
        part = self.part
        if part is None:
            raise UserError("no part: select a body part in Krita and press 'Use selection'")
        return part

    def _changed(self) -> None:
        self.revision += 1

    def _invalidate_preview(self) -> None:
        self._preview_wanted = True
        self._changed()

    def _submit(self, pool, fn) -> Future:
        if pool is not None:
            return pool.submit(fn)
        fut: Future = Future()
        try:
            fut.set_result(fn())
        except BaseException as exc:  # delivered through poll()
            fut.set_exception(exc)
        return fut

    def _mask_file(self, part: Part) -> str:
        """The part's selection as a grey PNG mask for posecore's ``mask`` selection source."""
        key = zlib.crc32(np.ascontiguousarray(part.coverage).tobytes())
        path = self._tmp / f"mask-{key:08x}.png"
        if not path.exists():
            c = part.coverage.astype(np.float32)
            pixels = np.stack([c, c, c, np.ones_like(c)], axis=-1)
            from posecore.data import PixelFormat
            self.pc.write_document(path, _single_document(pixels, "mask", PixelFormat("uint8", 1, False)))
        return str(path)

    def _spec(self, parts, poses):
        data = {"version": 1, "fill": self.fill,
                "parts": [{"name": p.name, "mode": p.mode,
                           "selection": [{"op": "add", "mask": self._mask_file(p)}],
                           "bones": [list(b) for b in p.bones],
                           "pose": [list(b) for b in pose]} for p, pose in zip(parts, poses)]}
        try:
            return self.pc.load_spec(data, base_dir=str(self._tmp))
        except self.pc.PosecoreError as exc:  # e.g. a repeated joint
            raise UserError(str(exc)) from None


def _single_document(pixels, name, fmt=None):
    from posecore.document import Document
    from posecore.data import PixelFormat
    return Document.single(pixels, fmt or PixelFormat(), name=name or "layer")


def _encode_mask(cov: np.ndarray) -> str:
    q = np.rint(np.clip(cov, 0, 1) * 255).astype(np.uint8)
    return base64.b64encode(zlib.compress(q.tobytes(), 6)).decode("ascii")


def _decode_mask(text: str, shape) -> np.ndarray:
    raw = zlib.decompress(base64.b64decode(text))
    return (np.frombuffer(raw, np.uint8).reshape(shape).astype(np.float32) / 255.0)


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def dumps(controller: Controller) -> str:
    return json.dumps(controller.to_json())
