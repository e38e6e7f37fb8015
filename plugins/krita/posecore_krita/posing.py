"""Jobs glue: one source layer's posing session between Krita, the state and the worker.

:class:`Posing` owns the :class:`~.state.Rig` of the document's source layer, sends the
worker what it asks for (windows of the layer, read on Krita's main thread), keeps the latest
preview frame for the on-canvas overlay and turns an Apply into one undo step
(:mod:`.document`).  Everything the user should read lands in :attr:`Posing.message` (one
paragraph, plain words) - errors, and the warnings the worker attaches to a result.
"""
from __future__ import annotations

import json
import time

from . import document as kdoc
from .errors import UserError
from .jobs import Jobs
from .state import Rig

PLAIN = {  # the worker's terse warnings, as a user reads them
    "folds the cage over itself": "The pose folds the part over itself: some pixels may overlap "
                                  "or look torn. Bend the joint less, or use Translate.",
}


def plain(text: str) -> str:
    for key, said in PLAIN.items():
        if key in text:
            return said
    return text[0].upper() + text[1:] if text else text


class Frame:
    """Preview windows on their way to the overlay: layer pixels over ``rect`` in the layer's
    format, each newer one over the older ones; ``fresh``: start again from nothing."""

    def __init__(self):
        self.pieces = []
        self.fresh = True

    def add(self, rect, pixels, fresh: bool):
        if fresh:
            self.pieces, self.fresh = [], True
        if rect:
            self.pieces.append((tuple(rect), pixels))

    def take(self):
        pieces, fresh = self.pieces, self.fresh
        self.pieces, self.fresh = [], False
        return pieces, fresh


