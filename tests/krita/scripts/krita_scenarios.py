"""Scenarios that run inside the real Krita (``kritarunner -s krita_scenarios -f NAME``).

Each reads its payload from ``$POSECORE_TEST_IN`` and writes ``{"ok": ..., ...}`` to
``$POSECORE_TEST_OUT``.  They drive the installed plugin (``posecore_krita`` from the test's
resource folder) below its Qt widgets: a Krita document and selection, the docker's posing session
(:class:`posecore_krita.posing.Posing`) with posecore's worker process behind it.  (The GUI test,
``test_krita_gui.py``, does the same through Krita's real window with the mouse.)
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


def _pump(posing, until, timeout=600.0):
    import time
    t0 = time.time()
    while not until():
        _process_events(2)
        posing.tick()
        if time.time() - t0 > timeout:
            raise TimeoutError("the worker did not answer")
        time.sleep(0.01)
    posing.tick()


HEAVY = ("numpy", "scipy", "numba", "OpenImageIO", "posecore")


def _heavy():
    import sys
    return sorted(m for m in sys.modules if m.split(".")[0] in HEAVY)


# ---------------------------------------------------------------------- scenarios

@_scenario
def probe(payload):
    import sys
    from posecore_krita.service import Service
    before = _heavy()
    service = Service()
    service.ready.wait(300)
    info = dict(service.info)
    service.close()
    return {"krita": _app().version(), "python": sys.version.split()[0], "error": service.error,
            "fills": info.get("fills"), "heavy_before": before, "heavy_after": _heavy()}


@_scenario
def missing_python(payload):
    import json as _json
    from posecore_krita import service as svc
    out = {}
    for case, config in payload["configs"].items():
        path = Path(payload["dir"]) / f"{case}.json"
        path.write_text(_json.dumps(config))
        svc.CONFIG = path
        s = svc.Service()
        s.ready.wait(120)
        out[case] = {"ok": s.client is not None, "message": s.error}
        s.close()
    return out


@_scenario
def pose_document(payload):
    """Both arms of the sample posed through the docker's session at a bit depth; layers saved."""
    import site
    site.addsitedir(payload["site"])  # the test's own numpy / Pillow (the plugin imports neither)
    import numpy as np
    from PIL import Image
    from posecore_krita import document as kdoc
    from posecore_krita.posing import Posing
    from posecore_krita.service import Service
    depth, out = payload["depth"], Path(payload["out"])
    out.mkdir(parents=True, exist_ok=True)
    doc, node = _sample_document(payload["sample"], depth, "kid")
    spec = json.loads(Path(payload["spec"]).read_text())
    posing = Posing(Service())
    posing.service.ready.wait(300)
    posing.attach(doc, node)
    _pump(posing, lambda: not posing.jobs.busy())
    before = _digest(node, doc)
    for raw, mask in zip(spec["parts"], payload["masks"]):  # bottom first; the docker adds on top
        cov = np.asarray(Image.open(mask).convert("L"), np.float32) / 255.0
        _set_selection(doc, cov)
        posing.use_selection(doc)
        part = posing.rig.part
        part.name = raw["name"]
        for x, y in raw["bones"]:
            posing.rig.add_joint(x, y)
        posing.rig_part()
        _pump(posing, lambda: part.status != "building" and not posing.jobs.busy())
        assert part.status == "ready", posing.message
        part.pose = [tuple(p) for p in raw["pose"]]
        part.mode = raw.get("mode", "natural")
    posing.request_preview()
    _pump(posing, lambda: not posing.jobs.busy())
    posing.apply()
    _pump(posing, lambda: posing.result is not None and not posing.jobs.busy())
    group = kdoc.find_node(doc, posing.result.group_id)
    layers = {}
    for child in group.childNodes():
        raw = bytes(child.pixelData(0, 0, doc.width(), doc.height()))
        path = out / f"layer-{len(layers)}.bin"
        path.write_bytes(raw)
        layers[child.name()] = {"path": str(path), "depth": child.colorDepth()}
    proj = out / "projection.bin"
    doc.refreshProjection()
    doc.waitForDone()
    proj.write_bytes(bytes(doc.pixelData(0, 0, doc.width(), doc.height())))
    result = {"depth": depth, "layers": layers, "projection": str(proj), "message": posing.message,
              "nodes": _nodes(doc), "source_same": _digest(node, doc) == before,
              "source_visible": bool(node.visible()), "size": [doc.width(), doc.height()],
              "poses": {p.name: [list(j) for j in p.pose] for p in posing.rig.parts},
              "bones": {p.name: [list(j) for j in p.bones] for p in posing.rig.parts},
              "modes": {p.name: p.mode for p in posing.rig.parts}}
    posing.revert()
    result["reverted"] = {"nodes": _nodes(doc), "source_visible": bool(node.visible()),
                          "source_same": _digest(node, doc) == before}
    posing.close()
    posing.service.close()
    return result



@_scenario
def apply_scale(payload):
    """The left arm applied on the sample and on the sample pasted on a larger canvas: the
    pixels Krita sends the worker and the Apply's wall time, per canvas."""
    import site
    import time
    site.addsitedir(payload["site"])
    import numpy as np
    from PIL import Image
    from posecore_krita.posing import Posing
    from posecore_krita.service import Service
    spec = json.loads(Path(payload["spec"]).read_text())
    raw = spec["parts"][0]
    src = np.asarray(Image.open(payload["sample"]).convert("RGBA"))
    cov = np.asarray(Image.open(payload["mask"]).convert("L"))
    out = {}
    service = Service()
    service.ready.wait(300)
    for size in payload["sizes"]:
        doc = _app().createDocument(size, size, f"c{size}", "RGBA", "U8", "", 72.0)
        node = doc.topLevelNodes()[0]
        canvas = np.zeros((size, size, 4), np.uint8)
        canvas[:src.shape[0], :src.shape[1]] = src
        node.setPixelData(np.ascontiguousarray(canvas[..., [2, 1, 0, 3]]).tobytes(), 0, 0, size, size)
        sel = np.zeros((size, size), np.float32)
        sel[:cov.shape[0], :cov.shape[1]] = cov / 255.0
        _set_selection(doc, sel)
        posing = Posing(service)
        posing.attach(doc, node)
        reads = []
        plain_read = posing.read_layer
        posing.read_layer = lambda x, y, w, h: reads.append(w * h) or plain_read(x, y, w, h)
        posing.use_selection(doc)
        part = posing.rig.part
        for x, y in raw["bones"]:
            posing.rig.add_joint(x, y)
        posing.rig_part()
        _pump(posing, lambda: part.status != "building" and not posing.jobs.busy())
        part.pose = [tuple(p) for p in raw["pose"]]
        t0 = time.perf_counter()
        posing.apply()
        _pump(posing, lambda: posing.result is not None and not posing.jobs.busy())
        out[str(size)] = {"apply_s": time.perf_counter() - t0, "pixels_read": sum(reads),
                          "reads": len(reads), "message": posing.message}
        posing.close()
        doc.close()
    service.close()
    return out


def _digest(node, doc):
    return hashlib.sha256(bytes(node.pixelData(0, 0, doc.width(), doc.height()))).hexdigest()
