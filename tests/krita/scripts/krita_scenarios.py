"""Scenarios that run inside the real Krita (``kritarunner -s krita_scenarios -f NAME``).

Each reads its payload from ``$POSECORE_TEST_IN`` and writes ``{"ok": ..., ...}`` to
``$POSECORE_TEST_OUT``.  They drive the installed plugin (``posecore_krita`` from the test's
resource folder) the way a user does: a Krita document and selection, clicks on the docker's
canvas, its buttons.
"""
from __future__ import annotations

import hashlib
import json
import os
import traceback
from pathlib import Path


def _scenario(fn):
    def run(*_args):
        out = {"ok": False}
        try:
            payload = json.loads(Path(os.environ["POSECORE_TEST_IN"]).read_text())
            out.update(fn(payload) or {})
            out["ok"] = True
        except BaseException:
            out["error"] = traceback.format_exc()
        Path(os.environ["POSECORE_TEST_OUT"]).write_text(json.dumps(out, indent=1))
    run.__name__ = fn.__name__
    return run


# ------------------------------------------------------------------------ helpers

def _app():
    from krita import Krita
    return Krita.instance()


def _process_events(n=5):
    from posecore_krita.qt import QApplication
    for _ in range(n):
        QApplication.processEvents()


def _mouse(widget, kind, pos, modifiers=None):
    from posecore_krita.qt import LEFT_BUTTON, QtCore, QtGui
    types = {"press": QtCore.QEvent.MouseButtonPress, "move": QtCore.QEvent.MouseMove,
             "release": QtCore.QEvent.MouseButtonRelease}
    mods = modifiers if modifiers is not None else QtCore.Qt.NoModifier
    button = QtCore.Qt.NoButton if kind == "move" else LEFT_BUTTON
    event = QtGui.QMouseEvent(types[kind], pos, button, LEFT_BUTTON if kind != "release" else QtCore.Qt.NoButton, mods)
    QtCore.QCoreApplication.sendEvent(widget, event)


def click(canvas, x, y):
    p = canvas.to_screen(x, y)
    _mouse(canvas, "press", p)
    _mouse(canvas, "release", p)


def drag(canvas, start, end, steps=6, modifiers=None):
    from posecore_krita.qt import QPointF
    a, b = canvas.to_screen(*start), canvas.to_screen(*end)
    _mouse(canvas, "press", a, modifiers)
    for i in range(1, steps + 1):
        t = i / steps
        _mouse(canvas, "move", QPointF(a.x() + (b.x() - a.x()) * t, a.y() + (b.y() - a.y()) * t), modifiers)
    _mouse(canvas, "release", b, modifiers)


def settle(panel):
    """Let the background work finish and the docker pick it up, as its timer would."""
    panel.controller.wait()
    panel.tick()
    _process_events()


def _load_env():
    from posecore_krita import env
    status = env.load()
    if not status.ok:
        raise RuntimeError(f"the installed plugin cannot load posecore: {status.message}")
    return status


def _sample_document(sample: str, depth: str, name: str):
    """A Krita document of ``sample``'s pixels at ``depth``, made through Krita's API."""
    import numpy as np
    from posecore.formats import read_straight
    straight, _fmt = read_straight(sample)
    h, w = straight.shape[:2]
    if straight.shape[2] == 3:
        straight = np.concatenate([straight, np.ones((h, w, 1), np.float32)], axis=2)
    doc = _app().createDocument(w, h, name, "RGBA", depth, "", 72.0)
    node = doc.topLevelNodes()[0]
    node.setName(name)
    if depth == "U8":
        stored = np.rint(straight * 255).astype(np.uint8)[..., [2, 1, 0, 3]]
    elif depth == "U16":
        stored = np.rint(straight * 65535).astype(np.uint16)[..., [2, 1, 0, 3]]
    elif depth == "F16":
        stored = straight.astype(np.float16)
    else:
        stored = straight.astype(np.float32)
    node.setPixelData(np.ascontiguousarray(stored).tobytes(), 0, 0, w, h)
    doc.refreshProjection()
    doc.waitForDone()
    return doc, node


def _set_selection(doc, coverage):
    import numpy as np
    from krita import Selection
    h, w = coverage.shape
    sel = Selection()
    sel.resize(w, h)
    sel.setPixelData(np.ascontiguousarray(np.rint(coverage * 255).astype(np.uint8)).tobytes(), 0, 0, w, h)
    doc.setSelection(sel)


def _nodes(doc):
    """Top-level layers, topmost first: (name, visible, id)."""
    return [(n.name(), bool(n.visible()), n.uniqueId().toString()) for n in reversed(doc.topLevelNodes())]


