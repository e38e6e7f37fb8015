"""The Pose dialog (GimpUi + GTK 3): path choosers, options and a live preview to drag joints on.

GIMP 3.0's ProcedureDialog draws no widget for path arguments, so the plug-in builds its own
dialog.  The two choosers list the image's paths by name, preselected by :mod:`pathpick`'s rule;
the target chooser also offers the rest path's second stroke and "Drag the joints on the
preview" (no target path needed).  Dragging a joint on the preview (FK: the bone turns about its
parent; IK or Shift: two-bone IK; Free: only that joint) poses the part live: the worker renders
the posed part at the preview's scale while the mouse moves (only the newest pose is rendered).

The settings come back from :meth:`PoseDialog.run` as a dict; the plug-in applies them.
"""
from __future__ import annotations

import json
import os
import threading
import time

import gi
gi.require_version("Gtk", "3.0")
gi.require_version("GimpUi", "3.0")
from gi.repository import GimpUi, GLib, Gtk  # noqa: E402

import posecore_chain as chain  # noqa: E402 - FK/IK, shared with the Krita docker
import pathpick  # noqa: E402
from pathpick import DRAG, SECOND_STROKE, UserError  # noqa: E402
from preview import Canvas, Preview  # noqa: E402

DRAG_MODES = (("fk", "FK: the bone turns about its parent joint"),
              ("ik", "IK: two-bone inverse kinematics (or Shift+drag)"),
              ("free", "Free: only the joint moves"))
TEST_STATE = "POSECORE_GIMP_TEST_STATE"     # a file the GUI tests read the dialog's state from


class Live:
    """Runs the worker's calls on one background thread; a new pose replaces a pending one."""

    def __init__(self):
        self._cv = threading.Condition()
        self._jobs = {}         # kind -> (function, args, done)
        self._order = []
        self._stop = False
        self.busy = False
        self._undelivered = 0
        self._thread = threading.Thread(target=self._loop, name="posecore-live", daemon=True)
        self._thread.start()

    @property
    def idle(self) -> bool:
        """No job running, none waiting (and every result delivered)."""
        with self._cv:
            return not self.busy and not self._order and not self._undelivered

    def submit(self, kind, function, args, done):
        with self._cv:
            if kind == "rig":       # a new rig makes every pending pose stale
                self._jobs.clear()
                self._order.clear()
            if kind not in self._jobs:
                self._order.append(kind)
            self._jobs[kind] = (function, args, done)
            self._cv.notify()

    def close(self):
        """Stop after the running job; wait for it, serving the main loop (the job may need it)."""
        with self._cv:
            self._stop = True
            self._cv.notify()
        context = GLib.MainContext.default()
        while self._thread.is_alive():
            context.iteration(False)
            time.sleep(0.005)

    def _loop(self):
        while True:
            with self._cv:
                while not self._order and not self._stop:
                    self._cv.wait()
                if self._stop:
                    return
                kind = self._order.pop(0)
                function, args, done = self._jobs.pop(kind)
                self.busy = True
            try:
                result, error = function(*args), None
            except UserError as exc:
                result, error = None, str(exc)
            except Exception as exc:  # noqa: BLE001 - shown in the dialog, never a traceback
                result, error = None, f"posecore: error: {type(exc).__name__}: {exc}"
            with self._cv:
                self.busy = False
                self._undelivered += 1
            GLib.idle_add(self._deliver, done, result, error)

    def _deliver(self, done, result, error):
        if not self._stop:
            done(result, error)
        with self._cv:
            self._undelivered -= 1
        return False


