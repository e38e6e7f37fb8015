"""The "Pose" docker: Qt widgets over a :class:`~.controller.Controller`.

:class:`PosePanel` is the whole docker content (a plain QWidget, so it can be
shown or grabbed on its own); :class:`PoseDocker` is the Krita DockWidget
that holds it and follows the active document.
"""
from __future__ import annotations

from . import env
from .errors import UserError
from .qt import (QCheckBox, QComboBox, QHBoxLayout, QLabel, QListWidget, QProgressBar,
                 QPushButton, QTimer, QVBoxLayout, QWidget, QButtonGroup, QRadioButton)

TITLE = "Pose"
kritadoc = None  # imported once posecore is known to load (it needs numpy)


class PosePanel(QWidget):
    def __init__(self, parent=None, status: env.Status | None = None):
        super().__init__(parent)
        self.status = status or env.load()
        self.controller: Controller | None = None
        self.document = None
        self.node = None
        self._apply_future = None
        self._last_saved = -1
        root = QVBoxLayout(self)
        root.setContentsMargins(4, 4, 4, 4)
        self.info = QLabel()
        self.info.setWordWrap(True)
        if not self.status.ok:
            self.info.setText(self.status.message)
            root.addWidget(self.info)
            root.addStretch(1)
            self.canvas = None
            return
        # only now that posecore loaded: these need numpy
        global kritadoc
        from . import kritadoc
        from .canvas import PoseCanvas
        from .controller import Controller
        self.controller = Controller(self.status.posecore)

        row = QHBoxLayout()
        self.use_button = self._button(row, "Use selection", self.use_selection,
                                       "Start a part from Krita's selection on the active layer")
        self.rig_button = self._button(row, "Rig", self.rig, "Build the cage and weights from the joints")
        self._button(row, "Undo joint", self._guard(lambda: self.controller.undo_joint()))
        self._button(row, "Reset joints", self._guard(lambda: self.controller.reset_joints()))
        root.addLayout(row)

        self.canvas = PoseCanvas(self)
        root.addWidget(self.canvas, 1)

        row = QHBoxLayout()
        row.addWidget(QLabel("Drag:"))
        self.drag_group = QButtonGroup(self)
        for i, (mode, label, tip) in enumerate((
                ("fk", "FK", "Rotate the bone about its parent joint, carrying the rest of the chain"),
                ("ik", "IK", "Move the joint by 2-bone IK (or hold Shift while dragging)"),
                ("free", "Free", "Move only this joint"))):
            b = QRadioButton(label)
            b.setToolTip(tip)
            b.setChecked(mode == "fk")
            b.toggled.connect(self._guard(lambda on, m=mode: on and self.controller.set_drag_mode(m)))
            self.drag_group.addButton(b, i)
            row.addWidget(b)
        self.translate_box = QCheckBox("Translate")
        self.translate_box.setToolTip("Mode translate: bones move without rotating the part (else natural)")
        self.translate_box.toggled.connect(self._guard(
            lambda on: self.controller.part and self.controller.set_mode("translate" if on else "natural")))
        row.addWidget(self.translate_box)
        row.addStretch(1)
        root.addLayout(row)

        row = QHBoxLayout()
        self.parts_list = QListWidget()
        self.parts_list.setMaximumHeight(80)
        self.parts_list.currentRowChanged.connect(self._guard(self._pick_part))
        row.addWidget(self.parts_list, 1)
        col = QVBoxLayout()
        self._button(col, "Up", self._guard(lambda: self._move(-1)), "Raise the part (z-order)")
        self._button(col, "Down", self._guard(lambda: self._move(+1)), "Lower the part (z-order)")
        self._button(col, "Remove", self._guard(self._remove))
        row.addLayout(col)
        root.addLayout(row)

        row = QHBoxLayout()
        row.addWidget(QLabel("Fill:"))
        self.fill_box = QComboBox()
        self.fill_box.currentTextChanged.connect(self._guard(lambda t: t and self.controller.set_fill(t)))
        row.addWidget(self.fill_box, 1)
        self._button(row, "Reset pose", self._guard(lambda: self.controller.reset_pose()))
        self.apply_button = self._button(row, "Apply", self.apply, "Render the pose into new layers")
        self.revert_button = self._button(row, "Revert", self._guard(self._revert),
                                          "Remove the layers of the last Apply and show the source again")
        root.addLayout(row)

        self.progress = QProgressBar()
        self.progress.setVisible(False)
        root.addWidget(self.progress)
        root.addWidget(self.info)
        self._fill_strategies()

        self.timer = QTimer(self)
        self.timer.setInterval(40)
        self.timer.timeout.connect(self.tick)
        self.timer.start()
        self.refresh()

    # ---------------------------------------------------------------- helpers
    def _button(self, layout, text, slot, tip=""):
        b = QPushButton(text)
        if tip:
            b.setToolTip(tip)
        b.clicked.connect(lambda _=False: slot())
        layout.addWidget(b)
        return b

    def _guard(self, fn):
        def run(*args):
            try:
                fn(*args)
            except UserError as exc:
                self.say(str(exc))
            except Exception as exc:  # never a traceback in the user's face
                self.say(f"posecore: {_one_line(exc)}")
            self.refresh()
        return run

    def say(self, text: str) -> None:
        if self.controller is not None:
            self.controller.message = text
        self.info.setText(text)

    def empty_text(self) -> str:
        return ("Select a body part with any Krita selection tool, then press 'Use selection'.\n"
                "Click its joints root first, press 'Rig', drag the joints, press 'Apply'.")

    def _fill_strategies(self):
        try:
            names = self.controller.fill_strategies()
        except Exception as exc:
            self.say(f"posecore: {_one_line(exc)}")
            names = ["auto"]
        self.fill_box.blockSignals(True)
        self.fill_box.clear()
        self.fill_box.addItems(names)
        if self.controller.fill in names:
            self.fill_box.setCurrentText(self.controller.fill)
        self.fill_box.blockSignals(False)

    # ------------------------------------------------------------- documents
    def attach(self, document, node=None) -> None:
        """Follow ``document`` (a Krita Document); ``node`` defaults to its active layer."""
        if self.controller is None:
            return
        self._save()
        self.document = document
        self.node = None
        if document is None:
            self.controller.pixels = None
            self.refresh()
            return
        node = node or document.activeNode()
        try:
            self._load_source(node)
        except UserError as exc:
            self.say(str(exc))
        saved = kritadoc.load_rig(document)
        if saved and self.controller.pixels is not None and saved.get("layer_id") in ("", self.controller.layer_id):
            try:
                self.controller.load_json(saved)
                self.say(f"Restored the rig of {len(self.controller.parts)} part(s).")
            except UserError as exc:
                self.say(f"saved rig not restored: {exc}")
        self._fill_strategies()
        self.refresh()

    def _load_source(self, node) -> None:
        pixels = kritadoc.read_layer(self.document, node)
        self.node = node
        self.controller.set_source(pixels, node.name(), kritadoc.node_id(node))
        if self.canvas:
            self.canvas.source_changed()

    def _save(self) -> None:
        c = self.controller
        if c is None or self.document is None or c.pixels is None:
            return
        if c.revision == self._last_saved:
            return
        data = c.to_json()
        try:
            kritadoc.save_rig(self.document, data)
        except Exception as exc:
            self.say(f"the rig could not be saved in the document: {_one_line(exc)}")
        self._last_saved = c.revision

    # --------------------------------------------------------------- actions
    def use_selection(self) -> None:
        self._guard(self._use_selection)()

    def _use_selection(self):
        from krita import Krita
        doc = self.document or Krita.instance().activeDocument()
        if doc is None:
            raise UserError("open an image first")
        if not _same_doc(doc, self.document):
            self.attach(doc)
        node = doc.activeNode() or self.node
        if self.node is None or (node is not None and kritadoc.node_id(node) != self.controller.layer_id):
            kritadoc.check_layer(node)
            if self.controller.parts and self.node is not None:
                self.say("The active layer changed: the rig now follows it.")
            self._load_source(node)
        cov = kritadoc.read_selection(doc)
        if cov is None:
            raise UserError("nothing is selected: select the body part with a Krita selection tool first")
        self.controller.use_selection(cov)
        self.canvas.source_changed()

    def rig(self) -> None:
        self._guard(lambda: self.controller.rig())()

    def press(self, x, y, radius) -> None:
        c = self.controller
        part = c.part
        if part is None:
            return self.say("Select a body part in Krita and press 'Use selection' first.")
        if part.status == "placing":
            return self._guard(lambda: c.add_joint(x, y))()
        if part.ready:
            k = c.hit(x, y, radius)
            if k is not None:
                c.begin_drag(k)
        elif part.status == "building":
            self.say("Still computing the weights…")

    def drag(self, x, y, ik=False) -> None:
        self._guard(lambda: self.controller.drag_to(x, y, ik=ik))()

    def release(self) -> None:
        c = self.controller
        if c is not None and c.dragging:
            c.end_drag()
            self._save()

    def apply(self, wait: bool = False):
        """Start Apply; with ``wait`` block until the layers are in the document (tests)."""
        self._guard(self._apply)()
        if wait and self._apply_future is not None:
            try:
                self._apply_future.result(1800)
            except Exception:
                pass
            self.tick()
        return self.controller.applied_ids if self.controller else []

    def _apply(self):
        c = self.controller
        if self.document is None or self.node is None:
            raise UserError("no layer: press 'Use selection' on the layer that holds the character")
        if self._apply_future is not None:
            raise UserError("Apply is already running")
        c.spec()  # validation errors now, not in the worker
        self._apply_future = c.apply_async()
        self.progress.setVisible(True)
        self.progress.setRange(0, 0)
        self.say("Applying…")

    def revert(self) -> None:
        self._guard(self._revert)()

    def _revert(self):
        c = self.controller
        if self.document is None or self.node is None or not c.applied_ids:
            raise UserError("nothing to revert: Apply first")
        n = kritadoc.revert(self.document, self.node, c.applied_ids)
        c.applied_ids = []
        c.revision += 1
        self._save()
        self.say(f"Reverted: removed {n} layer(s), '{self.node.name()}' is visible again. The rig is kept.")

    def _finish_apply(self, fut):
        self._apply_future = None
        self.progress.setVisible(False)
        c = self.controller
        try:
            composition = fut.result()
        except Exception as exc:
            return self.say(f"Apply failed: {_one_line(exc)}")
        try:
            ids = kritadoc.write_result(self.document, self.node, composition, c.applied_ids)
        except UserError as exc:
            return self.say(str(exc))
        c.applied_ids = ids
        c.revision += 1
        self._save()
        self.say(f"Applied: {len(ids)} new layer(s) above '{self.node.name()}', which is now hidden. "
                 "Delete them (or undo) to go back.")

    # ------------------------------------------------------------ refreshing
    def tick(self) -> None:
        c = self.controller
        if c is None:
            return
        try:
            changed = c.poll()
        except Exception as exc:
            changed = True
            self.say(f"posecore: {_one_line(exc)}")
        fut = self._apply_future
        if fut is not None:
            prog = c.progress
            if prog and prog[0] >= 0:
                self.progress.setRange(0, 1000)
                self.progress.setValue(int(1000 * min(max(prog[0], 0.0), 1.0)))
                if prog[1]:
                    self.progress.setFormat(f"{prog[1]} %p%")
            if fut.done():
                try:
                    self._finish_apply(fut)
                except Exception as exc:  # never a traceback in the user's face
                    self._apply_future = None
                    self.progress.setVisible(False)
                    self.say(f"Apply failed: {_one_line(exc)}")
                changed = True
        if changed:
            self._save()
            self.refresh()

    def refresh(self) -> None:
        c = self.controller
        if c is None:
            return
        self.parts_list.blockSignals(True)
        self.parts_list.clear()
        for p in c.parts:
            state = {"placing": f"{len(p.bones)} joints", "building": "computing…",
                     "ready": p.mode, "error": "error"}[p.status]
            self.parts_list.addItem(f"{p.name} — {state}")
        if 0 <= c.active < len(c.parts):
            self.parts_list.setCurrentRow(c.active)
        self.parts_list.blockSignals(False)
        part = c.part
        self.translate_box.blockSignals(True)
        self.translate_box.setChecked(bool(part and part.mode == "translate"))
        self.translate_box.blockSignals(False)
        building = any(p.status == "building" for p in c.parts)
        if self._apply_future is None:
            self.progress.setVisible(building)
            if building:
                self.progress.setRange(0, 0)
        self.rig_button.setEnabled(bool(part and part.status in ("placing", "error") and len(part.bones) >= 2))
        self.apply_button.setEnabled(self._apply_future is None and any(p.ready for p in c.parts))
        self.revert_button.setEnabled(self._apply_future is None and bool(c.applied_ids))
        self.info.setText(c.message or self.empty_text())
        if self.canvas:
            self.canvas.update()

    def _pick_part(self, row):
        if row >= 0:
            self.controller.select_part(row)

    def _move(self, delta):
        self.controller.move_part(self.controller.active, delta)

    def _remove(self):
        if self.controller.part is not None:
            self.controller.remove_part(self.controller.active)

    def closeEvent(self, event):
        self._save()
        super().closeEvent(event)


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
    from krita import DockWidget

    class PoseDocker(DockWidget):
        def __init__(self):
            super().__init__()
            self.setWindowTitle(TITLE)
            self.panel = PosePanel(self)
            self.setWidget(self.panel)

        def canvasChanged(self, canvas):
            try:
                from krita import Krita
                doc = Krita.instance().activeDocument()
                if not _same_doc(doc, self.panel.document):
                    self.panel.attach(doc)
            except Exception as exc:
                self.panel.say(f"posecore: {_one_line(exc)}")

        def closeEvent(self, event):
            self.panel._save()
            super().closeEvent(event)

    return PoseDocker
