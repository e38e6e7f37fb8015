"""The Pose docker in the real Krita GUI (``krita``, not kritarunner) under Xvfb, driven by xdotool.

A user's session, step by step: the arm of the sample selected, its joints clicked on Krita's
canvas, Rig, a drag (the live result on the canvas), Apply, Ctrl+Z, redo, Revert, re-apply, save
as .kra, quit, reopen.  At each step the layers, the pixels of Krita's projection and a
screenshot (``artifacts/krita/gui-*.png``) are kept; Krita's own Python never imports numpy,
scipy, numba or OpenImageIO.  The live preview rate while dragging is measured and written to
``artifacts/krita/gui-rates.json`` (reported, never asserted).
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from krita_gui_harness import KRITA, XDOTOOL, XVFB, KritaGUI
from krita_harness import ARTIFACTS, REPO

pytestmark = [pytest.mark.krita, pytest.mark.slow]

SAMPLE = REPO / "posecore" / "samples" / "kid_01.png"
SPEC = json.loads((REPO / "posecore" / "samples" / "kid_01.pose.json").read_text())
ARM = SPEC["parts"][0]
HEAVY = ("numpy", "scipy", "numba", "OpenImageIO", "posecore")
TOL = 3 / 255  # Krita's 8-bit compositing of the group against posecore's own

PANEL = '''
from PyQt5.QtWidgets import QDockWidget, QPushButton
_qw = Krita.instance().activeWindow().qwindow()
_dock = [d for d in _qw.findChildren(QDockWidget) if d.windowTitle() == "Pose"][0]
panel = _dock.panel
posing = panel.posing
doc = Krita.instance().activeDocument()
'''

TREE = PANEL + '''
def _tree(n, depth=0):
    out = [[depth, n.name(), n.type(), bool(n.visible())]]
    for c in n.childNodes():
        out += _tree(c, depth + 1)
    return out
result = {"tree": [t for n in doc.topLevelNodes() for t in _tree(n)], "message": posing.message,
          "modified": bool(doc.modified()),
          "result": None if posing.result is None else [posing.result.present, posing.result.group_id]}
'''


def _mask(size):
    from PIL import Image, ImageDraw
    im = Image.new("L", size, 0)
    ImageDraw.Draw(im).polygon([tuple(p) for p in ARM["selection"][0]["polygon"]], fill=255)
    a = np.asarray(im)
    ys, xs = np.nonzero(a)
    x0, y0, x1, y1 = xs.min(), ys.min(), xs.max() + 1, ys.max() + 1
    return (int(x0), int(y0), int(x1 - x0), int(y1 - y0)), np.ascontiguousarray(a[y0:y1, x0:x1])


class Session:
    def __init__(self, gui: KritaGUI, shots: Path):
        self.gui, self.shots, self.n = gui, shots, 0

    def run(self, code, timeout=300):
        return self.gui.run(code, timeout)

    def shot(self, name):
        self.n += 1
        path = self.shots / f"gui-{self.n}-{name}.png"
        time.sleep(0.4)
        return self.gui.screenshot(path)

    def tree(self):
        return self.run(TREE)

    def projection(self, path: Path):
        """Krita's composite of the document (what the canvas shows), as RGBA uint8."""
        self.run(PANEL + f'''
doc.waitForDone()
data = bytes(doc.pixelData(0, 0, doc.width(), doc.height()))
open({str(path)!r}, "wb").write(data)
result = [doc.width(), doc.height(), doc.colorDepth()]
''')
        w, h = self.run(PANEL + "result = [doc.width(), doc.height()]")
        px = np.frombuffer(path.read_bytes(), np.uint8).reshape(h, w, 4)
        return px[..., [2, 1, 0, 3]].copy()

    def button(self, text):
        pos = self.run(PANEL + f'''
b = [b for b in _dock.findChildren(QPushButton) if b.text() == {text!r}][0]
p = b.mapToGlobal(b.rect().center())
result = [p.x(), p.y(), b.isEnabled()]
''')
        assert pos[2], f"the docker's {text!r} button is disabled"
        self.gui.click(pos[0], pos[1])

    def to_screen(self, points):
        """Image pixels -> screen pixels through the overlay's view transform."""
        return self.run(PANEL + f'''
from PyQt5.QtCore import QPointF
from posecore_krita.overlay import canvas_widget, view_transform
_cw = canvas_widget(Krita.instance().activeWindow())
_t = view_transform(Krita.instance().activeWindow().activeView().canvas(), (doc.width(), doc.height()), _cw)
_g = _cw.mapToGlobal(_cw.rect().topLeft())
result = [[_t.map(QPointF(x, y)).x() + _g.x(), _t.map(QPointF(x, y)).y() + _g.y()] for x, y in {points!r}]
''')

    def use_selection(self, path: Path, box):
        """Krita's selection set to the coverage bytes in ``path`` over ``box`` (what a selection
        tool leaves), then the docker's Use selection button clicked."""
        self.run(PANEL + f'''
from krita import Selection
_s = Selection()
_s.setPixelData(open({str(path)!r}, "rb").read(), *{list(box)!r})
doc.setSelection(_s)
result = True
''')
        self.button("Use selection")
        self.gui.wait_for(_panel_expr("len(posing.rig.parts) == 1"), 30)

    def modules(self):
        return self.run(f"import sys\nresult = sorted(m for m in sys.modules if m.split('.')[0] in {HEAVY!r})")