class PoseDialog:
    def __init__(self, image, layer, paths, settings, session, info):
        """``session``: the run's :class:`session.Session`; ``info``: the worker's choices;
        ``settings``: the last run's (mode, fill, output, drag-mode, remembered, joints)."""
        self.image, self.layer, self.paths = image, layer, paths
        self.session, self.info = session, info
        self.settings = dict(settings)
        self.live = Live()          # the worker's calls
        self.scaler = Live()        # GEGL scaling the posed part to the preview, meanwhile
        self.rest_id, self.target = None, DRAG
        self.bones, self.joints = [], []
        self.rig_ready = False
        self.frames, self.frame_times, self.drag_started = 0, [], None
        self.timing = []        # per frame: worker s, scaling s, painting s, bytes, draft
        self.error = ""
        self._folded = False
        self._quiet = False
        self._build()

    # ------------------------------------------------------------------ widgets

    def _build(self):
        GimpUi.init("posecore_pose")
        d = self.dialog = GimpUi.Dialog(title="Pose", role="posecore-pose", modal=True)
        d.add_button("_Cancel", Gtk.ResponseType.CANCEL)
        self.ok = d.add_button("_OK", Gtk.ResponseType.OK)
        d.set_default_response(Gtk.ResponseType.OK)
        box = Gtk.Box(orientation=Gtk.Orientation.HORIZONTAL, spacing=12, border_width=12)
        d.get_content_area().pack_start(box, True, True, 0)

        frame = Gtk.Frame()
        self.preview = Preview(self._drag, self._released)
        frame.add(self.preview)
        box.pack_start(frame, True, True, 0)

        grid = Gtk.Grid(row_spacing=6, column_spacing=8)
        box.pack_start(grid, False, False, 0)
        self.rest_combo = self._combo(grid, 0, "_Rest bones:")
        self.target_combo = self._combo(grid, 1, "_Target pose:")
        self.drag_combo = self._choices(grid, 2, "_Drag joints:", DRAG_MODES,
                                        self.settings.get("drag-mode", "fk"))
        modes = [(m, m.capitalize()) for m in self.info["modes"]]
        self.mode_combo = self._choices(grid, 3, "_Mode:", modes, self.settings.get("mode"))
        fills = [(f, f) for f in self.info["fills"]]
        self.fill_combo = self._choices(grid, 4, "_Fill:", fills, self.settings.get("fill"))
        outputs = [("new-layers", "New layers (original kept, hidden)"),
                   ("in-place", "In place (replace the layer's pixels)")]
        self.output_combo = self._choices(grid, 5, "Out_put:", outputs, self.settings.get("output"))
        self.cage_check = Gtk.CheckButton.new_with_mnemonic("Show ca_ge")
        self.cage_check.set_active(True)
        self.cage_check.connect("toggled", self._cage_toggled)
        grid.attach(self.cage_check, 1, 6, 1, 1)
        reset = Gtk.Button.new_with_mnemonic("Re_set pose")
        reset.connect("clicked", lambda _b: self._target_changed(self.target_combo))
        grid.attach(reset, 1, 7, 1, 1)
        self.status = Gtk.Label(xalign=0, wrap=True, max_width_chars=44, selectable=True)
        grid.attach(self.status, 0, 8, 2, 1)

        self._fill_choosers()
        self.rest_combo.connect("changed", self._rest_changed)
        self.target_combo.connect("changed", self._target_changed)
        self.mode_combo.connect("changed", lambda _c: self._request_pose())
        d.connect("map-event", lambda *_: GLib.timeout_add(200, self._report))
        self._rest_changed(self.rest_combo, keep_target=True)

    def _combo(self, grid, row, label):
        text = Gtk.Label.new_with_mnemonic(label)
        text.set_xalign(1)
        combo = Gtk.ComboBoxText()
        text.set_mnemonic_widget(combo)
        grid.attach(text, 0, row, 1, 1)
        grid.attach(combo, 1, row, 1, 1)
        return combo

    def _choices(self, grid, row, label, items, active):
        combo = self._combo(grid, row, label)
        for key, text in items:
            combo.append(key, text)
        if not (active and combo.set_active_id(active)):
            combo.set_active(0)
        return combo

    def _fill_choosers(self):
        remembered = self.settings.get("remembered")
        choice = pathpick.preselect(self.paths, remembered)
        self.why = choice.why
        by_age = sorted(self.paths, key=lambda p: p.age)
        for p in by_age:
            self.rest_combo.append(str(p.ident), p.label())
        if choice.rest is not None:
            self.rest_combo.set_active_id(str(choice.rest))
        self._initial_target = choice.target
        self._initial_joints = self.settings.get("joints")

    def _target_entries(self):
        combo = self.target_combo
        self._quiet = True
        combo.remove_all()
        rest = self._rest()
        for p in sorted(self.paths, key=lambda p: p.age):
            if rest is None or p.ident != rest.ident:
                combo.append(str(p.ident), p.label())
        if rest is not None and len(rest.strokes) > 1:
            combo.append(SECOND_STROKE, f"Second stroke of {rest.name!r}")
        combo.append(DRAG, "Drag the joints on the preview")
        self._quiet = False

    # ------------------------------------------------------------------ choices

    def _rest(self):
        ident = self.rest_combo.get_active_id()
        return next((p for p in self.paths if str(p.ident) == ident), None)

    def _target_choice(self):
        tid = self.target_combo.get_active_id()
        if tid in (None, DRAG):
            return DRAG
        return SECOND_STROKE if tid == SECOND_STROKE else int(tid)

    def _rest_changed(self, _combo, keep_target=False):
        if not keep_target:
            self.why = "the paths you chose"
        current = self.target_combo.get_active_id()
        self._target_entries()
        want = self._initial_target if keep_target else current
        target = str(want) if want is not None else DRAG
        if not self.target_combo.set_active_id(target):
            self.target_combo.set_active_id(DRAG)
        rest = self._rest()
        self.rest_id = rest.ident if rest else None
        self.rig_ready = False
        self.preview.rest_cage = self.preview.cage = []
        self.preview.posed = None
        try:
            self.bones, _ = pathpick.chains(self.paths, self.rest_id, DRAG)
        except UserError as exc:
            self.bones = []
            self._target_changed(self.target_combo, error=str(exc))
            return
        self._frame()
        self.live.submit("rig", self.session.rig, (list(self.bones),), self._rigged)
        joints = self._initial_joints if keep_target and self._initial_target == DRAG else None
        self._target_changed(self.target_combo, joints=joints)

    def _target_changed(self, _combo, joints=None, error=None):
        if self._quiet:
            return
        if _combo is not None and joints is None and error is None and self.dialog.get_mapped():
            self.why = "the paths you chose"
        self.target = self._target_choice()
        if error is None:
            try:
                dragged = joints if joints and len(joints) == len(self.bones) else None
                _, self.joints = pathpick.chains(self.paths, self.rest_id, self.target, dragged)
            except UserError as exc:
                error = str(exc)
        if error:
            self.joints = list(self.bones)
        self._set_error(error or "")
        self.preview.rest, self.preview.joints = list(self.bones), [tuple(j) for j in self.joints]
        self.preview.queue_draw()
        self._request_pose()

    def _frame(self):
        """Show the selection, the rest bones and the target with room around them."""
        sel = self.session.part_rect
        xs = [p[0] for p in self.bones] + [sel.x, sel.x + sel.w]
        ys = [p[1] for p in self.bones] + [sel.y, sel.y + sel.h]
        for p in (self.joints or []):
            xs.append(p[0])
            ys.append(p[1])
        x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
        m = max(24.0, 0.3 * max(x1 - x0, y1 - y0))
        ix, iy, iw, ih = 0, 0, self.image.get_width(), self.image.get_height()
        x0, y0, x1, y1 = x0 - m, y0 - m, x1 + m, y1 + m
        # as wide as the preview's shape allows, so the picture fills it
        pw = max(self.preview.get_allocated_width(), self.preview.get_size_request()[0])
        ph = max(self.preview.get_allocated_height(), self.preview.get_size_request()[1])
        w, h = x1 - x0, y1 - y0
        if w / h < pw / ph:
            grow = (h * pw / ph - w) / 2
            x0, x1 = x0 - grow, x1 + grow
        else:
            grow = (w * ph / pw - h) / 2
            y0, y1 = y0 - grow, y1 + grow
        x0, y0 = max(ix, int(x0)), max(iy, int(y0))
        x1, y1 = min(ix + iw, int(x1) + 1), min(iy + ih, int(y1) + 1)
        view = (x0, y0, max(1, x1 - x0), max(1, y1 - y0))
        layer = self.layer
        self.preview.frame(Canvas(view, layer.get_buffer(), self.image.get_selection().get_buffer(),
                                  layer.get_offsets()[1:], self.session.babl))

    # ------------------------------------------------------------------ worker results

    def _rigged(self, result, error):
        if error:
            self._set_error(error)
            return False
        self.rig_ready = True
        self.preview.rest_cage = result["cage"]
        self._request_pose()
        return False

    def _request_pose(self, draft=False):
        if not self.rig_ready or self.error:
            return
        args = (list(self.joints), self.mode_combo.get_active_id(), draft, self.preview.canvas,
                self.preview.scale)
        self.live.submit("pose", self._render, args, self._posed)

    def _render(self, joints, mode, draft, canvas, scale):
        """(worker thread) the worker's frame; the layer without the part goes into the canvas."""
        t0 = time.perf_counter()
        result = self.session.preview(joints, mode, draft)
        base = None
        if canvas is not None and result["base_rect"] is not None and result["base_pixels"]:
            base = canvas.update(result["base_rect"], result["base_pixels"], scale)
        result.update(base=base, canvas=canvas, scale=scale, worker=time.perf_counter() - t0)
        return result

    def _scale_part(self, result):
        """(scaler thread) the posed part scaled to the preview, while the worker renders on."""
        t0 = time.perf_counter()
        if result["canvas"] is not None and result["rect"] is not None and result["pixels"]:
            result["part"] = result["canvas"].overlay(result["rect"], result["pixels"], result["scale"])
        result["scaling"] = time.perf_counter() - t0
        return result

    def _posed(self, result, error):
        if error:
            self._set_error(error)
            return False
        self.preview.cage = result["cage"]
        if result["base"] is not None:
            self.preview.show_base(result["canvas"], result["scale"], result["base"])
        result["part"] = None
        self.scaler.submit("part", self._scale_part, (result,), self._show_part)
        return False

    def _show_part(self, result, error):
        if error:
            self._set_error(error)
            return False
        self.frames += 1
        self.frame_times.append(time.monotonic())
        t0 = time.perf_counter()
        self.preview.show_part(result["canvas"], result["scale"], result["part"])
        self.timing.append((result["worker"], result["scaling"], time.perf_counter() - t0,
                            len(result["pixels"]) + len(result["base_pixels"]), result["draft"]))
        if result.get("folded"):
            self.status.set_text("The pose folds the part over itself: the part nearer the tip "
                                 "shows on top.")
            self._folded = True
        elif self._folded:
            self.status.set_text(self.why or "")
            self._folded = False
        return False

    def _set_error(self, message):
        self.error = message
        self.ok.set_sensitive(not message)
        if message:
            self.status.set_markup(f"<span foreground='#d33'>{GLib.markup_escape_text(message)}</span>")
        else:
            self.status.set_text(self.why or "")

    # ------------------------------------------------------------------ preview callbacks

    def _drag(self, k, point, ik):
        if not self.joints:
            return
        mode = "ik" if ik else self.drag_combo.get_active_id()
        if self.drag_started is None:
            self.drag_started = (time.monotonic(), self.frames)
        self.joints = chain.drag(self.joints, k, point, mode)
        if self.target != DRAG:
            self._quiet = True
            self.target_combo.set_active_id(DRAG)
            self._quiet = False
            self.target = DRAG
        self.preview.joints = [tuple(j) for j in self.joints]
        self.preview.queue_draw()
        self._request_pose(draft=True)

    def _released(self):
        if self.drag_started is not None:
            t0, f0 = self.drag_started
            seconds = time.monotonic() - t0
            rate = (self.frames - f0) / seconds if seconds > 0 else 0.0
            self.last_rate = (self.frames - f0, seconds, rate)
            self.status.set_text(f"Preview: {rate:.1f} updates/s while dragging.")
            self.drag_started = None
        self._request_pose()        # the full frame where the mouse let go
        self._report()

    def _cage_toggled(self, check):
        self.preview.show_cage = check.get_active()
        self.preview.queue_draw()

    # ------------------------------------------------------------------ test hook

    def _report(self):
        """Write the dialog's state for the GUI tests (only when POSECORE_GIMP_TEST_STATE is set)."""
        path = os.environ.get(TEST_STATE)
        if not path:
            return False
        def entries(combo):
            model = combo.get_model()
            return [row[0] for row in model] if model is not None else []
        win = self.preview.get_window()
        origin = win.get_origin()[1:] if win is not None else (0, 0)
        sx, sy, sw, sh = self.preview.screen_rect() if self.preview.view else (0, 0, 0, 0)
        state = {
            "rest_choices": entries(self.rest_combo), "rest_active": self._active_text(self.rest_combo),
            "target_choices": entries(self.target_combo),
            "target_active": self._active_text(self.target_combo),
            "bones": self.bones, "joints": [list(j) for j in self.joints],
            "mode": self.mode_combo.get_active_id(), "fill": self.fill_combo.get_active_id(),
            "output": self.output_combo.get_active_id(), "drag_mode": self.drag_combo.get_active_id(),
            "rig_ready": self.rig_ready, "frames": self.frames, "busy": not (self.live.idle and self.scaler.idle),
            "last_rate": getattr(self, "last_rate", None), "error": self.error, "why": self.why,
            "timing": self.timing[-20:], "reads": self.session.reads,
            "mnemonics": self._mnemonics(self.dialog),
            "preview": {"origin": list(origin), "view": list(self.preview.view or ()),
                        "scale": self.preview.scale, "area": [sx, sy, sw, sh],
                        "offset": list(self.preview.origin)},
        }
        tmp = path + ".tmp"
        with open(tmp, "w", encoding="utf-8") as f:
            json.dump(state, f)
        os.replace(tmp, path)
        return False

    @classmethod
    def _mnemonics(cls, widget):
        """Every label with a mnemonic (``_X``) in the dialog, for the tests."""
        found = []
        if isinstance(widget, Gtk.Label) and widget.get_use_underline() and "_" in widget.get_label():
            found.append(widget.get_label())
        if isinstance(widget, Gtk.Container):
            for child in widget.get_children():
                found += cls._mnemonics(child)
        return found

    @staticmethod
    def _active_text(combo):
        it = combo.get_active_iter()
        return combo.get_model()[it][0] if it is not None else None

    # ------------------------------------------------------------------ run

    def run(self):
        """Show the dialog; the chosen settings, or None when cancelled."""
        self.dialog.show_all()
        self._report_timer = GLib.timeout_add(250, lambda: (self._report(), True)[1])
        response = self.dialog.run()
        GLib.source_remove(self._report_timer)
        self._report()
        out = None
        if response == Gtk.ResponseType.OK and not self.error:
            rest = self._rest()
            target_name = self.target if self.target in (DRAG, SECOND_STROKE) else \
                next(p.name for p in self.paths if p.ident == self.target)
            out = {"rest": self.rest_id, "target": self.target, "joints": [list(j) for j in self.joints],
                   "bones": [list(b) for b in self.bones],
                   "mode": self.mode_combo.get_active_id(), "fill": self.fill_combo.get_active_id(),
                   "output": self.output_combo.get_active_id(),
                   "drag-mode": self.drag_combo.get_active_id(),
                   "rest-name": rest.name if rest else "", "target-name": target_name}
        self.live.close()
        self.scaler.close()
        self.dialog.destroy()
        return out