class Posing:
    def __init__(self, service):
        self.service = service
        self.jobs = Jobs()
        self.rig = Rig()
        self.doc = self.source = None
        self.fmt = None
        self.result = None  # document.Result of the last Apply
        self.animated = None  # document.Result of the last Animate
        self.frame = Frame()
        self.message = ""
        self.progress = None  # (fraction, text) while Apply runs
        self.revision = 0  # bumped on every visible change
        self.saved_text = ""  # the rig as last saved in / read from the document
        self.preview_times = []  # when each preview frame arrived (the live rate)
        self._shown_full = False
        self._live = True  # show the live result (not over an Apply's result the pose matches)

    # ------------------------------------------------------------------ plumbing
    @property
    def client(self):
        if self.service.client is None:
            raise UserError(self.service.error or "posecore's worker is still starting; try again in a moment.")
        return self.service.client

    def changed(self):
        self.revision += 1

    def say(self, text: str):
        self.message = text
        self.changed()

    def layer_key(self) -> str:
        return kdoc.node_id(self.source)

    def read_layer(self, x, y, w, h):
        source = self.source
        return self.jobs.on_main(lambda: kdoc.read_rect(source, x, y, w, h))

    def warn(self, reply, done: str) -> str:
        notes = [plain(w) for w in reply.get("warnings", ())]
        return " ".join([done] + notes) if notes else done

    # ------------------------------------------------------------------ documents
    def attach(self, doc, node=None) -> None:
        """Follow ``doc``; the source is the saved rig's layer, else ``node`` / the active layer."""
        self.doc, self.source, self.result, self.animated = doc, None, None, None
        self._live = True
        self.rig = Rig()
        self.frame.add(None, b"", True)
        self.saved_text = ""
        if doc is None:
            return self.changed()
        data, text = kdoc.load_rig(doc)
        saved = kdoc.find_node(doc, data.get("layer_id", "")) if isinstance(data, dict) else None
        try:
            self.set_source(saved or node or doc.activeNode())
        except UserError as exc:
            return self.say(str(exc))
        if saved is not None:
            try:
                again = self.rig.load_json(data)
                self.result = kdoc.Result.from_json(doc, data.get("result"))
                self._live = self.result is None or not self.result.present
                self.saved_text = text
                for part in again:
                    self.rig_part(part)
                self.say(f"Restored the rig of {len(self.rig.parts)} part(s).")
            except UserError as exc:
                self.say(f"The saved rig was not restored: {exc}")
        self.changed()

    def set_source(self, node) -> None:
        fmt = kdoc.check_layer(node)
        if self.source is not None and kdoc.node_id(node) == self.layer_key():
            return
        old = self.source
        self.source, self.fmt = node, fmt
        self.rig.parts, self.rig.active = [], -1
        self.rig.layer_id = kdoc.node_id(node)
        self.rig.size = (self.doc.width(), self.doc.height())
        self.frame.add(None, b"", True)
        if old is not None and self.service.client is not None:
            self.jobs.submit("drop", lambda k=kdoc.node_id(old): self.client.drop(layer=k))
        self._open_layer()

    def _open_layer(self):
        key, size, fmt = self.layer_key(), self.rig.size, dict(self.fmt)
        self.jobs.submit("open", lambda: self.client.open_layer(key, size, fmt, keep=False))
        self._shown_full = False

    def persist(self) -> None:
        """Keep the rig in the document's annotation - only when it changed (a reopened .kra
        stays unmodified)."""
        if self.doc is None or self.source is None or self.rig.dragging:
            return
        data = self.rig.to_json(self.result)
        text = json.dumps(data, sort_keys=True)
        if text != self.saved_text and (self.rig.parts or self.saved_text):
            self.saved_text = kdoc.save_rig(self.doc, data)

    # ------------------------------------------------------------------ parts
    def use_selection(self, doc) -> None:
        if doc is None:
            raise UserError("Open an image first.")
        node = doc.activeNode()
        if doc is not self.doc:
            self.attach(doc, node)
        if node is not None and self.source is not None and kdoc.node_id(node) != self.layer_key() \
                and node.type() == "paintlayer":
            self.set_source(node)
        if self.source is None:
            self.set_source(node)
        window = kdoc.selection_window(doc)
        if window is None:
            raise UserError("Nothing is selected: select the body part with a Krita selection tool first.")
        self.rig.add_part(*window)
        self.say("Click the part's joints on the canvas, root first (shoulder, elbow, wrist…), "
                 "then press 'Rig'.")

    def rig_part(self, part=None) -> None:
        part = part or self.rig.need_part()
        if len(part.bones) < 2:
            raise UserError("Place at least 2 joints (root first) before rigging.")
        part.status, part.error = "building", ""
        if len(part.pose) != len(part.bones):
            part.pose = list(part.bones)
        key, args = self.layer_key(), (part.key, part.name, list(part.bones), part.rect, part.coverage)

        def done(job):
            if job.error is not None:
                part.status, part.error = "error", _one_line(job.error)
                return self.say(f"{part.name}: {part.error}")
            part.status, part.cage = "ready", job.result["cage"]
            self.say(self.warn(job.result, f"{part.name} is rigged: drag its joints on the canvas."))
            if part.pose != part.bones:  # a restored pose: its cage, posed
                joints, mode = [list(j) for j in part.pose], part.mode
                self.jobs.submit("pose", lambda: self.client.pose(part.key, joints, mode),
                                 lambda j: self._posed_cage(part, j))
            self.request_preview()
        self.jobs.submit("rig", lambda: self.client.rig(key, *args, read_layer=self.read_layer), done)
        self.say(f"Building the cage and weights of {part.name}…")

    def _posed_cage(self, part, job):
        if job.error is None:
            part.cage, part.folded = job.result["cage"], bool(job.result.get("folded"))
            self.changed()

    # ------------------------------------------------------------------ posing
    def request_preview(self) -> None:
        parts = self.rig.posed()
        if not self._live and self.result is not None and self.result.present:
            parts = []  # the picture shows the applied pose: nothing to preview until a drag
        if not parts or self.source is None:
            self.frame.add(None, b"", True)
            return self.changed()
        key, full, draft = self.layer_key(), not self._shown_full, self.rig.dragging
        self._shown_full = True

        def work():
            return self.client.preview(key, parts, self.read_layer, full=full, draft=draft)

        def done(job):
            if job.error is not None:
                self._shown_full = False
                return self.say(f"Preview: {_one_line(job.error)}")
            reply = job.result
            by_key = {item["part"]: i for i, item in enumerate(parts)}
            for p in self.rig.parts:
                if p.key in by_key:
                    i = by_key[p.key]
                    p.cage, p.folded = reply["cages"][i], bool(reply["folded"][i])
            self.frame.add(reply.get("rect"), reply.get("pixels", b""), full)
            self.preview_times.append(time.monotonic())
            del self.preview_times[:-200]
            folded = [p.name for p in self.rig.parts if p.ready and p.folded]
            if folded:
                self.say(f"{', '.join(folded)}: " + PLAIN["folds the cage over itself"])
            self.changed()
        self.jobs.submit("preview", work, done)

    def press(self, x, y, radius) -> None:
        part = self.rig.part
        if part is None:
            raise UserError("Select a body part in Krita and press 'Use selection' first.")
        if part.status == "placing":
            self.rig.add_joint(x, y)
            return self.changed()
        if part.ready:
            k = self.rig.hit(x, y, radius)
            if k is not None:
                self.rig.begin_drag(k)
                self._live = True
        elif part.status == "building":
            self.say("Still computing the weights…")

    def drag(self, x, y, ik=False) -> None:
        if self.rig.drag_to(x, y, ik):
            self.request_preview()

    def release(self) -> None:
        if self.rig.dragging:
            self.rig.end_drag()
            self.request_preview()  # the full-resolution frame

    def reset_pose(self) -> None:
        part = self.rig.need_part()
        part.pose = list(part.bones)
        self.request_preview()

    def reset_joints(self) -> None:
        part = self.rig.need_part()
        if part.ready and self.service.client is not None:
            self.jobs.submit("drop", lambda k=part.key: self.client.drop(part=k))
        self.rig.reset_joints()
        self.request_preview()

    # ------------------------------------------------------------------ apply
    def apply(self) -> None:
        if self.source is None or not self.rig.posed():
            raise UserError("Nothing to apply: rig a part first.")
        if self.jobs.busy("apply"):
            raise UserError("Apply is already running.")
        parts, key, fill = self.rig.posed(with_names=True), self.layer_key(), self.rig.fill or None
        name, source, doc = self.source.name(), self.source, self.doc
        for item in parts:
            item["name"] = f"{name}: {item['name']}"

        def done(result):
            if self.result is not None and self.result.present:
                kdoc.remove_result(doc, self.result)
            self.result = kdoc.add_result(doc, source, result["layers"])
            self.frame.add(None, b"", True)
            self._shown_full, self._live = False, False
            self.say(self.warn(result, f"Applied: the group '{name}{kdoc.RESULT_SUFFIX}' is above "
                                       f"'{name}', which is hidden. Ctrl+Z undoes it in one step."))
        self._long_job("Apply", lambda progress: self.client.apply(key, parts, fill, self.read_layer,
                                                                   on_progress=progress, name=name), done)
        self.say("Applying…")

    def _long_job(self, what: str, work, done) -> None:
        """Run ``work(on_progress)`` as the one Apply / Animate job, showing its progress;
        then ``done(result)``, or "<what> failed: ..." when it raised."""
        def progress(fraction, text=""):
            self.progress = (fraction, text)

        def finished(job):
            self.progress = None
            if job.error is not None:
                return self.say(f"{what} failed: {_one_line(job.error)}")
            return done(job.result)
        self.progress = (0.0, "starting")
        self.jobs.submit("apply", lambda: work(progress), finished)

    def revert(self) -> None:
        if self.result is None or not self.result.present:
            raise UserError("Nothing to revert: Apply first.")
        kdoc.remove_result(self.doc, self.result)
        self.say(f"Reverted: the result is removed and '{self.source.name()}' is visible again. "
                 "The rig is kept.")

    # ------------------------------------------------------------------ the timeline
    def set_key(self) -> None:
        from . import timeline
        if self.doc is None:
            raise UserError("Open an image first.")
        frame, t = timeline.frame_time(self.doc)
        n = timeline.set_key(self.rig.parts, t)
        if not n:
            raise UserError("Rig a part before setting keys.")
        self.say(f"Key at frame {frame} for {n} part(s). Move the time slider, pose again and set "
                 "the next key; then press 'Animate'.")

    def clear_keys(self) -> None:
        for p in self.rig.parts:
            p.keys = []
        self.say("The keys are cleared.")

    def animate(self) -> None:
        from . import timeline
        if self.source is None:
            raise UserError("Nothing to animate: rig a part first.")
        if self.jobs.busy("apply"):
            raise UserError("Apply or Animate is already running.")
        parts, key, fill = timeline.requests(self.rig.parts), self.layer_key(), self.rig.fill or None
        fps = self.doc.framesPerSecond() or 24
        name, source, doc, fmt = self.source.name(), self.source, self.doc, dict(self.fmt)
        timeline.check_format(fmt)

        def done(result):
            try:
                node, count = timeline.add_animation(doc, source, fmt, result)
            except UserError as exc:
                return self.say(str(exc))
            self.animated = kdoc.Result(kdoc.node_id(source), kdoc.node_id(node))
            self.frame.add(None, b"", True)
            self._shown_full = False
            self.say(self.warn(result, f"Animated: {count} frames at {fps} fps in the layer "
                                       f"'{node.name()}'; '{name}' is hidden."))
        self._long_job("Animate", lambda progress: self.client.animate(
            key, parts, fps=fps, loop=False, fill=fill, read_layer=self.read_layer,
            on_progress=progress, name=name), done)
        self.say("Rendering the animation…")

    # ------------------------------------------------------------------ the timer
    def tick(self) -> bool:
        """Collect finished jobs and follow undo / redo; True when the view should repaint."""
        before = self.revision
        self.jobs.poll()
        if self.result is not None and self.doc is not None:
            what = self.result.sync(self.doc)
            if what == "gone":
                self.say(f"The result is gone (undone or deleted): '{self.source.name()}' is visible again.")
            elif what == "back":
                self.say(f"The result is back: '{self.source.name()}' is hidden again.")
        if self.animated is not None and self.doc is not None:
            self.animated.sync(self.doc)
        return self.revision != before or self.progress is not None

    def rate(self, window: float = 2.0) -> float:
        """Preview frames per second over the last ``window`` seconds of arrivals."""
        times = [t for t in self.preview_times if t >= self.preview_times[-1] - window] if self.preview_times else []
        return (len(times) - 1) / (times[-1] - times[0]) if len(times) > 2 and times[-1] > times[0] else 0.0

    def close(self):
        self.jobs.close()


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__
