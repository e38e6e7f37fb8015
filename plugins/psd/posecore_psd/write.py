""":class:`~posecore.document.Document` -> PSD, through psd-tools.

A document read from a PSD is written back into a fresh parse of the same file,
so what posecore does not model (image resources, layer records with their
tagged blocks: type, smart objects, hidden adjustments and effects, locks,
colours...) goes through untouched: a layer whose pixels posecore did not change
is the original record, moved into place, with only the properties the document
changed set on it.  New layers (posed parts, the filled layer) are new pixel
layers.  The stored composite (the merged image data other readers show) is
posecore's own :meth:`Document.composite`.  Depth: 8 or 16 bits as the source;
a float source is written as 16 bits, with a warning.
"""
from __future__ import annotations

import base64
import io
import json
import warnings
from pathlib import Path

import numpy as np

from posecore.data import PixelFormat
from posecore.document import Document, Group, Layer, Mask
from posecore.errors import PosecoreError, PosecoreWarning
from posecore.pixels import from_working

from .read import (BLEND_MODES, GREYSCALE, PASS_THROUGH, RIG_RESOURCE, RIG_RESOURCE_NAME,
                   PsdFile, PsdNode, _opacity, layer_name)

#: posecore's operation names -> Photoshop blend mode keys (the first key of each wins)
OPS = {}
for _key, _op in BLEND_MODES.items():
    if _key != PASS_THROUGH:
        OPS.setdefault(_op, _key)
_STALE_RESOURCES = (1033, 1036)  # thumbnails of the old picture


def write_psd(path: Path, document: Document) -> None:
    from psd_tools import PSDImage
    path = Path(path)
    fmt = document.pixel_format
    depth = 8 if fmt.dtype == "uint8" else 16
    if fmt.dtype in ("half", "float"):
        warnings.warn(f"the PSD is written with 16 bits per channel: the {fmt.dtype} source's values are "
                      f"rounded to 16 bits and clipped to [0, 1]", PosecoreWarning, stacklevel=3)
    src = document.source if isinstance(document.source, PsdFile) and document.source.depth == depth else None
    grey = src.color_mode == GREYSCALE if src else fmt.channels in (1, 2)
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", module="psd_tools")
        if src is not None:
            psd = PSDImage.open(io.BytesIO(src.data))
            originals = list(psd.descendants())
            for layer in originals:
                if layer.is_group():
                    layer.clear()
            psd.clear()
            for key in _STALE_RESOURCES:
                if key in psd.image_resources:
                    del psd.image_resources[key]
        else:
            psd = PSDImage.new("LA" if grey else "RGBA", (document.width, document.height), depth=depth)
            originals = []
        writer = _Writer(psd, src, originals, PixelFormat("uint8" if depth == 8 else "uint16",
                                                          2 if grey else 4, True))
        writer.children(document.root, psd, (document.root.x, document.root.y))
        _store_composite(psd, document.composite(), writer.fmt)
        _store_attachments(psd, document.attachments)
        with open(path, "wb") as f:
            psd._record.write(f)


