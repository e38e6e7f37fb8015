"""OpenRaster 0.0.5 reader and writer (zipfile + ElementTree + OpenImageIO for PNG).

Reading treats the file as hostile: ``stack.xml`` goes through defusedxml (no
entities, no DTDs), every layer ``src`` must name a PNG inside the archive, the
decompressed size is capped by ``Limits.max_archive_bytes`` (the sizes the zip
claims *and* the bytes actually inflated) and every layer's size is checked by
``Limits.check_pixels`` from its PNG header before it is decoded.  Anything
malformed raises :class:`~posecore.errors.PosecoreError` with a one-line message.
"""
from __future__ import annotations

import math
import zipfile
import zlib
from collections import Counter
from dataclasses import replace
from pathlib import Path, PurePosixPath
from xml.etree import ElementTree as ET

import defusedxml
import defusedxml.ElementTree as SafeET
import numpy as np
import OpenImageIO as oiio

from posecore.data import PixelFormat
from posecore.document import Document, Group, Layer
from posecore.errors import PosecoreError
from posecore.pixels import from_working, to_working

from .header import check_memory, layer_rows
from .png import decode_png, encode_png, png_size

MIMETYPE = b"image/openraster"
VERSION = "0.0.5"
ATTACHMENT_DIR = "posecore/"
THUMBNAIL_MAX = 256
MAX_DEPTH = 64          # nested stacks
MAX_NODES = 100_000     # stack.xml elements
MAX_OFFSET = 1 << 20    # |x|, |y| of a layer or stack, in pixels
MAX_STACK_XML = 64 * 1024 * 1024

# attributes with a field of their own; the rest go to .attrs and are written back
_LAYER_KEYS = {"src", "name", "x", "y", "opacity", "visibility", "composite-op"}
_STACK_KEYS = {"name", "x", "y", "opacity", "visibility", "composite-op", "isolation"}
_IMAGE_KEYS = {"w", "h", "version"}
# extra <image> attributes (xres, yres, ...) live in the root group's attrs under
# this prefix while Document has no attrs of its own ('/' is not legal in an XML name)
_IMAGE_PREFIX = "image/"


# --------------------------------------------------------------------------- reading

