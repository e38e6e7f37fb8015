"""PSD -> :class:`~posecore.document.Document`, through psd-tools.

Every layer becomes a node with its name, offset, opacity (times its fill
opacity), visibility, blend mode, clipping, layer mask and group nesting.  Type,
smart-object, shape and fill layers carry the pixels the application stored
for them: posecore composites those and copies the layer itself through
untouched when it writes a PSD.  What posecore cannot composite is refused with
a one-line error naming the layer: a visible adjustment layer, layer effects,
a vector mask on a pixel layer, the dissolve mode, colour modes other than RGB
and greyscale.  Hidden ones are kept (as empty hidden layers) and copied
through, since they do not change the picture.
"""
from __future__ import annotations

import io
import json
import warnings
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from posecore.blend import SRC_OVER
from posecore.data import PixelFormat
from posecore.document import Document, Group, Layer, Mask
from posecore.errors import PosecoreError
from posecore.pixels import to_working

from .header import read_header

RIG_RESOURCE = 4400          # a plug-in resource id (Photoshop reserves 4000-4999 for plug-ins)
RIG_RESOURCE_NAME = "posecore"
RGB, GREYSCALE = 3, 1        # the colour modes posecore reads (psd_tools.constants.ColorMode)
SCALE = {8: 255.0, 16: 65535.0, 32: 1.0}

#: Photoshop blend mode keys -> posecore's operation names (OpenRaster's)
BLEND_MODES = {
    b"norm": SRC_OVER, b"pass": SRC_OVER, b"mul ": "svg:multiply", b"scrn": "svg:screen",
    b"over": "svg:overlay", b"dark": "svg:darken", b"lite": "svg:lighten",
    b"div ": "svg:color-dodge", b"idiv": "svg:color-burn", b"hLit": "svg:hard-light",
    b"sLit": "svg:soft-light", b"diff": "svg:difference", b"smud": "svg:exclusion",
    b"lddg": "svg:plus", b"hue ": "svg:hue", b"sat ": "svg:saturation", b"colr": "svg:color",
    b"lum ": "svg:luminosity", b"lbrn": "krita:linear_burn", b"fsub": "krita:subtract",
    b"fdiv": "krita:divide", b"vLit": "krita:vivid_light", b"lLit": "krita:linear light",
    b"pLit": "krita:pin_light", b"hMix": "krita:hard_mix", b"dkCl": "krita:darker color",
    b"lgCl": "krita:lighter color",
}
PASS_THROUGH = b"pass"


@dataclass(frozen=True, eq=False)
class PsdFile:
    """``Document.source`` of a document read from a PSD: the file's bytes and header."""

    data: bytes
    depth: int
    color_mode: int


@dataclass(frozen=True, eq=False)
class PsdNode:
    """``Layer.source`` / ``Group.source``: where the node sits in the file, and what was read."""

    file: PsdFile
    index: int                 # position in psd-tools' descendants() walk
    pixels: object = None      # the array read (a layer is copied through only while it is this)
    mask: object = None


def _fail(path, message: str) -> PosecoreError:
    return PosecoreError(f"cannot read PSD file {path}: {message}")


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    text = text.split("; channel replaced")[0]  # psd-tools' note on what it would have done
    return text.splitlines()[0] if text else type(exc).__name__


#: what psd-tools raises on a malformed file
PARSE_ERRORS = (ValueError, TypeError, KeyError, IndexError, EOFError, OSError, AssertionError,
                ArithmeticError, UnicodeError, NotImplementedError)


def read_psd(path: Path, limits) -> Document:
    """Read a PSD (or PSB) into a :class:`Document` (layers topmost first)."""
    from psd_tools import PSDImage
    from psd_tools.psd.parse_limits import ParseLimits

    path = Path(path)
    head = read_header(path, limits)  # sizes and caps, before psd-tools allocates anything
    if head.color_mode not in (RGB, GREYSCALE):
        names = {0: "bitmap", 2: "indexed", 4: "CMYK", 7: "multichannel", 8: "duotone", 9: "Lab"}
        raise _fail(path, f"its colour mode is {names.get(head.color_mode, head.color_mode)}; "
                          f"posecore reads RGB and greyscale PSDs")
    data = path.read_bytes()
    from psd_tools.compression import PSDDecompressionWarning
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # psd-tools' notes on what it does not read
            warnings.simplefilter("error", PSDDecompressionWarning)  # corrupt pixels are no note
            psd = PSDImage.open(io.BytesIO(data), max_alloc_bytes=limits.max_archive_bytes,
                                parse_limits=ParseLimits(max_total_bytes=limits.max_archive_bytes))
            reader = _Reader(path, psd, PsdFile(data, head.depth, head.color_mode))
            root = Group(children=reader.children(psd))
            attachments = _attachments(psd)
    except PosecoreError:
        raise
    except MemoryError:
        raise _fail(path, "out of memory decoding it") from None
    except PARSE_ERRORS as exc:
        raise _fail(path, _first_line(exc)) from None
    grey = head.color_mode == GREYSCALE
    fmt = PixelFormat(head.dtype if head.depth != 1 else "uint8", 2 if grey else 4, True)
    return Document(head.width, head.height, root, fmt, attachments, source=reader.file)