def _layout(session):
    session.gui.wait_for("Krita.instance().activeWindow().activeView() is not None and "
                         "Krita.instance().activeDocument() is not None", 120)
    session.run(PANEL + '''
_qw.setGeometry(0, 0, 1600, 1000)
_qw.showMaximized()
for d in _qw.findChildren(QDockWidget):
    d.setVisible(d.windowTitle() in ("Pose", "Layers"))
_dock.raise_()
view = Krita.instance().activeWindow().activeView()
view.canvas().setZoomLevel(0.6)
result = True
''')
    time.sleep(1.0)


def _started(gui, image, shots):
    """Krita started on ``image``, laid out, its worker ready: the session."""
    gui.start(image)
    s = Session(gui, shots)
    _layout(s)
    gui.wait_for(_panel_expr("posing.service.ready.is_set()"), 300)
    return s


def _panel_expr(body):
    return ("(lambda posing: " + body + ")([d for d in Krita.instance().activeWindow().qwindow().findChildren("
            "__import__('PyQt5.QtWidgets', fromlist=['QDockWidget']).QDockWidget) "
            "if d.windowTitle() == 'Pose'][0].panel.posing)")


def _strays(tree, source="Background"):
    """Layers that are neither the source, Krita's selection mask, nor inside the result group."""
    out, in_group = [], False
    for depth, name, kind, _visible in tree:
        if depth == 0:
            in_group = name == f"{source} (posed)"
            if name not in (source, f"{source} (posed)") and kind != "selectionmask":
                out.append(name)
        elif not in_group:
            out.append(name)
    groups = [name for depth, name, kind, _v in tree if depth == 0 and kind == "grouplayer"]
    return out + groups[1:]


def _sample_gui(tmp_path):
    """A copy of the sample, its left arm's selection as bytes, and a Krita (not started) whose
    TMPDIR is a folder of the test's own."""
    work, temp = tmp_path / "work", tmp_path / "tmp"
    work.mkdir()
    temp.mkdir()
    image = work / "kid.png"
    shutil.copy(SAMPLE, image)
    box, mask = _mask((794, 1123))
    (work / "sel.bin").write_bytes(mask.tobytes())
    return work, temp, image, box, mask, KritaGUI(tmp_path / "krita", extra_env={"TMPDIR": str(temp)})


