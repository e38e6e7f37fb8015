"""The "Pose" docker: the controls (parts, modes, fill, Apply) over a :class:`~.posing.Posing`.

The posing itself happens on Krita's canvas (:mod:`.overlay`); the docker holds the buttons, the
parts list, a progress bar and a message area of fixed size, so nothing moves when a message
or the progress appears.  A timer collects the worker's results, follows undo and redo of an
Apply, keeps the overlay on the active view and saves the rig into the document when it changed.
"""
from __future__ import annotations

from .errors import UserError
from .qt import (QButtonGroup, QCheckBox, QComboBox, QHBoxLayout, QLabel, QListWidget, QProgressBar,
                 QPushButton, QRadioButton, QTimer, QVBoxLayout, QWidget)

TITLE = "Pose"
HELP = ("Select a body part with any Krita selection tool and press 'Use selection'. Click its "
        "joints on the canvas, root first, press 'Rig', drag the joints, press 'Apply'.")
DRAG_MODES = (("fk", "FK", "Rotate the bone about its parent joint, carrying the rest of the chain"),
              ("ik", "IK", "Move the joint by 2-bone IK (or hold Shift while dragging)"),
              ("free", "Free", "Move only this joint"))


class PosePanel(QWidget):
    def __init__(self, parent=None, service=None):
        super().__init__(parent)
        from .posing import Posing
        from .service import Service
        self.service = service or Service()
        self.posing = Posing(self.service)
        self.overlay = None
        self._fills_known = False
        root = QVBoxLayout(self)
        root.setContentsMargins(4, 4, 4, 4)

        row = QHBoxLayout()
        self.use_button = self._button(row, "Use selection", self.use_selection,
                                       "Start a part from Krita's selection on the active layer")
        self.rig_button = self._button(row, "Rig", lambda: self.posing.rig_part(),
                                       "Build the cage and weights from the joints")
        self._button(row, "Undo joint", lambda: self.posing.rig.undo_joint())
        self._button(row, "Reset joints", lambda: self.posing.reset_joints())
        root.addLayout(row)

        row = QHBoxLayout()
        row.addWidget(QLabel("Drag:"))
        self.drag_group = QButtonGroup(self)
        for i, (mode, label, tip) in enumerate(DRAG_MODES):
            b = QRadioButton(label)
            b.setToolTip(tip)
            b.setChecked(mode == "fk")
            b.toggled.connect(self._guard(lambda on, m=mode: on and setattr(self.posing.rig, "drag_mode", m)))
            self.drag_group.addButton(b, i)
            row.addWidget(b)
        self.translate_box = QCheckBox("Translate")
        self.translate_box.setToolTip("Bones move without rotating the part (else: natural)")
        self.translate_box.toggled.connect(self._guard(self._set_mode))
        row.addWidget(self.translate_box)
        row.addStretch(1)
        root.addLayout(row)

        row = QHBoxLayout()
        self.parts_list = QListWidget()
        self.parts_list.setFixedHeight(72)
        self.parts_list.currentRowChanged.connect(self._guard(self._pick_part))
        row.addWidget(self.parts_list, 1)
        col = QVBoxLayout()
        self._button(col, "Up", lambda: self._move(-1), "Raise the part (z-order)")
        self._button(col, "Down", lambda: self._move(+1), "Lower the part (z-order)")
        self._button(col, "Remove", self._remove)
        row.addLayout(col)
        root.addLayout(row)

        row = QHBoxLayout()
        row.addWidget(QLabel("Fill:"))
        self.fill_box = QComboBox()
        self.fill_box.currentTextChanged.connect(self._guard(lambda t: t and setattr(self.posing.rig, "fill", t)))
        row.addWidget(self.fill_box, 1)
        self._button(row, "Reset pose", lambda: self.posing.reset_pose())
        self.apply_button = self._button(row, "Apply", lambda: self.posing.apply(),
                                         "Render the pose into new layers (one undo step)")
        self.revert_button = self._button(row, "Revert", lambda: self.posing.revert(),
                                          "Remove the last Apply's layers and show the source again")
        root.addLayout(row)

        row = QHBoxLayout()
        row.addWidget(QLabel("Timeline:"))
        self._button(row, "Set key", lambda: self.posing.set_key(),
                     "Keep the parts' pose at the current frame of Krita's timeline")
        self._button(row, "Clear keys", lambda: self.posing.clear_keys())
        self.animate_button = self._button(row, "Animate", lambda: self.posing.animate(),
                                           "Render the keyed poses into an animated paint layer")
        row.addStretch(1)
        root.addLayout(row)

        self.progress = QProgressBar()
        self.progress.setRange(0, 1000)
        self.progress.setTextVisible(True)
        self.progress.setFormat("")
        root.addWidget(self.progress)
        self.info = QLabel(HELP)
        self.info.setWordWrap(True)
        self.info.setFixedHeight(self.info.fontMetrics().lineSpacing() * 5 + 6)
        root.addWidget(self.info)
        root.addStretch(1)

        self._seen = -1
        self._sub = None  # the view's sub-window the overlay was put on
        self.posing.jobs.on_done = self.tick  # a finished preview is painted at once
        self.timer = QTimer(self)
        self.timer.setInterval(30)
        self.timer.timeout.connect(self.tick)
        self.timer.start()

    # ------------------------------------------------------------------ helpers
    def _button(self, layout, text, slot, tip=""):
        b = QPushButton(text)
        if tip:
            b.setToolTip(tip)
        b.clicked.connect(lambda _=False: self._guard(slot)())
        layout.addWidget(b)
        return b

    def _guard(self, fn):
        def run(*args):
            try:
                fn(*args)
            except UserError as exc:
                self.posing.say(str(exc))
            except Exception as exc:  # never a traceback in the user's face
                self.posing.say(f"posecore: {_one_line(exc)}")
            self.refresh()
        return run

    def _set_mode(self, on):
        part = self.posing.rig.part
        if part is not None and part.mode != ("translate" if on else "natural"):
            part.mode = "translate" if on else "natural"
            self.posing.request_preview()

    def _pick_part(self, row):
        if 0 <= row < len(self.posing.rig.parts):
            self.posing.rig.active = row
            self.posing.changed()

    def _move(self, delta):
        rig = self.posing.rig
        rig.move_part(rig.active, delta)
        self.posing.request_preview()

    def _remove(self):
        rig = self.posing.rig
        if rig.part is not None:
            rig.remove_part(rig.active)
            self.posing.request_preview()

    # ------------------------------------------------------------------ actions
    def use_selection(self):
        from krita import Krita
        self.posing.use_selection(Krita.instance().activeDocument())
        self._follow_view()

    def press(self, x, y, radius):
        self._guard(lambda: self.posing.press(x, y, radius))()

    def drag(self, x, y, ik=False):
        """A mouse move while dragging: the newest pose to the worker (a waiting request is
        replaced), the joints redrawn - the docker's widgets are left alone (50 moves a second)."""
        try:
            if self.overlay is not None:
                self.posing.view_step = self.overlay.step()
            self.posing.drag(x, y, ik)
        except UserError as exc:
            self.posing.say(str(exc))
        except Exception as exc:  # never a traceback in the user's face
            self.posing.say(f"posecore: {_one_line(exc)}")
        if self.overlay is not None:
            self.overlay.update_frame()

    def release(self):
        self._guard(self.posing.release)()

    def attach(self, doc):
        self.posing.attach(doc)
        self._follow_view()
        self.refresh()

    # ------------------------------------------------------------------ refreshing
    def _follow_view(self):
        """Keep the overlay on the active view's canvas (when it shows this document)."""
        from krita import Krita
        from .overlay import CanvasOverlay, canvas_widget
        window = Krita.instance().activeWindow()
        view = window.activeView() if window is not None else None
        sub = _active_sub(window)
        if view is not None and self.overlay is not None and sub is not None and self._sub == (sub, self.posing.doc) \
                and self.overlay.parentWidget().isVisible():
            return  # the same view (finding Krita's canvas widget costs ~5 ms: not every tick)
        widget = canvas_widget(window) if view is not None else None
        self._sub = (sub, self.posing.doc)
        same = view is not None and self.posing.doc is not None and _same_doc(view.document(), self.posing.doc)
        if self.overlay is not None and (not same or self.overlay.parentWidget() is not widget):
            self.overlay.detach()
            self.overlay = None
        if self.overlay is None and same and widget is not None:
            self.overlay = CanvasOverlay(self, widget, view)

    def tick(self):
        try:
            posing = self.posing
            if not self._fills_known and self.service.ready.is_set():
                self._fills_known = True
                self._fill_choices()
            changed = posing.tick()
            self._follow_view()
            if self.overlay is not None:
                frame = self.overlay.take_frame()
                if self.overlay.view_changed() or changed:
                    self.overlay.update()
                elif frame:
                    self.overlay.update_frame()
            if changed or posing.revision != self._seen:
                self.refresh()
                posing.persist()
        except Exception as exc:  # never a traceback in the user's face
            self.posing.say(f"posecore: {_one_line(exc)}")

    def _fill_choices(self):
        info = self.service.info
        if not info:
            return self.posing.say(f"posecore cannot run: {self.service.error}")
        self.fill_box.blockSignals(True)
        self.fill_box.clear()
        self.fill_box.addItems(info.get("fills", []))
        self.fill_box.setCurrentText(self.posing.rig.fill or info.get("default_fill", ""))
        self.fill_box.blockSignals(False)

    def refresh(self):
        posing, rig = self.posing, self.posing.rig
        self._seen = posing.revision
        self.parts_list.blockSignals(True)
        self.parts_list.clear()
        for p in rig.parts:
            state = {"placing": f"{len(p.bones)} joints", "building": "computing…",
                     "ready": p.mode, "error": "error"}[p.status]
            if p.keys:
                state += f", {len(p.keys)} key(s)"
            self.parts_list.addItem(f"{p.name} — {state}")
        if 0 <= rig.active < len(rig.parts):
            self.parts_list.setCurrentRow(rig.active)
        self.parts_list.blockSignals(False)
        part = rig.part
        self.translate_box.blockSignals(True)
        self.translate_box.setChecked(bool(part and part.mode == "translate"))
        self.translate_box.blockSignals(False)
        if rig.fill and self.fill_box.currentText() != rig.fill:
            self.fill_box.setCurrentText(rig.fill)
        applying = posing.jobs.busy("apply")
        if posing.progress is not None:
            frac, text = posing.progress
            self.progress.setValue(int(1000 * min(max(frac, 0.0), 1.0)))
            self.progress.setFormat(f"{text} %p%" if text else "%p%")
        elif posing.jobs.busy("rig"):
            self.progress.setValue(0)
            self.progress.setFormat("computing the weights…")
        else:
            self.progress.setValue(0)
            self.progress.setFormat("")
        self.rig_button.setEnabled(bool(part and part.status in ("placing", "error") and len(part.bones) >= 2))
        self.apply_button.setEnabled(not applying and any(p.ready for p in rig.parts))
        self.animate_button.setEnabled(not applying and any(len(p.keys) >= 2 for p in rig.parts if p.ready))
        self.revert_button.setEnabled(not applying and posing.result is not None and posing.result.present)
        self.info.setText(posing.message or (self.service.error and f"posecore cannot run: {self.service.error}")
                          or HELP)
        if self.overlay is not None:
            self.overlay.sync_input()
            self.overlay.update()

    def shutdown(self):
        self.timer.stop()
        try:
            self.posing.persist()
        except Exception:
            pass
        self.posing.close()
        self.service.close()


def _active_sub(window):
    """The active view's QMdiSubWindow (the same Python object while the view stays)."""
    from .overlay import mdi_area
    mdi = mdi_area(window)
    return mdi.activeSubWindow() if mdi is not None else None


def _same_doc(a, b) -> bool:
    """Krita hands out a new wrapper per call: compare the documents, not the wrappers."""
    if a is None or b is None:
        return a is b
    try:
        return bool(a == b)
    except Exception:
        return a is b


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def make_docker_class():
    """The DockWidget class (needs Krita's ``krita`` module)."""
    from krita import DockWidget, Krita

    class PoseDocker(DockWidget):
        def __init__(self):
            super().__init__()
            self.setWindowTitle(TITLE)
            self.panel = PosePanel(self)
            self.setWidget(self.panel)
            Krita.instance().notifier().applicationClosing.connect(self.panel.shutdown)

        def canvasChanged(self, canvas):
            try:
                doc = Krita.instance().activeDocument()
                if not _same_doc(doc, self.panel.posing.doc):
                    self.panel.attach(doc)
            except Exception as exc:
                self.panel.posing.say(f"posecore: {_one_line(exc)}")

    return PoseDocker
