"""GIMP glue: the image's paths, pixel windows out of GIMP buffers and result layers back in.

Only windows travel: rectangles of the layer are read out of GIMP's buffer when posecore's
worker asks for them, and the posed part and the filled window are written back as rectangles;
the rest of the layer never leaves GIMP (the filled layer starts as a copy of the source layer
made by GIMP itself).  Pixels travel as straight RGBA in the image's own component
type and tone curve (8/16/32-bit integer, half, float), so nothing is lost on the way.
"""
from __future__ import annotations

import contextlib

import gi
gi.require_version("Gimp", "3.0")
gi.require_version("Gegl", "0.4")
from gi.repository import Gegl, Gimp  # noqa: E402

from pathpick import PathInfo, UserError  # noqa: E402

#: GIMP component type -> (babl component, posecore dtype, bytes per component)
COMPONENTS = {"U8": ("u8", "uint8", 1), "U16": ("u16", "uint16", 2), "U32": ("float", "float", 4),
              "HALF": ("half", "half", 2), "FLOAT": ("float", "float", 4),
              "DOUBLE": ("float", "float", 4)}
#: GIMP tone curve -> babl's RGBA model name (straight alpha)
CURVES = {"LINEAR": "RGBA", "NON_LINEAR": "R'G'B'A", "PERCEPTUAL": "R~G~B~A"}


class Rect(tuple):
    """(x, y, w, h) in image pixels."""

    def __new__(cls, x, y, w, h):
        return super().__new__(cls, (int(x), int(y), max(int(w), 0), max(int(h), 0)))

    x = property(lambda r: r[0])
    y = property(lambda r: r[1])
    w = property(lambda r: r[2])
    h = property(lambda r: r[3])

    @classmethod
    def bounds(cls, x0, y0, x1, y1):
        return cls(x0, y0, x1 - x0, y1 - y0)

    def union(self, other) -> "Rect":
        if not other.w or not other.h:
            return self
        x0, y0 = min(self.x, other.x), min(self.y, other.y)
        return Rect.bounds(x0, y0, max(self.x + self.w, other.x + other.w),
                           max(self.y + self.h, other.y + other.h))

    def clip(self, other) -> "Rect":
        x0, y0 = max(self.x, other.x), max(self.y, other.y)
        return Rect.bounds(x0, y0, max(x0, min(self.x + self.w, other.x + other.w)),
                           max(y0, min(self.y + self.h, other.y + other.h)))

    def gegl(self):
        return Gegl.Rectangle.new(self.x, self.y, self.w, self.h)


# ------------------------------------------------------------------------ paths

def stroke_anchors(path, stroke_id):
    """The anchors of one stroke: control points come as (control, anchor, control) triples."""
    _, points, closed = path.stroke_get_points(stroke_id)
    return tuple((points[i], points[i + 1]) for i in range(2, len(points) - 1, 6)), bool(closed)


def path_infos(image):
    """Every path of ``image`` as a :class:`PathInfo` (anchors per stroke, age by tattoo)."""
    out = []
    for path in image.get_paths():
        strokes, closed = [], []
        for stroke_id in path.get_strokes():
            anchors, is_closed = stroke_anchors(path, stroke_id)
            strokes.append(anchors)
            closed.append(is_closed)
        out.append(PathInfo(path.get_id(), path.get_tattoo(), path.get_name(), tuple(strokes),
                            tuple(closed)))
    return out


# ------------------------------------------------------------------------ pixels

def pixel_format(image):
    """(babl format of straight RGBA in the image's precision, posecore dtype, bytes per pixel)."""
    nick = image.get_precision().value_nick.upper().replace("-", "_")    # e.g. U8_NON_LINEAR
    comp, _, curve = nick.partition("_")
    babl, dtype, size = COMPONENTS.get(comp, COMPONENTS["FLOAT"])
    return f"{CURVES.get(curve, 'RGBA')} {babl}", dtype, 4 * size


def layer_rect(layer) -> Rect:
    _, ox, oy = layer.get_offsets()
    return Rect(ox, oy, layer.get_width(), layer.get_height())


def selection_rect(image, layer) -> Rect:
    """The selection's bounds within the layer, in image pixels; UserError when empty."""
    _, non_empty, x1, y1, x2, y2 = Gimp.Selection.bounds(image)
    box = Rect.bounds(x1, y1, x2, y2).clip(layer_rect(layer)) if non_empty else Rect(0, 0, 0, 0)
    if not box.w or not box.h:
        raise UserError("posecore: error: nothing is selected on this layer: select the part to move "
                        "first (any selection tool)")
    return box