def _digest(node, doc):
    return hashlib.sha256(bytes(node.pixelData(0, 0, doc.width(), doc.height()))).hexdigest()


# ---------------------------------------------------------------------- scenarios

@_scenario
def probe(payload):
    import sys
    status = __import__("posecore_krita.env", fromlist=["load"]).load()
    return {"krita": _app().version(), "python": sys.version.split()[0],
            "posecore_ok": status.ok, "message": status.message}


@_scenario
def missing_dependencies(payload):
    """The docker, built with a config that cannot provide posecore, shows a message."""
    from posecore_krita import env
    from posecore_krita.docker import PosePanel
    out = {}
    for case, config in payload["configs"].items():
        path = Path(payload["dir"]) / f"{case}.json"
        path.write_text(json.dumps(config))
        status = env.load(path, force=True)
        panel = PosePanel(status=status)
        panel.resize(420, 200)
        panel.show()
        _process_events()
        shot = Path(payload["dir"]) / f"missing-{case}.png"
        panel.grab().save(str(shot))
        out[case] = {"ok": status.ok, "message": panel.info.text(), "visible": panel.info.isVisible(),
                     "has_canvas": panel.canvas is not None, "shot": str(shot)}
        panel.close()
    return out


@_scenario
def pose_document(payload):
    """A user poses both arms of the sample in a Krita document of the given depth."""
    _load_env()
    import numpy as np
    from posecore import load_spec
    from posecore.selection import select
    from posecore_krita import kritadoc
    from posecore_krita.docker import make_docker_class
    from posecore_krita.chain import DRAG_MODES

    depth = payload["depth"]
    outdir = Path(payload["out"])
    outdir.mkdir(parents=True, exist_ok=True)
    spec = load_spec(payload["spec"])
    doc, source = _sample_document(payload["sample"], depth, "kid")
    w, h = doc.width(), doc.height()
    before = _digest(source, doc)
    layer = kritadoc.read_layer(doc, source)
    result = {"depth": source.colorDepth(), "nodes_before": _nodes(doc)}

    PoseDocker = make_docker_class()
    dock = PoseDocker()
    dock.resize(*payload.get("size", (760, 980)))
    dock.show()
    panel = dock.panel
    panel.attach(doc, source)
    _process_events()
    canvas = panel.canvas

    fk_check = ik_check = None
    for part in spec.parts:  # spec order = bottom first: each new part goes on top
        cov = select(layer, part.selection).coverage
        _set_selection(doc, cov)
        got = kritadoc.read_selection(doc)
        assert got is not None and np.abs(got - np.rint(cov * 255) / 255).max() < 1e-6, "Krita lost the selection"
        panel.use_button.click()
        c = panel.controller
        assert c.part is not None and c.part.status == "placing", c.message
        c.rename_part(c.active, part.name)
        for x, y in part.bones:
            click(canvas, x, y)
        assert len(c.part.bones) == len(part.bones), f"{len(c.part.bones)} joints placed: {c.message}"
        panel.rig_button.click()
        assert c.part.status == "building", c.message
        settle(panel)
        assert c.part.ready, f"rig failed: {c.message}"
        if part.mode == "translate":
            panel.translate_box.click()
        assert c.part.mode == part.mode
        bones = [tuple(b) for b in c.part.pose]
        if fk_check is None and len(bones) >= 3:
            # FK: drag joint 1 round joint 0 by 30 degrees: the chain below turns rigidly
            panel.drag_group.button(DRAG_MODES.index("fk")).click()
            j0, j1 = np.array(bones[0]), np.array(bones[1])
            a = np.deg2rad(30)
            rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
            target = j0 + rot @ (j1 - j0)
            drag(canvas, bones[1], tuple(target))
            after = np.array(c.part.pose)
            expect = j0 + (np.array(bones) - j0) @ rot.T
            fk_check = {"max_error": float(np.abs(after - expect).max()),
                        "moved": float(np.abs(after - np.array(bones)).max())}
            settle(panel)
        elif ik_check is None and len(bones) >= 3:
            # Shift-drag: 2-bone IK on joint 2 (root fixed, bone lengths kept, joint 2 on target)
            from posecore_krita.qt import SHIFT
            panel.drag_group.button(DRAG_MODES.index("fk")).click()
            target = (bones[2][0] - 12.0, bones[2][1] + 18.0)
            drag(canvas, bones[2], target, modifiers=SHIFT)
            after = np.array(c.part.pose)
            def lens(p):
                return np.hypot(*np.diff(np.asarray(p), axis=0).T)
            ik_check = {"root": float(np.abs(after[0] - np.array(bones[0])).max()),
                        "tip_error": float(np.hypot(*(after[2] - np.array(target)))),
                        "length_error": float(np.abs(lens(after) - lens(bones)).max()),
                        "elbow_moved": float(np.hypot(*(after[1] - np.array(bones[1]))))}
            settle(panel)
        # free: put each joint exactly where the spec wants it
        panel.drag_group.button(DRAG_MODES.index("free")).click()
        for k in range(1, len(part.pose)):
            drag(canvas, c.part.pose[k], part.pose[k], steps=3)
        settle(panel)
        result.setdefault("poses", {})[part.name] = [list(map(float, p)) for p in c.part.pose]
    result["fk"] = fk_check
    result["ik"] = ik_check
    c = panel.controller
    result["parts_top_first"] = [p.name for p in c.parts]
    result["preview"] = c.preview() is not None
    result["cages"] = [None if c.cage(i) is None else len(c.cage(i)) for i in range(len(c.parts))]

    # the docker as the user sees it: cage and posed preview
    if payload.get("screenshot"):
        _process_events()
        canvas.repaint()
        dock.grab().save(payload["screenshot"])
        result["screenshot"] = payload["screenshot"]

    # the spec the docker would run, with its masks kept for the CLI comparison
    spec_json = c.spec_json()
    for i, p in enumerate(spec_json["parts"]):
        for step in p["selection"]:
            src = Path(c._tmp) / step["mask"] if not Path(step["mask"]).is_absolute() else Path(step["mask"])
            dst = outdir / f"mask-{i}.png"
            dst.write_bytes(src.read_bytes())
            step["mask"] = dst.name
    (outdir / "spec.json").write_text(json.dumps(spec_json, indent=1))

    # Apply, then what landed in the document
    fill = payload.get("fill")
    if fill:
        panel.fill_box.setCurrentText(fill)
    result["fills"] = [panel.fill_box.itemText(i) for i in range(panel.fill_box.count())]
    ids = panel.apply(wait=True)
    assert ids, f"Apply made no layers: {c.message}"
    result["message"] = c.message
    result["progress_last"] = list(c.progress) if c.progress else None
    result["nodes_after"] = _nodes(doc)
    result["source_visible"] = bool(source.visible())
    result["source_same"] = _digest(source, doc) == before
    layers = {}
    for i, node_id in enumerate(ids):
        node = kritadoc.find_node(doc, node_id)
        path = outdir / f"layer-{i}.npy"
        np.save(path, kritadoc.stored_pixels(doc, node))
        layers[node.name()] = {"path": str(path), "depth": node.colorDepth()}
    result["layers"] = layers
    doc.refreshProjection()
    doc.waitForDone()
    proj = np.frombuffer(bytes(doc.pixelData(0, 0, w, h)), dtype=kritadoc.DEPTHS[depth][0]).reshape(h, w, 4)
    if depth in ("U8", "U16"):
        proj = proj[..., [2, 1, 0, 3]]
    np.save(outdir / "projection.npy", proj)
    result["projection"] = str(outdir / "projection.npy")

    # the rig survives closing the docker, and can be applied again
    saved = c.to_json()
    dock.close()
    dock.deleteLater()
    _process_events()
    dock2 = PoseDocker()
    dock2.resize(600, 800)
    dock2.show()
    dock2.panel.attach(doc, source)
    c2 = dock2.panel.controller
    restored = c2.to_json()
    result["restored_same"] = {
        "names": [p["name"] for p in restored["parts"]] == [p["name"] for p in saved["parts"]],
        "bones": [p["bones"] for p in restored["parts"]] == [p["bones"] for p in saved["parts"]],
        "pose": [p["pose"] for p in restored["parts"]] == [p["pose"] for p in saved["parts"]],
        "mode": [p["mode"] for p in restored["parts"]] == [p["mode"] for p in saved["parts"]],
        "selection": [p["selection"] for p in restored["parts"]] == [p["selection"] for p in saved["parts"]],
        "applied": restored["applied"] == saved["applied"],
    }
    settle(dock2.panel)
    result["restored_ready"] = all(p.ready for p in c2.parts)
    ids2 = dock2.panel.apply(wait=True)
    result["reapply"] = {"ids": len(ids2), "nodes": _nodes(doc), "message": c2.message}
    for i, node_id in enumerate(ids2):
        node = kritadoc.find_node(doc, node_id)
        first = layers.get(node.name())
        if first:
            again = kritadoc.stored_pixels(doc, node)
            result.setdefault("reapply_same", {})[node.name()] = bool(
                (again == np.load(first["path"])).all())
    # Revert: the document is as it was before Apply
    dock2.panel.revert_button.click()
    result["reverted"] = {"nodes": _nodes(doc), "source_visible": bool(source.visible()),
                          "source_same": _digest(source, doc) == before, "message": c2.message}
    dock2.close()
    return result
