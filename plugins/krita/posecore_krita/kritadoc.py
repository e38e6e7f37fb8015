"""Moving pixels between Krita documents and posecore.

Krita's ``Node.pixelData`` gives straight-alpha pixels of the node's colour
space: integer depths (U8, U16) in BGRA order, float depths (F16, F32) in
RGBA order.  posecore works on premultiplied float32 RGBA; the conversion
uses posecore's own :mod:`posecore.pixels`, so the posed layers keep the
source's bit depth.
"""
from __future__ import annotations

import json

import numpy as np

from .errors import UserError

DEPTHS = {"U8": (np.uint8, "uint8"), "U16": (np.uint16, "uint16"),
          "F16": (np.float16, "half"), "F32": (np.float32, "float")}
RIG_ANNOTATION = "posecore-rig"


def _fmt(depth):
    from posecore.data import PixelFormat
    return PixelFormat(DEPTHS[depth][1], 4, True)


def check_layer(node) -> None:
    if node is None:
        raise UserError("no active layer: pick the paint layer that holds the character")
    if node.type() != "paintlayer":
        raise UserError(f"'{node.name()}' is a {node.type() or 'special layer'}; pick a paint layer")
    if node.colorModel() != "RGBA":
        raise UserError(f"'{node.name()}' is {node.colorModel()}; posecore needs an RGB/Alpha layer "
                        "(Image > Convert Image Color Space)")
    if node.colorDepth() not in DEPTHS:
        raise UserError(f"'{node.name()}' has colour depth {node.colorDepth()}, which posecore does not handle")


def stored_pixels(doc, node) -> np.ndarray:
    """The node's pixels over the whole canvas as stored, RGBA channel order, straight alpha."""
    w, h = doc.width(), doc.height()
    dtype = DEPTHS[node.colorDepth()][0]
    raw = np.frombuffer(bytes(node.pixelData(0, 0, w, h)), dtype=dtype).reshape(h, w, 4)
    if np.issubdtype(dtype, np.integer):
        raw = raw[..., [2, 1, 0, 3]]  # BGRA -> RGBA
    return np.ascontiguousarray(raw)


def read_layer(doc, node) -> np.ndarray:
    """The node as posecore working pixels (H, W, 4) premultiplied float32."""
    check_layer(node)
    from posecore.pixels import to_working
    return to_working(stored_pixels(doc, node), _fmt(node.colorDepth()))


def to_krita_bytes(pixels: np.ndarray, depth: str) -> bytes:
    from posecore.pixels import from_working
    stored = from_working(np.asarray(pixels, np.float32), _fmt(depth))
    if np.issubdtype(stored.dtype, np.integer):
        stored = stored[..., [2, 1, 0, 3]]  # RGBA -> BGRA
    return np.ascontiguousarray(stored).tobytes()


def read_selection(doc) -> np.ndarray | None:
    """Krita's global selection as coverage (H, W) float32 in [0, 1], or None when nothing is selected."""
    sel = doc.selection()
    if sel is None:
        return None
    w, h = doc.width(), doc.height()
    raw = np.frombuffer(bytes(sel.pixelData(0, 0, w, h)), np.uint8)
    if raw.size != w * h:
        return None
    cov = raw.reshape(h, w).astype(np.float32) / 255.0
    return cov if (cov > 0).any() else None


def find_node(doc, node_id: str):
    """The node with ``uniqueId`` ``node_id`` anywhere in the document, or None."""
    def walk(nodes):
        for n in nodes:
            if n.uniqueId().toString() == node_id:
                return n
            found = walk(n.childNodes())
            if found is not None:
                return found
        return None
    return walk(doc.topLevelNodes()) if node_id else None


def node_id(node) -> str:
    return node.uniqueId().toString()


def write_result(doc, source, composition, previous_ids=()) -> list[str]:
    """Put a posecore Composition into ``doc`` as new paint layers above ``source``.

    The posed parts (top first) and the filled layer land just above the
    source, with the source's bit depth; the source is hidden, never changed.
    Layers from a previous Apply (``previous_ids``) are removed first, so
    re-applying replaces the result.  Returns the new layers' ids.
    """
    for old in previous_ids:
        n = find_node(doc, old)
        if n is not None and node_id(n) != node_id(source):
            n.remove()
    depth = source.colorDepth()
    w, h = doc.width(), doc.height()
    parent = source.parentNode()
    if parent is None:
        parent = doc.rootNode()
    filled = composition.filled
    if isinstance(filled, (tuple, list)):
        filled = filled[0]
    layers = [filled] + list(composition.parts)  # bottom first (spec order: later parts on top)
    above = source
    ids = []
    for layer in layers:
        node = doc.createNode(layer.name, "paintlayer")
        if (node.colorModel(), node.colorDepth(), node.colorProfile()) != \
                (source.colorModel(), depth, source.colorProfile()):
            node.setColorSpace(source.colorModel(), depth, source.colorProfile())
        if node.colorDepth() != depth:
            raise UserError(f"Krita made the new layer {node.colorDepth()}, not {depth}")
        if not parent.addChildNode(node, above):
            raise UserError("Krita refused to add the result layer")
        canvas = _canvas(composition, layer, w, h)
        node.setPixelData(to_krita_bytes(canvas, depth), 0, 0, w, h)
        ids.append(node_id(node))
        above = node
    source.setVisible(False)
    doc.refreshProjection()
    doc.waitForDone()
    return list(reversed(ids))  # top first


def revert(doc, source, ids) -> int:
    """Undo an Apply: remove its layers (by id) and show the source again; returns how many went."""
    removed = 0
    for old in ids:
        n = find_node(doc, old)
        if n is not None and node_id(n) != node_id(source):
            n.remove()
            removed += 1
    source.setVisible(True)
    doc.refreshProjection()
    doc.waitForDone()
    return removed


def _canvas(composition, layer, w, h):
    document = composition.document
    try:
        return document.canvas_pixels(layer)
    except KeyError:
        from posecore.document import place
        return place(layer.pixels, layer.x, layer.y, w, h)


def save_rig(doc, data: dict) -> None:
    doc.setAnnotation(RIG_ANNOTATION, "posecore rig (selection, joints, pose)",
                      json.dumps(data).encode("utf-8"))


def load_rig(doc) -> dict | None:
    try:
        if RIG_ANNOTATION not in list(doc.annotationTypes()):
            return None
        return json.loads(bytes(doc.annotation(RIG_ANNOTATION)).decode("utf-8"))
    except Exception:
        return None
