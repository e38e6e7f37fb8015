"""Layered documents: what image formats read and write.

Layer pixels are ``float32`` ``(h, w, 4)`` premultiplied RGBA in [0, 1].  A
group's ``children`` are listed topmost first, as in OpenRaster's stack.xml.

Compositing (:meth:`Document.composite`) follows the W3C compositing model
(:mod:`posecore.blend`): each node's ``composite_op`` (OpenRaster names; PSD blend
modes map onto them), ``opacity``, ``mask`` and ``clipping``; groups are isolated
(``isolation="isolate"``) or pass-through (``"auto"`` with ``svg:src-over``: the
children composite straight onto the backdrop, and the group's opacity and mask
fade between the backdrop and that result, as Photoshop's pass-through groups do).
A ``clipping`` node is clipped to the nearest non-clipping node below it (its
*base*), as in Photoshop: the clipped nodes composite onto the base alone (its
colour and alpha are their backdrop), the result takes the base's alpha and goes
onto the backdrop with the base's operation, mask and opacity.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass, field, replace
from typing import Iterator, Union

import numpy as np

from .blend import SRC_OVER, composite_op, straight
from .data import PixelFormat
from .errors import PosecoreError, PosecoreWarning
from .pixels import CanvasView


@dataclass(frozen=True)
class Mask:
    """A layer mask: grey ``(h, w)`` float32 coverage in [0, 1] placed at ``(x, y)`` on the
    canvas; ``outside`` is the coverage beyond it.  A disabled mask is kept, not applied."""

    pixels: np.ndarray
    x: int = 0
    y: int = 0
    outside: float = 1.0
    enabled: bool = True

    def canvas(self, width: int, height: int) -> np.ndarray:
        out = np.full((height, width, 1), np.float32(self.outside), np.float32)
        x0, y0 = max(self.x, 0), max(self.y, 0)
        x1 = min(self.x + self.pixels.shape[1], width)
        y1 = min(self.y + self.pixels.shape[0], height)
        if x1 > x0 and y1 > y0:
            out[y0:y1, x0:x1, 0] = self.pixels[y0 - self.y:y1 - self.y, x0 - self.x:x1 - self.x]
        return out


@dataclass(frozen=True)
class Layer:
    name: str
    pixels: np.ndarray
    x: int = 0
    y: int = 0
    opacity: float = 1.0
    visible: bool = True
    composite_op: str = SRC_OVER
    attrs: dict = field(default_factory=dict)  # other stack.xml attributes, kept on round trips
    clipping: bool = False      # clipped to the node below (PSD clipping mask)
    mask: Mask | None = None    # canvas coordinates
    #: the format's own record of this node as read (e.g. a PSD layer to copy through
    #: untouched); a format may use it only while ``pixels`` is the array it read
    source: object = field(default=None, compare=False, repr=False)


@dataclass(frozen=True)
class Group:
    name: str = ""
    children: tuple = ()
    x: int = 0
    y: int = 0
    opacity: float = 1.0
    visible: bool = True
    composite_op: str = SRC_OVER
    isolation: str = "isolate"
    attrs: dict = field(default_factory=dict)
    clipping: bool = False
    mask: Mask | None = None
    source: object = field(default=None, compare=False, repr=False)

    @property
    def pass_through(self) -> bool:
        return self.isolation == "auto" and self.composite_op == SRC_OVER


Node = Union[Layer, Group]


@dataclass(frozen=True)
class Document:
    """An image of one or more layers.

    Attributes
    ----------
    width, height : canvas size in pixels.
    root : the top-level stack.
    pixel_format : how the source stored pixels (kept for the output).
    attachments : private files carried along (e.g. posecore's rig inside an ORA), name -> bytes.
    """

    width: int
    height: int
    root: Group
    pixel_format: PixelFormat = PixelFormat()
    attachments: dict = field(default_factory=dict)
    #: the format's own record of the file as read (e.g. the PSD, for what posecore does not model)
    source: object = field(default=None, compare=False, repr=False)

    @classmethod
    def single(cls, pixels: np.ndarray, pixel_format: PixelFormat = PixelFormat(),
               name: str = "image") -> "Document":
        h, w = pixels.shape[:2]
        return cls(w, h, Group(children=(Layer(name, pixels),)), pixel_format)

    def layers(self) -> Iterator[tuple[Layer, int, int, bool]]:
        """Every paint layer, topmost first, with its canvas offset and effective visibility."""
        def walk(node, ox, oy, visible):
            if isinstance(node, Group):
                for child in node.children:
                    yield from walk(child, ox + node.x, oy + node.y, visible and node.visible)
            else:
                yield node, ox + node.x, oy + node.y, visible and node.visible
        yield from walk(self.root, 0, 0, True)

    def find_layer(self, name: str) -> Layer | None:
        for layer, *_ in self.layers():
            if layer.name == name:
                return layer
        return None

    def top_visible_layer(self) -> Layer | None:
        for layer, _, _, visible in self.layers():
            if visible:
                return layer
        return None

    def canvas_pixels(self, layer: Layer) -> np.ndarray:
        """The layer placed on a full canvas (zeros outside it)."""
        for node, ox, oy, _ in self.layers():
            if node is layer:
                return place(layer.pixels, ox, oy, self.width, self.height)
        raise KeyError(layer.name)

    def composite(self) -> np.ndarray:
        """Flatten the visible nodes (blend modes, opacity, masks, clipping, groups).

        A document of one plain canvas-sized layer whose pixels are a :class:`CanvasView`
        (a file read by windows) is its own composite: the view itself is returned."""
        only = self.root.children[0] if len(self.root.children) == 1 else None
        if isinstance(only, Layer) and isinstance(only.pixels, CanvasView) and _plain_on_canvas(self, only):
            return only.pixels
        return _render(self, self.root, self.root.x, self.root.y,
                       np.zeros((self.height, self.width, 4), np.float32))

    def baked(self, target: str = "the format") -> "Document":
        """The same picture without masks and clipping, for formats that have neither (ORA).

        A layer's enabled mask is applied to its pixels; a clipping run (a base and what
        is clipped to it) becomes one layer, the base's, holding what the run paints.
        Each change is reported in one warning; a group's mask cannot be baked and is
        refused.  Disabled masks are dropped (they show nothing), and said so.
        """
        changes: list[str] = []

        def walk(group: Group, ox: int, oy: int) -> Group:
            runs: list[list] = []  # bottom first, as _render groups them
            for child in reversed(group.children):
                if child.clipping and runs:
                    runs[-1].append(child)
                else:
                    runs.append([child])
            bases = [(run[0], run[:0:-1]) for run in reversed(runs)]  # topmost first; clipped topmost first
            result = []
            for child, above in bases:
                x, y = ox + child.x, oy + child.y
                if isinstance(child, Group) and child.mask is not None:
                    raise PosecoreError(f"cannot write group {child.name!r} to {target}: the format has no "
                                        f"layer masks (write .psd to keep it)")
                if above:
                    run = Group(children=tuple(above) + (replace(child, opacity=1.0, composite_op=SRC_OVER,
                                                                         visible=True, mask=None),), x=ox, y=oy)
                    pixels = Document(self.width, self.height, run).composite()
                    if child.mask is not None and child.mask.enabled:
                        pixels = pixels * child.mask.canvas(self.width, self.height)
                    changes.append(f"{', '.join(repr(c.name) for c in above)} merged into "
                                   f"{child.name!r} (no clipping)")
                    child = Layer(child.name, pixels.astype(np.float32), -ox, -oy, child.opacity,
                                  child.visible, child.composite_op, dict(child.attrs))
                elif isinstance(child, Group):
                    child = walk(child, x, y)
                elif child.mask is not None:
                    if child.mask.enabled:
                        canvas = place(child.pixels, x, y, self.width, self.height)
                        canvas = canvas * child.mask.canvas(self.width, self.height)
                        child = replace(child, pixels=canvas.astype(np.float32), x=-ox, y=-oy, mask=None)
                        changes.append(f"the mask of {child.name!r} applied to its pixels")
                    else:
                        child = replace(child, mask=None)
                        changes.append(f"the disabled mask of {child.name!r} dropped")
                result.append(child)
            return replace(group, children=tuple(result))

        root = walk(self.root, self.root.x, self.root.y)
        if changes:
            warnings.warn(f"{target} has no layer masks or clipping: " + "; ".join(changes),
                          PosecoreWarning, stacklevel=2)
        return replace(self, root=root)

    def replace_root(self, root: Group) -> "Document":
        return replace(self, root=root)


def _plain_on_canvas(doc: Document, layer: Layer) -> bool:
    """Whether ``layer`` shows on the canvas exactly as its pixels are (covers it, at 0,0, plainly)."""
    root = doc.root
    return (layer.visible and root.visible and layer.x + root.x == 0 and layer.y + root.y == 0
            and layer.pixels.shape[:2] == (doc.height, doc.width) and layer.opacity >= 1.0
            and root.opacity >= 1.0 and layer.mask is None and root.mask is None
            and layer.composite_op == SRC_OVER and root.composite_op == SRC_OVER and not layer.clipping)


def _render(doc: Document, group: Group, ox: int, oy: int, backdrop: np.ndarray) -> np.ndarray:
    """``group``'s children composited on ``backdrop`` (bottom first, clipping runs together)."""
    out = backdrop
    runs: list[list] = []
    for child in reversed(group.children):  # bottom first
        if child.clipping and runs:
            runs[-1].append(child)
        else:
            runs.append([child])
    for base, *clipped in runs:
        if not base.visible:
            continue  # a hidden base hides what is clipped to it
        clipped = [c for c in clipped if c.visible]
        if not clipped:
            out = _put(doc, base, ox, oy, out)
            continue
        # the clipped nodes paint on the base alone (its colour and alpha as their backdrop);
        # the result keeps the base's alpha and goes on with the base's operation, mask, opacity
        base_only = _put(doc, replace(base, opacity=1.0, composite_op=SRC_OVER, mask=None), ox, oy,
                         np.zeros_like(out))
        content = base_only
        for node in clipped:
            content = _put(doc, node, ox, oy, content)
        content = np.concatenate([straight(content) * base_only[..., 3:4], base_only[..., 3:4]], axis=-1)
        out = _blend(doc, content.astype(np.float32), base, out)
    return out