def write_rect(drawable, rect: Rect, fmt: str, data) -> None:
    """Write ``data`` (rows of ``rect``, image pixels) into ``drawable`` directly (no undo)."""
    ox, oy = drawable.get_offsets()[1:]
    buf = drawable.get_buffer()
    buf.set(Gegl.Rectangle.new(rect.x - ox, rect.y - oy, rect.w, rect.h), fmt, bytes(data))
    buf.flush()
    drawable.update(rect.x - ox, rect.y - oy, rect.w, rect.h)


def new_layer(image, like, name: str, rect: Rect, fmt: str, data, below):
    """A layer of ``rect`` holding ``data`` with ``like``'s mode and opacity, just above ``below``."""
    layer = Gimp.Layer.new(image, name, rect.w, rect.h, like.type_with_alpha(), like.get_opacity(),
                           like.get_mode())
    image.insert_layer(layer, below.get_parent(), image.get_item_position(below))
    layer.set_offsets(rect.x, rect.y)
    write_rect(layer, rect, fmt, data)
    return layer


def copy_layer(image, source, name: str, below):
    """A copy of ``source`` made inside GIMP (no pixel leaves it), just above ``below``."""
    layer = source.copy()
    image.insert_layer(layer, below.get_parent(), image.get_item_position(below))
    layer.set_name(name)
    if not layer.has_alpha():
        layer.add_alpha()
    return layer


def cover(layer, source) -> None:
    """Grow ``layer`` to cover at least ``source``'s area (transparent outside its pixels).

    A posed part comes back as a patch; as a layer at least the source's size it behaves like the
    filled layer (and survives GIMP 3.0's OpenRaster export, which misplaces offset layers).
    """
    box = layer_rect(layer).union(layer_rect(source))
    ox, oy = layer.get_offsets()[1:]
    if tuple(box) != tuple(layer_rect(layer)):
        layer.resize(box.w, box.h, ox - box.x, oy - box.y)


def replace_rect(image, layer, rect: Rect, fmt: str, data) -> None:
    """Replace ``rect`` of ``layer`` undoably (shadow buffer merged inside a rectangle selection)."""
    if not layer.has_alpha():
        layer.add_alpha()
    saved = None if Gimp.Selection.is_empty(image) else Gimp.Selection.save(image)
    try:
        image.select_rectangle(Gimp.ChannelOps.REPLACE, rect.x, rect.y, rect.w, rect.h)
        ox, oy = layer.get_offsets()[1:]
        shadow = layer.get_shadow_buffer()
        shadow.set(Gegl.Rectangle.new(rect.x - ox, rect.y - oy, rect.w, rect.h), fmt, bytes(data))
        shadow.flush()
        layer.merge_shadow(True)
        layer.update(rect.x - ox, rect.y - oy, rect.w, rect.h)
    finally:
        if saved is not None:
            image.select_item(Gimp.ChannelOps.REPLACE, saved)
            image.remove_channel(saved)
        else:
            Gimp.Selection.none(image)


@contextlib.contextmanager
def progress_bar(title: str):
    """GIMP's progress bar for one job: yields the ``progress(fraction, message)`` callback the
    posecore worker's replies drive; the bar ends however the job ends."""
    Gimp.progress_init(title)

    def progress(fraction, message=""):
        Gimp.progress_update(max(0.0, min(1.0, fraction)))
        if message:
            Gimp.progress_set_text(f"{title}: {message}")
    try:
        yield progress
    finally:
        Gimp.progress_end()


def image_procedure(plugin, name: str, run, *, label: str, menu: str, blurb: str, help_text: str,
                    year: str):
    """A posecore procedure on an image's drawable: registered, in its menu, documented."""
    procedure = Gimp.ImageProcedure.new(plugin, name, Gimp.PDBProcType.PLUGIN, run, None)
    procedure.set_image_types("RGB*, GRAY*")
    procedure.set_sensitivity_mask(Gimp.ProcedureSensitivityMask.DRAWABLE)
    procedure.set_menu_label(label)
    procedure.add_menu_path(menu)
    procedure.set_documentation(blurb, help_text, name)
    procedure.set_attribution("posecore", "posecore", year)
    return procedure