def _cli_composite(work: Path, bones, pose, box, mask, size):
    """posecore's CLI on the same spec (the selection Krita had, as a mask): the flat picture."""
    from PIL import Image
    full = np.zeros((size[1], size[0]), np.uint8)
    x, y, w, h = box
    full[y:y + h, x:x + w] = mask
    Image.fromarray(full).save(work / "sel.png")
    spec = {"version": 1, "parts": [{"name": "part 1", "mode": "natural",
                                     "selection": [{"op": "add", "mask": "sel.png"}],
                                     "bones": bones, "pose": pose}]}
    (work / "spec.json").write_text(json.dumps(spec))
    exe = Path(sys.executable).with_name("posecore")
    out = subprocess.run([str(exe), "pose", str(SAMPLE), "-s", "spec.json", "-o", "ref.png"], cwd=work,
                         capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert out.returncode == 0, out.stderr
    return np.asarray(Image.open(work / "ref.png").convert("RGBA"))


def _premul(px):
    f = px.astype(np.float64) / 255.0
    return np.concatenate([f[..., :3] * f[..., 3:], f[..., 3:]], axis=-1)


@pytest.mark.skipif(not (KRITA and XVFB and XDOTOOL) and not os.environ.get("CI"),
                    reason="krita, Xvfb or xdotool missing (.ci/setup-krita.sh installs them)")
def test_pose_on_the_canvas_apply_undo_save_reopen(tmp_path):
    assert KRITA and XVFB and XDOTOOL, "krita, Xvfb and xdotool are needed (.ci/setup-krita.sh)"
    shots = ARTIFACTS
    shots.mkdir(parents=True, exist_ok=True)
    for old in shots.glob("gui-*.png"):
        old.unlink()
    work, temp, image, box, mask, gui = _sample_gui(tmp_path)
    record = {}
    try:
        s = _started(gui, image, shots)
        assert s.run(PANEL + "result = panel.service.error") == ""
        original = s.projection(work / "p0.bin")
        assert s.modules() == [], "Krita's own Python imported the engine's modules"
        s.shot("opened")

        # ---- the arm selected (what a selection tool leaves), Use selection, joints on the canvas
        s.use_selection(work / "sel.bin", box)
        bones = ARM["bones"]  # where the user clicks
        for x, y in s.to_screen(bones):
            gui.click(x, y)
            time.sleep(0.25)
        placed = s.run(PANEL + "result = posing.rig.parts[0].bones")
        assert np.abs(np.array(placed) - np.array(bones)).max() <= 1.5, placed
        s.button("Rig")
        gui.wait_for(_panel_expr("posing.rig.parts[0].status != 'building' and not posing.jobs.busy()"), 300)
        state = s.run(PANEL + "result = [posing.rig.parts[0].status, posing.message]")
        assert state[0] == "ready", state
        s.shot("rigged")

        # ---- drag the elbow down (FK): the live result in the canvas while the button is held
        elbow, wrist = s.to_screen([bones[1], ARM["pose"][1]])
        s.run(PANEL + "posing.preview_times.clear()\nresult = True")
        gui.xdo("mousemove", "--sync", round(elbow[0]), round(elbow[1]))
        gui.xdo("mousedown", 1)
        steps = 60
        chainargs = []
        for i in range(1, steps + 1):
            t = i / steps
            chainargs += ["mousemove", round(elbow[0] + t * (wrist[0] - elbow[0])),
                          round(elbow[1] + t * (wrist[1] - elbow[1])), "sleep", "0.02"]
        t0 = time.monotonic()
        gui.xdo(*chainargs)
        held = time.monotonic() - t0
        dragging = s.shot("dragging")
        shutil.copy(dragging, REPO / "docs" / "krita-canvas.png")  # the README's picture
        gui.xdo("mouseup", 1)
        gui.wait_for(_panel_expr("not posing.jobs.busy()"), 120)
        live = s.run(PANEL + "result = [len(posing.preview_times), posing.preview_times[-1] - posing.preview_times[0] if posing.preview_times else 0, posing.message]")
        record["drag"] = {"frames": live[0], "seconds": live[1], "held_s": held,
                          "rate_per_s": (live[0] - 1) / live[1] if live[1] > 0 else 0.0}
        pose = s.run(PANEL + "result = posing.rig.parts[0].pose")
        assert np.abs(np.array(pose[1]) - np.array(bones[1])).max() > 20, "the drag did not move the elbow"
        np.testing.assert_allclose(pose[0], placed[0], atol=1e-6)  # FK: the root stays
        s.shot("dragged")

        # ---- Apply: one group above the hidden source; the picture equals posecore's CLI
        s.button("Apply")
        gui.wait_for(_panel_expr("posing.result is not None and not posing.jobs.busy()"), 600)
        tree = s.tree()
        assert tree["result"][0] is True, tree
        assert [t[:2] for t in tree["tree"] if t[2] != "selectionmask"] == [
            [0, "Background"], [0, "Background (posed)"], [1, "Background (filled)"], [1, "Background: part 1"]], tree
        assert [t[3] for t in tree["tree"] if t[0] == 0 and t[2] != "selectionmask"] == [False, True]
        assert "Traceback" not in tree["message"] and "Applied" in tree["message"], tree["message"]
        applied = s.projection(work / "p1.bin")
        ref = _cli_composite(work, placed, pose, box, mask, (794, 1123))
        record["apply_vs_cli_max"] = float(np.abs(_premul(applied) - _premul(ref)).max() * 255)
        assert np.abs(_premul(applied) - _premul(ref)).max() <= TOL, record
        assert np.abs(_premul(applied) - _premul(original)).max() > 0.5  # the arm really moved
        s.shot("applied")

        # ---- Ctrl+Z: the picture exactly as before, the source visible, no new layer left
        canvas_spot = s.to_screen([[700, 1000]])[0]
        gui.xdo("mousemove", "--sync", round(canvas_spot[0]), round(canvas_spot[1]))
        gui.key("ctrl+z")
        gui.wait_for(_panel_expr("posing.result is not None and not posing.result.present"), 30)
        tree = s.tree()
        assert [t[:2] for t in tree["tree"] if t[2] != "selectionmask"] == [[0, "Background"]], tree
        assert tree["tree"][0][3] is True
        undone = s.projection(work / "p2.bin")
        record["undo_max_diff"] = int(np.abs(undone.astype(int) - original.astype(int)).max())
        assert record["undo_max_diff"] == 0
        s.shot("undone")

        # ---- redo brings the result back (source hidden again); Revert; undo / redo in any order
        gui.key("ctrl+shift+z")
        gui.wait_for(_panel_expr("posing.result.present"), 30)
        assert np.array_equal(s.projection(work / "p3.bin"), applied)
        s.button("Revert")
        gui.wait_for(_panel_expr("not posing.result.present"), 30)
        assert np.array_equal(s.projection(work / "p4.bin"), original)
        assert _strays(s.tree()["tree"]) == []
        gui.key("ctrl+z")  # undoes the Revert
        gui.wait_for(_panel_expr("posing.result.present"), 30)
        assert np.array_equal(s.projection(work / "p5.bin"), applied)
        s.button("Apply")  # re-apply over a present result: still one group
        gui.wait_for(_panel_expr("not posing.jobs.busy() and posing.result.present"), 600)
        time.sleep(0.5)
        tree = s.tree()
        assert _strays(tree["tree"]) == [], tree
        assert sum(1 for t in tree["tree"] if t[2] == "grouplayer") == 1, tree
        for _ in range(3):
            gui.key("ctrl+z")
            time.sleep(0.8)
        gui.wait_for(_panel_expr("True"), 5)
        time.sleep(0.5)
        tree = s.tree()
        assert _strays(tree["tree"]) == [], tree
        visible_source = [t[3] for t in tree["tree"] if t[1] == "Background"][0]
        has_group = any(t[2] == "grouplayer" for t in tree["tree"])
        assert visible_source is (not has_group), tree
        if not has_group:
            assert np.array_equal(s.projection(work / "p6.bin"), original)
        for _ in range(3):
            gui.key("ctrl+shift+z")
            time.sleep(0.8)
        gui.wait_for(_panel_expr("posing.result is not None and posing.result.present"), 30)
        tree = s.tree()
        assert _strays(tree["tree"]) == [] and tree["tree"][0][3] is False, tree
        assert np.array_equal(s.projection(work / "p7.bin"), applied)
        s.shot("reapplied")
        record["modules_after_run"] = s.modules()
        assert record["modules_after_run"] == []

        # ---- save as .kra, quit, reopen: layers, rig and an unmodified document
        kra = work / "kid.kra"
        s.run(PANEL + f"doc.setBatchmode(True)\nresult = bool(doc.saveAs({str(kra)!r}))\ndoc.setBatchmode(False)")
        assert kra.is_file()
        s.run("Krita.instance().action('file_quit').trigger()\nresult = True")
        gui.krita.wait(120)
        assert [p.name for p in temp.iterdir()] == [], "temporary files left behind"
        gui.start(kra)
        _layout(s)
        gui.wait_for(_panel_expr("posing.service.ready.is_set() and len(posing.rig.parts) == 1 "
                                 "and posing.rig.parts[0].status == 'ready' and not posing.jobs.busy()"), 300)
        time.sleep(1.0)
        tree = s.tree()
        assert tree["modified"] is False, "reopening the .kra marked it modified"
        assert [t[:2] for t in tree["tree"] if t[2] != "selectionmask"] == [
            [0, "Background"], [0, "Background (posed)"], [1, "Background (filled)"], [1, "Background: part 1"]], tree
        assert tree["result"][0] is True
        reopened = s.projection(work / "p8.bin")
        assert np.abs(reopened.astype(int) - applied.astype(int)).max() <= 1
        assert np.abs(np.array(s.run(PANEL + "result = posing.rig.parts[0].pose")) - np.array(pose)).max() < 1e-6
        s.shot("reopened")
        assert s.modules() == []
    finally:
        (ARTIFACTS / "gui-rates.json").write_text(json.dumps(record, indent=1))
        log = gui.log_tail(20000)
        (ARTIFACTS / "gui-krita.log").write_text(log)
        gui.close()


def _cpu_seconds(pid) -> float:
    """User + system CPU time of a process so far (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _rate(times) -> dict:
    return {"frames": len(times), "seconds": times[-1] - times[0] if len(times) > 1 else 0.0,
            "rate_per_s": (len(times) - 1) / (times[-1] - times[0]) if len(times) > 2 else 0.0}


def _drag_rate(s, gui, start, end, steps=150, pause=0.02):
    """Hold the button on ``start`` and move to ``end`` in ``steps`` (one xdotool run, ~50 Hz).

    Returns the preview frames per second that reached the docker (``arrived``) and that the
    overlay painted on the canvas (the headline ``rate_per_s``), the CPU time per painted frame
    of Krita's process and of the worker, and the load average (the machine is shared)."""
    worker = s.run(PANEL + "posing.preview_times.clear()\npanel.overlay.frame_paints.clear()\n"
                   "result = panel.service.client._proc.pid")
    gui.xdo("mousemove", "--sync", round(start[0]), round(start[1]))
    gui.xdo("mousedown", 1)
    args = []
    for i in range(1, steps + 1):
        t = i / steps
        args += ["mousemove", round(start[0] + t * (end[0] - start[0])),
                 round(start[1] + t * (end[1] - start[1])), "sleep", str(pause)]
    cpu0 = (_cpu_seconds(gui.krita.pid), _cpu_seconds(worker))
    gui.xdo(*args)
    cpu1 = (_cpu_seconds(gui.krita.pid), _cpu_seconds(worker))
    held = s.run(PANEL + "result = [list(posing.preview_times), list(panel.overlay.frame_paints), "
                 "posing._shown_step]")
    gui.xdo("mouseup", 1)
    out = {**_rate(held[1]), "arrived": _rate(held[0]), "draft_step": held[2],
           "load_average": list(os.getloadavg())}
    n = max(out["frames"], 1)
    out["cpu_ms_per_frame"] = {"krita": 1000 * (cpu1[0] - cpu0[0]) / n, "worker": 1000 * (cpu1[1] - cpu0[1]) / n}
    return out


@pytest.mark.skipif(not (KRITA and XVFB and XDOTOOL) and not os.environ.get("CI"),
                    reason="krita, Xvfb or xdotool missing (.ci/setup-krita.sh installs them)")
def test_live_preview_rate_of_a_1mp_part(tmp_path):
    """The sample at 1.7x with the whole upper body as one part (~1 MP box), dragged on the
    canvas: the live preview rate is recorded in artifacts/krita/gui-rates-1mp.json."""
    from PIL import Image
    assert KRITA and XVFB and XDOTOOL
    k = 1.7
    src = Image.open(SAMPLE).convert("RGBA")
    size = (round(src.width * k), round(src.height * k))
    work = tmp_path / "work"
    work.mkdir()
    image = work / "kid-large.png"
    src.resize(size, Image.LANCZOS).save(image)
    poly = [(74, 240), (612, 240), (612, 900), (74, 900)]
    box = (round(74 * k), round(240 * k), round(538 * k), round(660 * k))
    mask = np.full((box[3], box[2]), 255, np.uint8)
    (work / "sel.bin").write_bytes(mask.tobytes())
    spine = [[337 * k, 880 * k], [337 * k, 560 * k], [337 * k, 420 * k], [337 * k, 280 * k]]
    gui = KritaGUI(tmp_path / "krita")
    record = {"part_box_px": box[2] * box[3], "canvas": list(size), "polygon_1x": poly}
    try:
        gui.start(image)
        s = Session(gui, ARTIFACTS)
        _layout(s)
        s.run(PANEL + "Krita.instance().activeWindow().activeView().canvas().setZoomLevel(0.35)\nresult = True")
        time.sleep(1.0)
        gui.wait_for(_panel_expr("posing.service.ready.is_set()"), 300)
        s.use_selection(work / "sel.bin", box)
        for x, y in s.to_screen(spine):
            gui.click(x, y)
            time.sleep(0.25)
        t0 = time.monotonic()
        s.button("Rig")
        gui.wait_for(_panel_expr("posing.rig.parts[0].status != 'building' and not posing.jobs.busy()"), 600)
        record["rig_s"] = time.monotonic() - t0
        assert s.run(PANEL + "result = posing.rig.parts[0].status") == "ready"
        head, neck = s.to_screen([spine[3], spine[2]])
        end = [head[0] + 0.8 * (head[1] - neck[1]), neck[1] + 0.2 * (head[1] - neck[1])]
        record["drag"] = _drag_rate(s, gui, head, end)
        gui.wait_for(_panel_expr("not posing.jobs.busy()"), 120)
        s.shot("1mp-dragged")
        assert record["drag"]["frames"] >= 3, record
    finally:
        (ARTIFACTS / "gui-rates-1mp.json").write_text(json.dumps(record, indent=1))
        gui.close()


@pytest.mark.skipif(not (KRITA and XVFB and XDOTOOL) and not os.environ.get("CI"),
                    reason="krita, Xvfb or xdotool missing (.ci/setup-krita.sh installs them)")
def test_timeline_keys_render_an_animated_paint_layer(tmp_path):
    """Two keys on Krita's timeline (frame 0 at rest, frame 6 after a drag on the canvas), then
    Animate: one animated paint layer with a keyframe on every timeline frame, every frame different."""
    assert KRITA and XVFB and XDOTOOL
    work, temp, image, box, mask, gui = _sample_gui(tmp_path)
    last = 6
    try:
        gui.start(image)
        s = Session(gui, ARTIFACTS)
        _layout(s)
        gui.wait_for(_panel_expr("posing.service.ready.is_set()"), 300)
        s.run(PANEL + "doc.setFramesPerSecond(12)\ndoc.setCurrentTime(0)\nresult = True")
        s.use_selection(work / "sel.bin", box)
        for x, y in s.to_screen(ARM["bones"]):
            gui.click(x, y)
            time.sleep(0.25)
        s.button("Rig")
        gui.wait_for(_panel_expr("posing.rig.parts[0].status == 'ready' and not posing.jobs.busy()"), 300)
        s.button("Set key")
        s.run(PANEL + f"doc.setCurrentTime({last})\nresult = True")  # the time slider
        elbow, target = s.to_screen([ARM["bones"][1], ARM["pose"][1]])
        gui.drag(elbow, target, steps=15)
        gui.wait_for(_panel_expr("not posing.jobs.busy()"), 120)
        s.button("Set key")
        keys = s.run(PANEL + "result = posing.rig.parts[0].keys")
        assert [k["t"] for k in keys] == [0.0, last / 12], keys
        s.button("Animate")
        gui.wait_for(_panel_expr("posing.animated is not None or 'failed' in posing.message"), 600)
        gui.wait_for(_panel_expr("not posing.jobs.busy()"), 60)
        out = s.run(PANEL + f'''
import hashlib
from posecore_krita import document as kdoc
layer = kdoc.find_node(doc, posing.animated.group_id)
frames = []
for t in range({last + 1}):
    doc.setCurrentTime(t)
    doc.waitForDone()
    frames.append([bool(layer.hasKeyframeAtTime(t)),
                   hashlib.sha256(bytes(layer.pixelData(0, 0, doc.width(), doc.height()))).hexdigest()])
result = {{"message": posing.message, "animated": bool(layer.animated()), "name": layer.name(),
          "frames": frames, "source_visible": bool(posing.source.visible())}}
''')
        assert out["animated"] and out["name"] == "Background (animated)", out
        assert all(key for key, _ in out["frames"]), out["frames"]
        assert len({d for _, d in out["frames"]}) == last + 1, "every frame of the swing differs"
        assert not out["source_visible"] and "Animated" in out["message"], out
        assert [p.name for p in temp.iterdir() if "posecore" in p.name] == [], "frames left behind"
        assert s.modules() == []
        s.shot("animated")
    finally:
        gui.close()


VIEW = PANEL + '''
from posecore_krita.overlay import canvas_widget, view_transform
_cw = canvas_widget(Krita.instance().activeWindow())
_cv = Krita.instance().activeWindow().activeView().canvas()
_t = view_transform(_cv, (doc.width(), doc.height()), _cw)
_g = _cw.mapToGlobal(_cw.rect().topLeft())
result = {"m": [_t.m11(), _t.m12(), _t.m21(), _t.m22(), _t.dx(), _t.dy()],
          "widget": [_g.x(), _g.y(), _cw.width(), _cw.height()],
          "visible": list(_cw.visibleRegion().boundingRect().getRect()),
          "rotation": _cv.rotation(), "mirror": bool(_cv.mirror())}
'''


def _near(x, y, lines, pad):
    """Screen pixels within ``pad`` of the overlay's drawing: ``lines`` [(points (n, 2), radius)]
    (widget pixels; a closed polygon repeats its first point)."""
    out = np.zeros(x.shape, bool)
    for pts, radius in lines:
        pts = np.asarray(pts, float)
        for a, b in zip(pts[:-1], pts[1:]) if len(pts) > 1 else [(pts[0], pts[0])]:
            d = b - a
            t = np.clip(((x - a[0]) * d[0] + (y - a[1]) * d[1]) / max(d @ d, 1e-9), 0, 1)
            out |= np.hypot(x - a[0] - t * d[0], y - a[1] - t * d[1]) <= radius + pad
    return out


def _matches(shot: Path, view, picture, mask, m=None, avoid=()) -> float:
    """The share of the screen pixels over ``mask`` (image pixels) whose colour in the screenshot
    is ``picture``'s there, where the view transform ``m`` (Qt's m11 m12 m21 m22 dx dy: image ->
    canvas widget) puts them.  Krita's own drawing (or the overlay's) tells whether ``m`` is right.
    ``avoid``: the overlay's joints, bones and cage (:func:`_near`), left out."""
    from PIL import Image
    m11, m12, m21, m22, dx, dy = m or view["m"]
    gx, gy = view["widget"][:2]
    vx, vy, w, h = view["visible"]  # the part of the canvas widget on screen
    screen = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    w, h = min(w, screen.shape[1] - gx - vx), min(h, screen.shape[0] - gy - vy)
    sy, sx = np.mgrid[vy:vy + h, vx:vx + w] + 0.5  # pixel centres, widget coordinates
    det = m11 * m22 - m12 * m21
    u = ((sx - dx) * m22 - (sy - dy) * m21) / det  # the inverse of x' = m11 x + m21 y + dx, ...
    v = ((sy - dy) * m11 - (sx - dx) * m12) / det
    iu, iv = np.floor(u).astype(int), np.floor(v).astype(int)
    inside = (iu >= 0) & (iv >= 0) & (iu < mask.shape[1]) & (iv < mask.shape[0])
    hit = np.zeros_like(inside)
    hit[inside] = mask[iv[inside], iu[inside]]
    if avoid:
        hit[hit] = ~_near(sx[hit], sy[hit], avoid, 2.0)
    got = screen[gy + vy:gy + vy + h, gx + vx:gx + vx + w][hit]
    want = picture[..., :3].astype(int)[iv[hit], iu[hit]]
    return float((np.abs(got - want).max(axis=1) <= 24).mean()) if len(got) else 0.0


def _interior(alpha, r=3):
    """Opaque pixels at least ``r`` pixels from any less opaque one (the comparison avoids edges)."""
    inner = alpha >= 250
    out = inner.copy()
    for dy in range(-r, r + 1):
        for dx in range(-r, r + 1):
            out &= np.roll(np.roll(inner, dy, 0), dx, 1)
    return out


def _view_after(s, actions, name, picture, figure, before, record):
    """Trigger Krita's view ``actions``; the new view, and in ``record[name]`` how much of the
    figure's screen pixels the overlay's transform predicts, and the transform ``before`` did."""
    for action in actions:
        s.run(f"Krita.instance().action({action!r}).trigger()\nresult = True")
    time.sleep(1.0)
    view = s.run(VIEW)
    shot = s.shot(f"view-{'-'.join(record) + '-' if record else ''}{name}")
    record[name] = {"rotation": view["rotation"], "mirror": view["mirror"],
                    "match": _matches(shot, view, picture, figure),
                    "match_transform_before": _matches(shot, view, picture, figure, before["m"])}
    return view


@pytest.mark.skipif(not (KRITA and XVFB and XDOTOOL) and not os.environ.get("CI"),
                    reason="krita, Xvfb or xdotool missing (.ci/setup-krita.sh installs them)")
def test_rotated_and_mirrored_view_poses_where_the_user_drags(tmp_path):
    """Krita's view rotated (its action rotate_canvas_right, twice) and then also mirrored
    (mirror_canvas): the overlay's view transform predicts where Krita draws every pixel of the
    figure (the screenshot says), joints clicked and dragged at the screen positions it gives
    land on the picture's joints, and the live result shows the posed arm where Apply puts it."""
    from PIL import Image
    assert KRITA and XVFB and XDOTOOL
    work, temp, image, box, mask, gui = _sample_gui(tmp_path)
    picture = np.asarray(Image.open(SAMPLE).convert("RGBA"))
    figure = _interior(picture[..., 3])
    record = {}
    try:
        s = _started(gui, image, ARTIFACTS)
        plain = s.run(VIEW)
        rotated = _view_after(s, ["rotate_canvas_right"] * 2, "rotated", picture, figure, plain, record)
        view = _view_after(s, ["mirror_canvas"], "mirrored", picture, figure, rotated, record)
        assert abs(rotated["rotation"] - plain["rotation"]) > 10 and not rotated["mirror"], record
        assert view["mirror"] and abs(view["rotation"] - plain["rotation"]) > 10, record
        for key in ("rotated", "mirrored"):  # the transform is Krita's; a wrong one matches far less
            assert record[key]["match"] >= 0.9, record
            assert record[key]["match_transform_before"] < 0.6, record

        # ---- the arm's joints clicked, Rig, the elbow dragged, in the rotated and mirrored view
        s.use_selection(work / "sel.bin", box)
        bones = ARM["bones"]
        for x, y in s.to_screen(bones):
            gui.click(x, y)
            time.sleep(0.25)
        placed = s.run(PANEL + "result = posing.rig.parts[0].bones")
        record["placed_error_px"] = float(np.abs(np.array(placed) - np.array(bones)).max())
        assert record["placed_error_px"] <= 1.5, record
        s.button("Rig")
        gui.wait_for(_panel_expr("posing.rig.parts[0].status != 'building' and not posing.jobs.busy()"), 300)
        assert s.run(PANEL + "result = posing.rig.parts[0].status") == "ready"
        target = ARM["pose"][1]
        elbow, aim = s.to_screen([bones[1], target])
        gui.drag(elbow, aim, steps=15)
        gui.wait_for(_panel_expr("not posing.jobs.busy()"), 120)
        time.sleep(1.0)
        pose = np.array(s.run(PANEL + "result = posing.rig.parts[0].pose"))
        want = np.arctan2(target[1] - pose[0][1], target[0] - pose[0][0])
        got = np.arctan2(pose[1][1] - pose[0][1], pose[1][0] - pose[0][0])
        record["fk_angle_error_deg"] = float(np.degrees(abs((got - want + np.pi) % (2 * np.pi) - np.pi)))
        assert record["fk_angle_error_deg"] < 4.0, record  # FK: the upper arm points at the mouse
        np.testing.assert_allclose(pose[0], placed[0], atol=1e-6)
        live = s.shot("view-rotated-mirrored-dragged")

        # ---- Apply: the posed arm's pixels; the live result showed them where Krita now draws them
        s.button("Apply")
        gui.wait_for(_panel_expr("posing.result is not None and not posing.jobs.busy()"), 600)
        s.run(PANEL + f'''
from posecore_krita import document as kdoc
_g = kdoc.find_node(doc, posing.result.group_id)
_p = [n for n in _g.childNodes() if n.name().endswith("part 1")][0]
open({str(work / "part.bin")!r}, "wb").write(bytes(_p.pixelData(0, 0, doc.width(), doc.height())))
result = True
''')
        part = np.frombuffer((work / "part.bin").read_bytes(), np.uint8).reshape(1123, 794, 4)[..., [2, 1, 0, 3]]
        arm = _interior(part[..., 3], 2)
        moved = arm & ~_interior(picture[..., 3], 0)  # where the arm is now and was not before
        applied = s.shot("view-rotated-mirrored-applied")
        m11, m12, m21, m22, dx, dy = view["m"]
        cage, joints = s.run(PANEL + "result = [posing.rig.parts[0].cage, posing.rig.parts[0].pose]")
        on = [[m11 * x + m21 * y + dx, m12 * x + m22 * y + dy] for x, y in cage + cage[:1] + joints]
        drawn = [(on[:len(cage) + 1], 1.5), (on[len(cage) + 1:], 2.0)] + [([p], 8.5) for p in on[len(cage) + 1:]]
        record["posed_arm"] = {"pixels": int(arm.sum()), "newly_covered": int(moved.sum()),
                               "live_match": _matches(live, view, part, arm, avoid=drawn),
                               "applied_match": _matches(applied, view, part, arm, avoid=drawn),
                               "live_match_unmirrored_transform": _matches(live, view, part, moved, rotated["m"]),
                               "live_match_newly_covered": _matches(live, view, part, moved, avoid=drawn)}
        assert moved.sum() > 200, record  # the drag really moved the arm somewhere new
        assert record["posed_arm"]["applied_match"] >= 0.9, record
        assert record["posed_arm"]["live_match"] >= 0.85, record  # (the bones are drawn over it)
        assert record["posed_arm"]["live_match_newly_covered"] >= 0.85, record
        assert record["posed_arm"]["live_match_unmirrored_transform"] < 0.6, record
    finally:
        (ARTIFACTS / "gui-view-transform.json").write_text(json.dumps(record, indent=1))
        gui.close()
