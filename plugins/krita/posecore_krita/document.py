"""Document glue: what the docker reads from and writes into a Krita document.

Standard library and Krita's API only.  Pixels are read and written as windows
(``Node.pixelData(x, y, w, h)``): the worker asks for the rectangles it needs, the result comes
back as rectangles, so Apply on a 4K document moves what it moves on a 1K one.

Undo.  Krita records one undo step per node added to the image, and none for pixels written
into a node that is not in the image yet, nor for a layer's visibility.  So Apply builds the
whole result - a group holding the filled layer (a copy of the source with the window written
into it) and the posed parts - *outside* the image, adds an empty group with one
``addChildNode`` (the one undo step) and moves the layers into it, which records nothing: undo
takes the group out with its layers, redo brings both back; the source itself is never written.
The source is hidden beside it; :class:`Result` keeps its visibility in step with the group: when
the group leaves the document (Ctrl+Z, or deleted by hand) the source shows again, when it comes
back (redo) the source hides.
"""
from __future__ import annotations

import json

from .errors import UserError

FORMATS = {"U8": {"dtype": "uint8", "order": "BGRA"}, "U16": {"dtype": "uint16", "order": "BGRA"},
           "F16": {"dtype": "half", "order": "RGBA"}, "F32": {"dtype": "float", "order": "RGBA"}}
RIG_ANNOTATION = "posecore-rig"
RESULT_SUFFIX = " (posed)"


def check_layer(node) -> dict:
    """The worker's pixel format of a paint layer, or UserError saying why it cannot be posed."""
    if node is None:
        raise UserError("No active layer: pick the paint layer that holds the character.")
    if node.type() != "paintlayer":
        raise UserError(f"'{node.name()}' is a {node.type() or 'special layer'}; pick a paint layer.")
    if node.colorModel() != "RGBA":
        raise UserError(f"'{node.name()}' is {node.colorModel()}; posecore needs an RGB/Alpha layer "
                        "(Image > Convert Image Color Space).")
    fmt = FORMATS.get(node.colorDepth())
    if fmt is None:
        raise UserError(f"'{node.name()}' has colour depth {node.colorDepth()}, which posecore does not handle.")
    return dict(fmt)


def read_rect(node, x, y, w, h) -> bytes:
    """The node's stored pixels over a rectangle (the worker's ``read_layer``)."""
    return bytes(node.pixelData(int(x), int(y), int(w), int(h)))


def selection_window(doc):
    """Krita's global selection as ``((x, y, w, h), coverage bytes)``, or None when none."""
    sel = doc.selection()
    if sel is None or sel.width() <= 0 or sel.height() <= 0:
        return None
    rect = (sel.x(), sel.y(), sel.width(), sel.height())
    data = bytes(sel.pixelData(*rect))
    if len(data) != rect[2] * rect[3] or not data.strip(b"\x00"):
        return None
    return rect, data


def node_id(node) -> str:
    return node.uniqueId().toString()


def find_node(doc, wanted: str):
    """The node with ``uniqueId`` ``wanted`` anywhere in the document, or None."""
    if not wanted or doc is None:
        return None
    stack = list(doc.topLevelNodes())
    while stack:
        n = stack.pop()
        if node_id(n) == wanted:
            return n
        stack.extend(n.childNodes())
    return None


def _result_layers(doc, source, layers) -> list:
    """The result's layers, bottom first (not in the image yet): the filled copy of ``source``
    and the posed parts, each written over its rectangle only.

    ``layers``: the worker's Apply reply (``role``, ``name``, ``rect``, ``pixels``), parts top
    first, then the filled window.
    """
    children = []
    for entry in reversed(layers):
        x, y, w, h = entry["rect"]
        if entry["role"] == "filled":
            node = source.duplicate()
            node.setVisible(True)
        else:
            node = doc.createNode(entry["name"], "paintlayer")
            if (node.colorModel(), node.colorDepth(), node.colorProfile()) != \
                    (source.colorModel(), source.colorDepth(), source.colorProfile()):
                node.setColorSpace(source.colorModel(), source.colorDepth(), source.colorProfile())
            if node.colorDepth() != source.colorDepth():
                raise UserError(f"Krita made the new layer {node.colorDepth()}, not {source.colorDepth()}.")
        node.setName(entry["name"])
        node.setPixelData(entry["pixels"], x, y, w, h)
        children.append(node)
    return children


class Result:
    """One Apply's group in a document and the source it stands in for.

    :meth:`sync` (called from the docker's timer) follows the group: present -> the source is
    hidden, gone (undone or deleted) -> the source is visible again; only on a change, so a
    user's own visibility choices are left alone.
    """

    def __init__(self, source_id: str, group_id: str, present: bool = True):
        self.source_id, self.group_id, self.present = source_id, group_id, present

    def to_json(self) -> dict:
        return {"source": self.source_id, "group": self.group_id}

    @classmethod
    def from_json(cls, doc, data):
        if not isinstance(data, dict) or not data.get("group"):
            return None
        return cls(str(data.get("source", "")), str(data["group"]), find_node(doc, data["group"]) is not None)

    def sync(self, doc) -> str | None:
        """Follow undo / redo / deletion; returns what changed ("gone", "back") or None."""
        present = find_node(doc, self.group_id) is not None
        if present == self.present:
            return None
        self.present = present
        source = find_node(doc, self.source_id)
        if source is not None:
            source.setVisible(not present)
            doc.refreshProjection()
        return "back" if present else "gone"


def add_result(doc, source, layers) -> Result:
    """Apply's layers in one group just above ``source`` (the one undo step); the source hidden."""
    children = _result_layers(doc, source, layers)
    group = doc.createGroupLayer(source.name() + RESULT_SUFFIX)
    parent = source.parentNode() or doc.rootNode()
    if not parent.addChildNode(group, source):
        raise UserError("Krita refused to add the result layers.")
    group.setChildNodes(children)  # inside the group just added: no undo step of their own
    source.setVisible(False)
    doc.refreshProjection()
    return Result(node_id(source), node_id(group))


def remove_result(doc, result: Result) -> bool:
    """Revert: take the group out (one undo step) and show the source again."""
    group = find_node(doc, result.group_id)
    source = find_node(doc, result.source_id)
    removed = group is not None and bool(group.remove())
    result.present = False
    if source is not None:
        source.setVisible(True)
    doc.refreshProjection()
    return removed


def save_rig(doc, data: dict) -> str:
    text = json.dumps(data, sort_keys=True)
    doc.setAnnotation(RIG_ANNOTATION, "posecore rig (selection, joints, pose)", text.encode("utf-8"))
    return text


def load_rig(doc):
    """``(data, text)`` of the rig saved in the document, or ``(None, "")``."""
    try:
        if RIG_ANNOTATION not in list(doc.annotationTypes()):
            return None, ""
        text = bytes(doc.annotation(RIG_ANNOTATION)).decode("utf-8")
        return json.loads(text), text
    except Exception:
        return None, ""