class _Reader:
    def __init__(self, path: Path, zf: zipfile.ZipFile, limits):
        self.path = path
        self.zf = zf
        self.limits = limits
        self.budget = limits.max_archive_bytes
        self.nodes = 0
        self.depth16 = False
        self.members = {info.filename: info for info in zf.infolist()}

    def fail(self, message: str) -> PosecoreError:
        return PosecoreError(f"cannot read OpenRaster file {self.path}: {message}")

    def read_member(self, name: str, what: str) -> bytes:
        """A member's bytes, counting what is actually inflated against the size cap."""
        info = self.members[name]
        out = bytearray()
        try:
            with self.zf.open(info) as f:
                while True:
                    chunk = f.read(min(1 << 20, self.budget + 1))
                    if not chunk:
                        break
                    out += chunk
                    self.budget -= len(chunk)
                    if self.budget < 0:
                        raise self.fail(
                            f"{what} inflates past the decompressed size cap of "
                            f"{self.limits.max_archive_bytes} bytes (zip bomb?; set "
                            f"POSECORE_MAX_ARCHIVE_BYTES to raise it)")
        except PosecoreError:
            raise
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError) as exc:
            raise self.fail(f"{what} is corrupt in the archive ({_first_line(exc)})") from None
        except NotImplementedError as exc:
            raise self.fail(f"{what} uses an unsupported zip compression ({_first_line(exc)})") from None
        except RuntimeError as exc:  # encrypted members
            raise self.fail(f"{what} cannot be extracted ({_first_line(exc)})") from None
        return bytes(out)

    # ---- stack.xml

    def parse_stack_xml(self) -> ET.Element:
        if "stack.xml" not in self.members:
            raise self.fail("stack.xml is missing")
        if self.members["stack.xml"].file_size > MAX_STACK_XML:
            raise self.fail(f"stack.xml is over {MAX_STACK_XML} bytes")
        data = self.read_member("stack.xml", "stack.xml")
        try:
            root = SafeET.fromstring(data)
        except defusedxml.DTDForbidden:
            raise self.fail("stack.xml declares a DTD, which is not allowed") from None
        except defusedxml.EntitiesForbidden:
            raise self.fail("stack.xml declares XML entities, which are not allowed") from None
        except defusedxml.ExternalReferenceForbidden:
            raise self.fail("stack.xml refers to external resources, which is not allowed") from None
        except defusedxml.DefusedXmlException as exc:
            raise self.fail(f"stack.xml is unsafe XML ({_first_line(exc)})") from None
        except ET.ParseError as exc:
            raise self.fail(f"stack.xml is malformed XML ({_first_line(exc)})") from None
        except (ValueError, UnicodeError) as exc:
            raise self.fail(f"stack.xml is malformed ({_first_line(exc)})") from None
        if root.tag != "image":
            raise self.fail(f"stack.xml: the root element is <{root.tag}>, expected <image>")
        return root

    # ---- attributes

    def int_attr(self, el: ET.Element, key: str, where: str, default=None, bound=None) -> int:
        raw = el.get(key)
        if raw is None:
            if default is None:
                raise self.fail(f"stack.xml: {where} has no '{key}' attribute")
            return default
        try:
            value = int(raw.strip())
        except ValueError:
            raise self.fail(f"stack.xml: {where} has {key}={raw!r}, expected a whole number") from None
        if bound is not None and abs(value) > bound:
            raise self.fail(f"stack.xml: {where} has an absurd {key}={value} (limit +-{bound})")
        return value

    def opacity(self, el: ET.Element, where: str) -> float:
        raw = el.get("opacity")
        if raw is None:
            return 1.0
        try:
            value = float(raw.strip())
        except ValueError:
            raise self.fail(f"stack.xml: {where} has opacity={raw!r}, expected a number in [0, 1]") from None
        if not math.isfinite(value):
            raise self.fail(f"stack.xml: {where} has opacity={raw!r}, expected a number in [0, 1]")
        return min(max(value, 0.0), 1.0)

    def common(self, el: ET.Element, where: str) -> dict:
        return dict(
            x=self.int_attr(el, "x", where, 0, MAX_OFFSET),
            y=self.int_attr(el, "y", where, 0, MAX_OFFSET),
            opacity=self.opacity(el, where),
            visible=el.get("visibility", "visible").strip() != "hidden",
            composite_op=el.get("composite-op", "svg:src-over").strip() or "svg:src-over",
        )

    # ---- the stack

    def stack(self, el: ET.Element, where: str, depth: int) -> Group:
        if depth > MAX_DEPTH:
            raise self.fail(f"stack.xml: stacks nested deeper than {MAX_DEPTH}")
        children = []
        for i, child in enumerate(el):
            self.nodes += 1
            if self.nodes > MAX_NODES:
                raise self.fail(f"stack.xml has more than {MAX_NODES} elements")
            if not isinstance(child.tag, str):
                continue  # comments, processing instructions
            if child.tag == "stack":
                name = child.get("name", "")
                children.append(self.stack(child, f"stack {name or i!r}", depth + 1))
            elif child.tag == "layer":
                children.append(self.layer(child, i))
            # other elements (text, filters of later drafts) are not paint layers: skipped
        return Group(name=el.get("name", ""), children=tuple(children),
                     isolation=el.get("isolation", "isolate"),
                     attrs={k: v for k, v in el.attrib.items() if k not in _STACK_KEYS},
                     **self.common(el, where))

    def layer(self, el: ET.Element, index: int) -> Layer:
        src = el.get("src")
        name = el.get("name")
        label = f"layer {name!r}" if name is not None else f"layer #{index}"
        if not src:
            raise self.fail(f"stack.xml: {label} has no 'src' attribute")
        member = self.confine(src, label)
        if name is None:
            name = PurePosixPath(member).stem
        attrs = self.common(el, label)
        pixels = self.png(member, label)
        return Layer(name=name, pixels=pixels,
                     attrs={k: v for k, v in el.attrib.items() if k not in _LAYER_KEYS}, **attrs)

    def confine(self, src: str, label: str) -> str:
        """The archive member ``src`` names, refusing anything outside the archive."""
        if "\\" in src or "\x00" in src or src.startswith("/") or ":" in src.split("/")[0]:
            raise self.fail(f"{label}: src {src!r} points outside the archive")
        parts = PurePosixPath(src).parts
        if any(p == ".." for p in parts):
            raise self.fail(f"{label}: src {src!r} points outside the archive")
        member = "/".join(p for p in parts if p != ".")
        if member not in self.members:
            raise self.fail(f"{label}: src {src!r} is missing from the archive")
        if not member.lower().endswith(".png"):
            raise self.fail(f"{label}: src {src!r} is not a PNG (OpenRaster layers are PNG files)")
        return member

    def png(self, member: str, label: str) -> np.ndarray:
        what = f"{label} ({member})"
        info = self.members[member]
        if info.file_size > self.budget:
            raise self.fail(f"{what} claims {info.file_size} bytes, over the decompressed size cap of "
                            f"{self.limits.max_archive_bytes} bytes (set POSECORE_MAX_ARCHIVE_BYTES to raise it)")
        data = self.read_member(member, what)
        width, height = png_size(data)
        if width is None:
            raise self.fail(f"{what} is not a PNG image")
        if width == 0 or height == 0:
            raise self.fail(f"{what} has zero size ({width}x{height})")
        try:
            self.limits.check_pixels(width, height, what)
        except PosecoreError as exc:
            raise self.fail(str(exc)) from None
        values, fmt = decode_png(data, lambda m: self.fail(f"{what} is corrupt: {m}"))
        if values.shape[:2] != (height, width):
            raise self.fail(f"{what} is corrupt: its header and pixels disagree on the size")
        self.depth16 |= fmt.dtype == "uint16"
        return to_working(values, fmt)

    # ---- attachments

    def attachments(self) -> dict:
        out = {}
        for name, info in self.members.items():
            if name.startswith(ATTACHMENT_DIR) and not info.is_dir():
                key = name[len(ATTACHMENT_DIR):]
                if info.file_size > self.budget:
                    raise self.fail(f"{name} claims {info.file_size} bytes, over the decompressed size cap")
                out[key] = self.read_member(name, name)
        return out


