"""PSD scenarios run *inside* Krita by kritarunner (Krita's own Python, not the venv).

Each reads its payload from ``$ORA_INTEROP_IN`` and writes ``{"ok": ...}`` to
``$ORA_INTEROP_OUT`` (the same protocol as ora_scenarios.py).  Krita's 8-bit RGBA
pixels are B, G, R, A; projections are dumped as raw BGRA files next to the PSD.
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


def _tree(node):
    out = []
    for child in reversed(node.childNodes()):  # Krita lists bottom first; report topmost first
        rect = child.bounds()
        entry = {"name": child.name(), "type": child.type(), "visible": bool(child.visible()),
                 "opacity": child.opacity(), "blending": child.blendingMode(),
                 "bounds": [rect.x(), rect.y(), rect.width(), rect.height()]}
        if child.type() == "grouplayer":
            entry["children"] = _tree(child)
        out.append(entry)
    return out


def _dump_projection(doc, path):
    doc.refreshProjection()
    data = bytes(doc.pixelData(0, 0, doc.width(), doc.height()))
    with open(path, "wb") as fh:
        fh.write(data)
    return path


@_scenario
def save_psd(app, payload):
    """Build a layered picture in Krita and save it as PSD (Krita's own writer)."""
    w, h = payload["width"], payload["height"]
    doc = app.createDocument(w, h, "interop", "RGBA", "U8", "", 72.0)
    root = doc.rootNode()
    for child in root.childNodes():  # the default background layer
        child.remove()
    nodes = {}
    for spec in payload["layers"]:  # bottom first; {"name", "rect", "rgba", "parent", ...}
        if spec.get("group"):
            node = doc.createGroupLayer(spec["name"])
        else:
            node = doc.createNode(spec["name"], "paintlayer")
            x, y, rw, rh = spec["rect"]
            r, g, b, a = spec["rgba"]
            node.setPixelData(bytes([b, g, r, a]) * (rw * rh), x, y, rw, rh)
        if "opacity" in spec:
            node.setOpacity(spec["opacity"])
        if "blending" in spec:
            node.setBlendingMode(spec["blending"])
        if spec.get("hidden"):
            node.setVisible(False)
        parent = nodes[spec["parent"]] if spec.get("parent") else root
        siblings = parent.childNodes()
        parent.addChildNode(node, siblings[-1] if siblings else None)  # on top of its siblings
        nodes[spec["name"]] = node
    doc.refreshProjection()
    _dump_projection(doc, payload["projection"])
    ok = doc.saveAs(payload["path"])
    doc.waitForDone()
    tree = _tree(root)
    doc.close()
    if not ok:
        raise RuntimeError(f"Krita could not save {payload['path']}")
    return {"saved": payload["path"], "tree": tree}


@_scenario
def open_psd(app, payload):
    """Open a PSD and describe its layer tree; dump Krita's projection of it."""
    doc = app.openDocument(payload["path"])
    if doc is None:
        raise RuntimeError(f"Krita could not open {payload['path']}")
    doc.waitForDone()
    info = {"width": doc.width(), "height": doc.height(), "depth": doc.colorDepth(),
            "model": doc.colorModel(), "tree": _tree(doc.rootNode()),
            "projection": _dump_projection(doc, payload["projection"])}
    doc.close()
    return info
