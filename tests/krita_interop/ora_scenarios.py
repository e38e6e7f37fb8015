"""Scenarios run *inside* Krita by kritarunner (Krita's own Python, not the venv).

Each reads its payload from ``$ORA_INTEROP_IN`` and writes ``{"ok": ...}`` to
``$ORA_INTEROP_OUT``.  Pixels are reported as RGBA 0-255 (Krita's 8-bit RGBA
layers store B, G, R, A).
"""
import json
import os
import traceback


def _scenario(fn):
    def wrapper(*_args):
        result = {"ok": False}
        try:
            with open(os.environ["ORA_INTEROP_IN"]) as fh:
                payload = json.load(fh)
            from krita import Krita
            app = Krita.instance()
            app.setBatchmode(True)
            result.update(fn(app, payload))
            result["ok"] = True
        except Exception:
            result["error"] = traceback.format_exc()
        with open(os.environ["ORA_INTEROP_OUT"], "w") as fh:
            json.dump(result, fh)
    wrapper.__name__ = fn.__name__
    return wrapper


def _rgba(node, x, y):
    b, g, r, a = bytes(node.pixelData(x, y, 1, 1))[:4]
    return [r, g, b, a]


def _tree(node, samples):
    out = []
    for child in reversed(node.childNodes()):  # Krita lists bottom first; report topmost first
        rect = child.bounds()
        entry = {"name": child.name(), "type": child.type(), "visible": bool(child.visible()),
                 "opacity": child.opacity(), "depth": child.colorDepth(),
                 "bounds": [rect.x(), rect.y(), rect.width(), rect.height()],
                 "pixels": {f"{x},{y}": _rgba(child, x, y) for x, y in samples.get(child.name(), [])}}
        if child.type() == "grouplayer":
            entry["children"] = _tree(child, samples)
        out.append(entry)
    return out


@_scenario
def open_ora(app, payload):
    """Open an ORA and describe its layer tree, with pixels sampled per layer name."""
    doc = app.openDocument(payload["path"])
    if doc is None:
        raise RuntimeError(f"Krita could not open {payload['path']}")
    doc.waitForDone()
    doc.refreshProjection()
    info = {"width": doc.width(), "height": doc.height(), "depth": doc.colorDepth(),
            "tree": _tree(doc.rootNode(), payload.get("samples", {}))}
    doc.close()
    return info


@_scenario
def save_ora(app, payload):
    """Build a small layered picture in Krita and save it as ORA (Krita's own writer)."""
    w, h = payload["width"], payload["height"]
    doc = app.createDocument(w, h, "interop", "RGBA", "U8", "", 72.0)
    root = doc.rootNode()
    for child in root.childNodes():  # the default background layer
        child.remove()

    def paint(name, fill, rect=None):
        node = doc.createNode(name, "paintlayer")
        x, y, rw, rh = rect or (0, 0, w, h)
        r, g, b, a = fill
        node.setPixelData(bytes([b, g, r, a]) * (rw * rh), x, y, rw, rh)
        return node

    paper = paint("paper", (255, 255, 255, 255))
    group = doc.createGroupLayer("figure")
    bar = paint("bar", tuple(payload["bar_colour"]), tuple(payload["bar_rect"]))
    sketch = paint("sketch", (0, 0, 255, 255), (0, 0, 10, 10))
    sketch.setVisible(False)
    glaze = paint("glaze", (0, 255, 0, 128), (0, 0, 8, 8))
    glaze.setOpacity(128)
    root.addChildNode(paper, None)
    root.addChildNode(group, paper)
    group.addChildNode(sketch, None)
    group.addChildNode(bar, sketch)  # bar above sketch
    root.addChildNode(glaze, group)
    doc.refreshProjection()
    ok = doc.saveAs(payload["path"])
    doc.waitForDone()
    doc.close()
    if not ok:
        raise RuntimeError(f"Krita could not save {payload['path']}")
    return {"saved": payload["path"]}