def _put(doc: Document, node, ox: int, oy: int, backdrop: np.ndarray) -> np.ndarray:
    """One node composited on ``backdrop`` with its operation, opacity and mask."""
    x, y = ox + node.x, oy + node.y
    if isinstance(node, Group):
        if node.pass_through:
            inner = _render(doc, node, x, y, backdrop)
            fade = _fade(doc, node)
            if fade is None:
                return inner
            return (backdrop + (inner - backdrop) * np.float32(fade)).astype(np.float32)
        inner = _render(doc, node, x, y, np.zeros_like(backdrop))
        return _blend(doc, inner, node, backdrop)
    h, w = node.pixels.shape[:2]
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, doc.width), min(y + h, doc.height)
    if x1 <= x0 or y1 <= y0:
        return backdrop  # no pixels on the canvas: every operation here keeps the backdrop
    src = node.pixels[y0 - y:y1 - y, x0 - x:x1 - x]
    fade = _fade(doc, node)
    if isinstance(fade, np.ndarray):
        src = src * fade[y0:y1, x0:x1]
    elif fade is not None:
        src = src * np.float32(fade)
    out = backdrop.copy()
    out[y0:y1, x0:x1] = composite_op(src, backdrop[y0:y1, x0:x1], node.composite_op)
    return out


def _fade(doc: Document, node) -> np.ndarray | float | None:
    """Opacity times the enabled mask (canvas-sized), the opacity alone, or None for 1."""
    mask = node.mask if node.mask is not None and node.mask.enabled else None
    if mask is None:
        return None if node.opacity >= 1.0 else float(node.opacity)
    return mask.canvas(doc.width, doc.height) * np.float32(node.opacity)


def _blend(doc: Document, content: np.ndarray, node, backdrop: np.ndarray) -> np.ndarray:
    """A rendered group (or clipping run) composited on ``backdrop`` as ``node`` says."""
    fade = _fade(doc, node)
    if fade is not None:
        content = content * (np.float32(fade) if isinstance(fade, float) else fade)
    return composite_op(content, backdrop, node.composite_op)


def place(pixels: np.ndarray, x: int, y: int, width: int, height: int) -> np.ndarray:
    """Put ``pixels`` at ``(x, y)`` on a transparent ``width x height`` canvas."""
    out = np.zeros((height, width, 4), np.float32)
    h, w = pixels.shape[:2]
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, width), min(y + h, height)
    if x1 > x0 and y1 > y0:
        out[y0:y1, x0:x1] = pixels[y0 - y:y1 - y, x0 - x:x1 - x]
    return out