class _Reader:
    def __init__(self, path: Path, psd, file: PsdFile):
        self.path = path
        self.psd = psd
        self.file = file
        self.index = {id(layer): i for i, layer in enumerate(psd.descendants())}

    def children(self, container) -> tuple:
        return tuple(self.node(layer) for layer in reversed(list(container)))  # topmost first

    def refuse(self, layer, why: str) -> PosecoreError:
        return _fail(self.path, f"layer {layer_name(layer)!r} {why}")

    def node(self, layer):
        visible = bool(layer.is_visible())
        key = bytes(getattr(layer.blend_mode, "value", layer.blend_mode))
        op = BLEND_MODES.get(key)
        if op is None and visible:
            what = "dissolve" if key == b"diss" else key.decode("latin-1")
            raise self.refuse(layer, f"uses the blend mode {what!r}, which posecore cannot composite")
        if visible and layer.has_effects(enabled=True):
            raise self.refuse(layer, "has layer effects (styles), which posecore cannot composite; "
                                     "rasterize the layer style or hide the effects")
        if visible and layer.has_vector_mask() and layer.kind in ("pixel", "group"):
            raise self.refuse(layer, "has a vector mask, which posecore cannot composite; rasterize it")
        common = dict(name=layer_name(layer), visible=bool(layer.visible), composite_op=op or SRC_OVER,
                      opacity=_opacity(layer), clipping=bool(layer.clipping))
        mask = self.mask(layer)
        index = self.index[id(layer)]
        if layer.is_group():
            return Group(children=self.children(layer), isolation="auto" if key == PASS_THROUGH else "isolate",
                         mask=mask, source=PsdNode(self.file, index, mask=mask), **common)
        if _is_adjustment(layer):
            if visible:
                raise self.refuse(layer, "is an adjustment layer, which posecore cannot composite; "
                                         "merge or hide it")
            empty = np.zeros((0, 0, 4), np.float32)
            return Layer(pixels=empty, x=layer.left, y=layer.top,
                         source=PsdNode(self.file, index, empty, mask), mask=mask, **common)
        pixels = self.pixels(layer)
        return Layer(pixels=pixels, x=layer.left, y=layer.top, mask=mask,
                     source=PsdNode(self.file, index, pixels, mask), **common)

    def pixels(self, layer) -> np.ndarray:
        if layer.width == 0 or layer.height == 0:
            return np.zeros((0, 0, 4), np.float32)
        try:
            values = layer.numpy()
        except PARSE_ERRORS + (zlib.error, Warning) as exc:
            raise self.refuse(layer, f"has corrupt pixel data ({_first_line(exc)})") from None
        if values is None:
            if layer.kind == "pixel" or not layer.is_visible():
                return np.zeros((0, 0, 4), np.float32)
            raise self.refuse(layer, f"is a {layer.kind} layer without stored pixels; rasterize it")
        grey = self.file.color_mode == GREYSCALE
        colour = 1 if grey else 3
        if values.shape[2] not in (colour, colour + 1):
            raise self.refuse(layer, f"has {values.shape[2]} channels, expected {colour} or {colour + 1}")
        depth = self.file.depth
        if depth in (8, 16):
            stored = np.rint(values * SCALE[depth]).astype(np.uint8 if depth == 8 else np.uint16)
            fmt = PixelFormat("uint8" if depth == 8 else "uint16", values.shape[2], values.shape[2] > colour)
        else:
            stored = values.astype(np.float32)
            fmt = PixelFormat("float", values.shape[2], values.shape[2] > colour)
        return to_working(stored, fmt)

    def mask(self, layer) -> Mask | None:
        m = layer.mask if layer.has_mask() else None
        if m is None:
            return None
        outside, enabled = m.background_color / 255.0, not m.disabled
        try:
            values = layer.numpy("mask", real_mask=False) if m.width and m.height else None
        except PARSE_ERRORS + (zlib.error, Warning) as exc:
            raise self.refuse(layer, f"has a corrupt mask ({_first_line(exc)})") from None
        if values is None:
            return Mask(np.zeros((0, 0), np.float32), 0, 0, outside, enabled)
        grey = values[..., 0].astype(np.float32)
        depth = self.file.depth
        if depth in (8, 16):
            grey = (np.rint(grey * SCALE[depth]) / np.float32(SCALE[depth])).astype(np.float32)
        return Mask(grey, m.left, m.top, outside, enabled)


def layer_name(layer) -> str:
    """The layer's name (Krita ends its Unicode names with a NUL)."""
    return str(layer.name).rstrip("\x00")


def _is_adjustment(layer) -> bool:
    from psd_tools.api.layers import AdjustmentLayer
    return isinstance(layer, AdjustmentLayer)


def _opacity(layer) -> float:
    fill = getattr(layer, "fill_opacity", 255)
    fill = 255 if fill is None else fill
    return (layer.opacity / 255.0) * (fill / 255.0)


def _attachments(psd) -> dict:
    """posecore's private files (the rig record), kept in one plug-in image resource."""
    resources = psd.image_resources
    if RIG_RESOURCE not in resources:
        return {}
    block = resources[RIG_RESOURCE]
    if getattr(block, "name", "") != RIG_RESOURCE_NAME:
        return {}  # another plug-in's resource with the same id
    import base64
    try:
        table = json.loads(bytes(block.data).decode("utf-8"))
        return {str(k): base64.b64decode(v) for k, v in table.items()}
    except (ValueError, TypeError, AttributeError) as exc:
        raise PosecoreError(f"the posecore rig record inside the PSD is malformed: {exc}") from None


def stored_composite(path: Path, limits) -> np.ndarray:
    """The composite the PSD stores (its merged image data), as working pixels."""
    from psd_tools import PSDImage
    head = read_header(Path(path), limits)
    psd = PSDImage.open(Path(path))
    values = psd.numpy()
    colour = 1 if head.color_mode == GREYSCALE else 3
    alpha = values.shape[2] > colour
    if head.depth in (8, 16):
        stored = np.rint(values * SCALE[head.depth]).astype(np.uint8 if head.depth == 8 else np.uint16)
        return to_working(stored, PixelFormat(head.dtype, values.shape[2], alpha))
    return to_working(values.astype(np.float32), PixelFormat("float", values.shape[2], alpha))