def read_ora(path: Path, limits) -> Document:
    """Read an OpenRaster file into a :class:`Document` (layers topmost first)."""
    path = Path(path)
    prefix = f"cannot read OpenRaster file {path}"
    try:
        zf = zipfile.ZipFile(path)
    except zipfile.BadZipFile:
        raise PosecoreError(f"{prefix}: it is not a zip archive") from None
    except (OSError, ValueError, EOFError) as exc:
        raise PosecoreError(f"{prefix}: {_first_line(exc)}") from None
    with zf:
        infos = zf.infolist()
        names = [i.filename for i in infos]
        seen = Counter(names)
        if len(seen) != len(names):
            dup = next(n for n in names if seen[n] > 1)
            raise PosecoreError(f"{prefix}: the archive holds {dup!r} twice")
        if "mimetype" not in names:
            raise PosecoreError(f"{prefix}: the 'mimetype' entry is missing")
        if names[0] != "mimetype":
            raise PosecoreError(f"{prefix}: 'mimetype' is not the first entry of the archive")
        claimed = sum(i.file_size for i in infos)
        if claimed > limits.max_archive_bytes:
            raise PosecoreError(
                f"{prefix}: it would inflate to {claimed} bytes, over the decompressed size cap of "
                f"{limits.max_archive_bytes} bytes (zip bomb?; set POSECORE_MAX_ARCHIVE_BYTES to raise it)")
        r = _Reader(path, zf, limits)
        if infos[0].file_size > 1024:
            raise PosecoreError(f"{prefix}: its mimetype is not {MIMETYPE.decode()!r}")
        mimetype = r.read_member("mimetype", "mimetype")
        if mimetype.strip() != MIMETYPE:
            shown = mimetype[:40].decode("utf-8", "replace")
            raise PosecoreError(f"{prefix}: its mimetype is {shown!r}, not {MIMETYPE.decode()!r}")
        image = r.parse_stack_xml()
        width = r.int_attr(image, "w", "<image>")
        height = r.int_attr(image, "h", "<image>")
        if width <= 0 or height <= 0:
            raise PosecoreError(f"{prefix}: stack.xml gives the canvas a size of {width}x{height}")
        try:
            limits.check_pixels(width, height, "the canvas")
        except PosecoreError as exc:
            raise PosecoreError(f"{prefix}: {exc}") from None
        stacks = [c for c in image if c.tag == "stack"]
        if len(stacks) != 1:
            raise PosecoreError(f"{prefix}: stack.xml must hold exactly one root <stack>, found {len(stacks)}")
        check_memory(path, width, height, layer_rows(zf, stacks[0], limits), limits)
        root = r.stack(stacks[0], "the root stack", 1)
        extra = {_IMAGE_PREFIX + k: v for k, v in image.attrib.items() if k not in _IMAGE_KEYS}
        if extra:
            root = replace(root, attrs={**root.attrs, **extra})
        attachments = r.attachments()
        fmt = PixelFormat("uint16" if r.depth16 else "uint8", 4, True)
        return Document(width, height, root, fmt, attachments)


# --------------------------------------------------------------------------- writing