class _Writer:
    def __init__(self, psd, src: PsdFile | None, originals: list, fmt: PixelFormat):
        self.psd = psd
        self.src = src
        self.originals = originals
        self.fmt = fmt

    def original(self, node):
        s = node.source
        if self.src is None or not isinstance(s, PsdNode) or s.file is not self.src:
            return None
        if not 0 <= s.index < len(self.originals):
            return None
        layer = self.originals[s.index]
        if isinstance(node, Group) != layer.is_group():
            return None
        if isinstance(node, Layer) and node.pixels is not s.pixels:
            return None  # posecore changed the pixels: a new layer
        return layer

    def children(self, group: Group, container, offset) -> None:
        ox, oy = offset
        for node in reversed(group.children):  # bottom first: each lands on top of the last
            target = self.original(node)
            if isinstance(node, Group):
                if target is None:
                    target = container.create_group(name=node.name)
                else:
                    container.append(target)
                self.children(node, target, (ox + node.x, oy + node.y))
            else:
                if target is None:
                    target = self.new_layer(node, container, ox + node.x, oy + node.y)
                else:
                    container.append(target)
            self.properties(node, target)

    def new_layer(self, node: Layer, container, x: int, y: int):
        pixels = node.pixels
        if pixels.shape[0] == 0 or pixels.shape[1] == 0:
            pixels = np.zeros((1, 1, 4), np.float32)  # psd-tools writes no empty pixel layer
        values = from_working(pixels, self.fmt)
        return container.create_pixel_layer_from_array(values, name=node.name, top=int(y), left=int(x))

    def properties(self, node, target) -> None:
        """The node's name, visibility, opacity, blend mode, clipping and mask, set where they differ."""
        from psd_tools.constants import BlendMode
        if layer_name(target) != node.name:
            target.name = node.name
        if bool(target.visible) != node.visible:
            target.visible = node.visible
        if isinstance(node, Group) and node.pass_through:
            key = PASS_THROUGH
        else:
            key = OPS.get(node.composite_op)
            if key is None:
                raise PosecoreError(f"cannot write layer {node.name!r} to PSD: its operation "
                                    f"{node.composite_op!r} has no Photoshop blend mode")
        current = bytes(getattr(target.blend_mode, "value", target.blend_mode))
        if BLEND_MODES.get(current) != BLEND_MODES.get(key) or (current == PASS_THROUGH) != (key == PASS_THROUGH):
            target.blend_mode = BlendMode(key)
        if abs(_opacity(target) - node.opacity) > 0.5 / 255:
            if getattr(target, "fill_opacity", 255) not in (None, 255):
                target.fill_opacity = 255
            target.opacity = int(round(min(max(node.opacity, 0.0), 1.0) * 255))
        if bool(target.clipping) != node.clipping:
            target.clipping = node.clipping
        read_mask = node.source.mask if isinstance(node.source, PsdNode) and node.source.file is self.src else None
        if node.mask is not read_mask or (node.mask is None and target.has_mask()):
            self.mask(node.mask, target)

    def mask(self, mask: Mask | None, target) -> None:
        from PIL import Image
        if target.has_mask():
            target.remove_mask()
        if mask is None:
            return
        pixels = mask.pixels if mask.pixels.size else np.full((1, 1), mask.outside, np.float32)
        grey = np.rint(np.clip(pixels, 0.0, 1.0) * 255).astype(np.uint8)
        made = target.create_mask(Image.fromarray(grey, "L"), top=int(mask.y), left=int(mask.x))
        made.data.background_color = 255 if mask.outside >= 0.5 else 0
        made.disabled = not mask.enabled


def _store_composite(psd, composite: np.ndarray, fmt: PixelFormat) -> None:
    """posecore's composite as the file's merged image data (with its transparency)."""
    from psd_tools.api import numpy_io
    header = psd._record.header
    colour = fmt.channels - 1
    if header.channels < colour + 1:
        header.channels = colour + 1
    psd._merged_alpha = True
    info = psd._record._get_layer_info()
    if info is not None and info.layer_count > 0:
        info.layer_count = -info.layer_count  # negative: the merged data's first alpha is transparency
    values = from_working(composite, fmt).astype(np.float32) / np.float32(255 if fmt.dtype == "uint8" else 65535)
    planes = numpy_io.encode_image_data(psd, values[..., :colour], values[..., colour:])
    psd._record.image_data.set_data(planes, header)


def _store_attachments(psd, attachments: dict) -> None:
    from psd_tools.psd.image_resources import ImageResource
    resources = psd.image_resources
    if RIG_RESOURCE in resources and getattr(resources[RIG_RESOURCE], "name", "") == RIG_RESOURCE_NAME:
        del resources[RIG_RESOURCE]
    if not attachments:
        return
    table = {str(k): base64.b64encode(bytes(v)).decode("ascii") for k, v in attachments.items()}
    resources[RIG_RESOURCE] = ImageResource(key=RIG_RESOURCE, name=RIG_RESOURCE_NAME,
                                            data=json.dumps(table).encode("utf-8"))
