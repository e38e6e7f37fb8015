"""PSD files for the tests, written by hand (no psd-tools), so the reader is checked
against bytes it did not produce.  ``psd_encode`` makes a minimal layered RGBA PSD."""
from __future__ import annotations

import struct

import numpy as np


def psd_encode(width, height, composite, layers, depth=8, blend=None, opacity=None, hidden=(),
               clipping=(), tagged=None, lr16=False) -> bytes:
    """A minimal layered RGBA PSD (raw channel data).

    ``layers``: (name, x, y, values) bottom first, straight RGBA at ``depth``;
    ``blend`` / ``opacity``: per-name blend mode keys (b"mul ") and opacities (0-255);
    ``hidden`` / ``clipping``: names of hidden / clipped layers;
    ``tagged``: per-name extra tagged blocks {key: data} (e.g. an adjustment's ``nvrt``);
    ``lr16``: keep the layers in an ``Lr16`` tagged block, as Photoshop does for 16-bit files.
    """
    dt = ">u2" if depth == 16 else "u1"
    blend, opacity, tagged = blend or {}, opacity or {}, tagged or {}

    def planes(values):
        return [values[..., c].astype(dt).tobytes() for c in range(4)]

    records, channel_data = b"", b""
    for name, x, y, values in layers:
        h, w = values.shape[:2]
        data = planes(values)
        ids = (0, 1, 2, -1)
        rec = struct.pack(">iiiiH", y, x, y + h, x + w, 4)
        for cid, plane in zip(ids, data):
            rec += struct.pack(">hI", cid, len(plane) + 2)
        flags = 2 if name in hidden else 0
        rec += b"8BIM" + blend.get(name, b"norm") + struct.pack(
            ">BBBB", opacity.get(name, 255), 1 if name in clipping else 0, flags, 0)
        pname = name.encode("latin-1")
        pname = bytes([len(pname)]) + pname
        pname += b"\x00" * (-len(pname) % 4)
        extra = struct.pack(">I", 0) + struct.pack(">I", 0) + pname
        for key, body in tagged.get(name, {}).items():
            body += b"\x00" * (-len(body) % 2)
            extra += b"8BIM" + key + struct.pack(">I", len(body)) + body
        rec += struct.pack(">I", len(extra)) + extra
        records += rec
        for plane in data:
            channel_data += struct.pack(">H", 0) + plane
    info = struct.pack(">h", -len(layers)) + records + channel_data
    info += b"\x00" * (len(info) % 2)
    if lr16:
        info += b"\x00" * (-len(info) % 4)
        mask_section = struct.pack(">II", 0, 0) + b"8BIMLr16" + struct.pack(">I", len(info)) + info
    else:
        mask_section = struct.pack(">I", len(info)) + info + struct.pack(">I", 0)
    out = b"8BPS" + struct.pack(">H", 1) + b"\x00" * 6
    out += struct.pack(">HIIHH", 4, height, width, depth, 3)
    out += struct.pack(">I", 0) + struct.pack(">I", 0)
    out += struct.pack(">I", len(mask_section)) + mask_section
    out += struct.pack(">H", 0) + b"".join(planes(composite))
    return out


def straight_over(top, bottom):
    """src-over of two straight uint8 RGBA arrays, straight uint8 out (for expected composites)."""
    t, b = top.astype(np.float64) / 255, bottom.astype(np.float64) / 255
    a = t[..., 3:] + b[..., 3:] * (1 - t[..., 3:])
    c = np.where(a > 0, (t[..., :3] * t[..., 3:] + b[..., :3] * b[..., 3:] * (1 - t[..., 3:])) / np.where(a > 0, a, 1), 0)
    return np.rint(np.concatenate([c, a], axis=-1) * 255).astype(np.uint8)


def drop_shadow_block(master=True) -> bytes:
    """An ``lfx2`` tagged block: one present, enabled drop shadow under the master fx switch."""
    from psd_tools.psd.descriptor import Bool, Descriptor, DescriptorBlock2
    shadow = Descriptor(classID=b"DrSh")
    shadow[b"enab"] = Bool(True)
    shadow[b"present"] = Bool(True)
    fx = DescriptorBlock2(version=0, classID=b"null")
    fx[b"masterFXSwitch"] = Bool(master)
    fx[b"DrSh"] = shadow
    return fx.tobytes()


def type_and_smart_object_blocks() -> tuple[bytes, bytes]:
    """A ``TySh`` (type layer) and a ``SoLd`` (smart object) tagged block, minimal but valid."""
    from psd_tools.psd.descriptor import DescriptorBlock, String
    from psd_tools.psd.tagged_blocks import SmartObjectLayerData, TypeToolObjectSetting
    text = DescriptorBlock(classID=b"TxLr")
    text[b"Txt "] = String("Hello")
    tysh = TypeToolObjectSetting(version=1, transform=(1.0, 0.0, 0.0, 1.0, 2.0, 2.0), text_version=50,
                                 text_data=text, warp_version=1, warp=DescriptorBlock(classID=b"warp"),
                                 left=0, top=0, right=4, bottom=4)
    placed = DescriptorBlock(classID=b"null")
    placed[b"Idnt"] = String("posecore-test")
    return tysh.tobytes(), SmartObjectLayerData(data=placed).tobytes()