def write_ora(path: Path, document: Document) -> None:
    """Write ``document`` as OpenRaster 0.0.5 exactly to ``path``."""
    path = Path(path)
    document = document.baked("OpenRaster")  # no masks or clipping in OpenRaster (PSD has them)
    depth = "uint8" if document.pixel_format.dtype == "uint8" else "uint16"
    layer_fmt = PixelFormat(depth, 4, True)
    root = document.root
    image = ET.Element("image", {"version": VERSION, "w": str(document.width), "h": str(document.height)})
    for key, value in root.attrs.items():
        if key.startswith(_IMAGE_PREFIX):
            image.set(key[len(_IMAGE_PREFIX):], str(value))
    for name in document.attachments:
        _check_attachment_name(name)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        _put(zf, "mimetype", MIMETYPE, zipfile.ZIP_STORED)  # first, uncompressed (spec)
        counter = [0]

        def stack(group: Group, parent) -> ET.Element:
            el = ET.SubElement(parent, "stack") if parent is not None else ET.Element("stack")
            _set_attrs(el, {k: v for k, v in group.attrs.items() if not k.startswith(_IMAGE_PREFIX)},
                       _STACK_KEYS)
            el.set("name", group.name)
            if group.x or group.y:
                el.set("x", str(int(group.x)))
                el.set("y", str(int(group.y)))
            _set_common(el, group)
            el.set("isolation", group.isolation)
            for child in group.children:
                if isinstance(child, Group):
                    stack(child, el)
                else:
                    layer(child, el)
            return el

        def layer(node: Layer, parent) -> None:
            src = f"data/layer{counter[0]:04d}.png"
            counter[0] += 1
            pixels = node.pixels
            if pixels.shape[0] == 0 or pixels.shape[1] == 0:
                pixels = np.zeros((1, 1, 4), np.float32)  # PNG cannot be empty
            _put(zf, src, encode_png(from_working(pixels, layer_fmt)), zipfile.ZIP_STORED)
            el = ET.SubElement(parent, "layer")
            _set_attrs(el, node.attrs, _LAYER_KEYS)
            el.set("src", src)
            el.set("name", node.name)
            el.set("x", str(int(node.x)))
            el.set("y", str(int(node.y)))
            _set_common(el, node)

        image.append(stack(root, None))
        _put(zf, "stack.xml", ET.tostring(image, encoding="UTF-8", xml_declaration=True))
        merged = document.composite()
        _put(zf, "mergedimage.png", encode_png(from_working(merged, layer_fmt)), zipfile.ZIP_STORED)
        thumb = thumbnail(merged, THUMBNAIL_MAX)
        _put(zf, "Thumbnails/thumbnail.png",
             encode_png(from_working(thumb, PixelFormat("uint8", 4, True))), zipfile.ZIP_STORED)
        for name, data in document.attachments.items():
            _put(zf, ATTACHMENT_DIR + name, bytes(data))  # rig.json -> posecore/rig.json


def _put(zf: zipfile.ZipFile, name: str, data: bytes, compress=zipfile.ZIP_DEFLATED) -> None:
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = compress
    info.external_attr = 0o100644 << 16
    zf.writestr(info, data)


def _set_attrs(el: ET.Element, attrs: dict, reserved: set) -> None:
    for key, value in attrs.items():
        if key not in reserved:
            el.set(str(key), str(value))


def _set_common(el: ET.Element, node) -> None:
    el.set("opacity", repr(float(node.opacity)))
    el.set("visibility", "visible" if node.visible else "hidden")
    el.set("composite-op", node.composite_op)


def _check_attachment_name(name: str) -> None:
    parts = PurePosixPath(name).parts if isinstance(name, str) else ()
    if (not parts or name.startswith("/") or "\\" in name or any(p in ("..", ".") for p in parts)):
        raise PosecoreError(f"cannot write attachment {name!r}: expected a relative path like 'rig.json'")


def thumbnail(pixels: np.ndarray, size: int) -> np.ndarray:
    """Premultiplied pixels scaled down to fit ``size x size`` (aspect kept; never up)."""
    h, w = pixels.shape[:2]
    if max(w, h) <= size:
        return pixels
    scale = size / max(w, h)
    tw, th = max(1, round(w * scale)), max(1, round(h * scale))
    src = oiio.ImageBuf(oiio.ImageSpec(w, h, 4, "float"))
    src.set_pixels(oiio.ROI(), np.ascontiguousarray(pixels, np.float32))
    dst = oiio.ImageBufAlgo.resize(src, roi=oiio.ROI(0, tw, 0, th, 0, 1, 0, 4))
    out = np.asarray(dst.get_pixels(oiio.FLOAT), np.float32).reshape(th, tw, 4)
    return np.clip(out, 0.0, 1.0)


def _first_line(what) -> str:
    """The first line of an exception's or an error string's text."""
    text = str(what).strip()
    if not text and isinstance(what, BaseException):
        return type(what).__name__
    return text.splitlines()[0] if text else ""
