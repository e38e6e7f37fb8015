"""Layered documents: what image formats read and write.

Layer pixels are ``float32`` ``(h, w, 4)`` premultiplied RGBA in [0, 1].  A
group's ``children`` are listed topmost first, as in OpenRaster's stack.xml.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Iterator, Union

import numpy as np

from .data import PixelFormat


@dataclass(frozen=True)
class Layer:
    name: str
    pixels: np.ndarray
    x: int = 0
    y: int = 0
    opacity: float = 1.0
    visible: bool = True
    composite_op: str = "svg:src-over"
    attrs: dict = field(default_factory=dict)  # other stack.xml attributes, kept on round trips


@dataclass(frozen=True)
class Group:
    name: str = ""
    children: tuple = ()
    x: int = 0
    y: int = 0
    opacity: float = 1.0
    visible: bool = True
    composite_op: str = "svg:src-over"
    isolation: str = "isolate"
    attrs: dict = field(default_factory=dict)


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
        """Flatten the visible layers (src-over; other ops approximated by src-over)."""
        def render(group: Group, ox: int, oy: int) -> np.ndarray:
            out = np.zeros((self.height, self.width, 4), np.float32)
            for child in reversed(group.children):  # bottom first
                if not child.visible:
                    continue
                if isinstance(child, Group):
                    img = render(child, ox + child.x, oy + child.y)
                else:
                    img = place(child.pixels, ox + child.x, oy + child.y, self.width, self.height)
                img = img * np.float32(child.opacity)
                out = img + out * (1.0 - img[..., 3:4])
            return out
        return np.clip(render(self.root, self.root.x, self.root.y), 0.0, 1.0)

    def replace_root(self, root: Group) -> "Document":
        return replace(self, root=root)


def place(pixels: np.ndarray, x: int, y: int, width: int, height: int) -> np.ndarray:
    """Put ``pixels`` at ``(x, y)`` on a transparent ``width x height`` canvas."""
    out = np.zeros((height, width, 4), np.float32)
    h, w = pixels.shape[:2]
    x0, y0, x1, y1 = max(x, 0), max(y, 0), min(x + w, width), min(y + h, height)
    if x1 > x0 and y1 > y0:
        out[y0:y1, x0:x1] = pixels[y0 - y:y1 - y, x0 - x:x1 - x]
    return out
