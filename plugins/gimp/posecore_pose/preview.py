"""The dialog's preview: the part of the image around the bones, drawn with cairo.

Shows the layer, the selection (tinted, until the first pose arrives), the rest cage and bones
(dashed), the posed cage and bones (solid, joints as handles) and the posed result: the layer
with the part taken off and the posed part over it, as the worker renders them (the vacated area
shows as transparent until OK fills it; while dragging a large part the worker may send a
half-resolution draft, and the full frame when the mouse is released).  Joints are dragged with the mouse; the preview reports
every move to ``on_drag(k, (x, y), ik)`` in image pixels and the end of a drag to
``on_release()``.  Coordinates: image pixel (col, row) covers [col, col+1) x [row, row+1).

:class:`Canvas` holds the framed rectangle of the layer at full resolution in GEGL buffers of
the plug-in's own.  The worker sends the posed part alone each frame (and the layer without the
part only when that changes); GEGL scales just those rectangles to the preview's size, so a
frame costs what the part's rectangle costs.
"""
from __future__ import annotations

import math
import threading

import gi
gi.require_version("Gdk", "3.0")
gi.require_version("Gtk", "3.0")
gi.require_version("Gegl", "0.4")
gi.require_foreign("cairo")
import cairo  # noqa: E402
from gi.repository import Gdk, Gegl, Gtk  # noqa: E402

HANDLE = 6          # joint handle radius, screen px
GRAB = 14           # how close a click must be to grab a joint, screen px
CHECK = 8           # checkerboard square, screen px
BONE_RGB = (1.0, 0.55, 0.0)
CAGE_RGB = (0.15, 0.75, 1.0)
SELECTION_RGBA = (0.2, 0.5, 1.0, 0.28)


def surface(data, width, height, fmt=cairo.FORMAT_ARGB32):
    """A cairo surface over tightly packed rows (rows are padded when cairo needs a wider stride)."""
    bpp = 4 if fmt == cairo.FORMAT_ARGB32 else 1
    stride = cairo.ImageSurface.format_stride_for_width(fmt, width)
    row = width * bpp
    if stride == row:
        buf = bytearray(data)
    else:
        buf = bytearray(stride * height)
        for y in range(height):
            buf[y * stride:y * stride + row] = data[y * row:(y + 1) * row]
    return cairo.ImageSurface.create_for_data(buf, fmt, width, height, stride)


class Canvas:
    """The framed rectangle ``view`` (image pixels) of a layer, at full resolution.

    ``layer_buf`` and ``selection_buf`` are GIMP's buffers, ``offset`` the layer's offsets,
    ``fmt`` the babl format pixels travel in.  Local coordinates start at the view's corner.
    """

    def __init__(self, view, layer_buf, selection_buf, offset, fmt):
        self.view = tuple(int(v) for v in view)
        self.fmt = fmt
        self.lock = threading.Lock()     # the worker's frames are scaled off the main thread
        vx, vy, vw, vh = self.view
        whole = Gegl.Rectangle.new(0, 0, vw, vh)
        self.base = Gegl.Buffer.new(fmt, 0, 0, vw, vh)    # the layer; later without the part
        self.base.set(whole, fmt, layer_buf.get(
            Gegl.Rectangle.new(vx - offset[0], vy - offset[1], vw, vh), 1.0, fmt, Gegl.AbyssPolicy.NONE))
        self.mask = Gegl.Buffer.new("Y u8", 0, 0, vw, vh)
        self.mask.set(whole, "Y u8", selection_buf.get(Gegl.Rectangle.new(vx, vy, vw, vh), 1.0, "Y u8",
                                                       Gegl.AbyssPolicy.NONE))

    def _scaled(self, buf, fmt, x0, y0, x1, y1, scale):
        X0, Y0 = math.floor(x0 * scale), math.floor(y0 * scale)
        X1, Y1 = math.ceil(x1 * scale), math.ceil(y1 * scale)
        w, h = max(1, X1 - X0), max(1, Y1 - Y0)
        return buf.get(Gegl.Rectangle.new(X0, Y0, w, h), scale, fmt, Gegl.AbyssPolicy.NONE), X0, Y0, w, h

    def surfaces(self, scale):
        """(the layer under the part, the selection) as cairo surfaces of the view at ``scale``."""
        vw, vh = self.view[2:]
        with self.lock:
            argb, _, _, w, h = self._scaled(self.base, "cairo-ARGB32", 0, 0, vw, vh, scale)
        a8, _, _, w8, h8 = self._scaled(self.mask, "Y u8", 0, 0, vw, vh, scale)
        return surface(argb, w, h), surface(a8, w8, h8, cairo.FORMAT_A8)

    def update(self, rect, data, scale):
        """Write ``data`` (the layer without the part over ``rect``, image pixels) into the base;
        the changed patch at ``scale`` as (cairo surface, x, y) in the scaled view.  Any thread."""
        x, y, w, h = rect[0] - self.view[0], rect[1] - self.view[1], rect[2], rect[3]
        with self.lock:
            self.base.set(Gegl.Rectangle.new(x, y, w, h), self.fmt, data)
            argb, X, Y, sw, sh = self._scaled(self.base, "cairo-ARGB32", x, y, x + w, y + h, scale)
        return surface(argb, sw, sh), X, Y

    def overlay(self, rect, data, scale):
        """The posed part alone (``data`` over ``rect``) at ``scale``: (cairo surface, x, y)."""
        x, y, w, h = rect[0] - self.view[0], rect[1] - self.view[1], rect[2], rect[3]
        part = Gegl.Buffer.new(self.fmt, x, y, w, h)
        part.set(Gegl.Rectangle.new(x, y, w, h), self.fmt, data)
        argb, X, Y, sw, sh = self._scaled(part, "cairo-ARGB32", x, y, x + w, y + h, scale)
        return surface(argb, sw, sh), X, Y


class Preview(Gtk.DrawingArea):
    """A view of a :class:`Canvas` scaled to fit the widget."""

    def __init__(self, on_drag, on_release, width=560, height=440):
        super().__init__()
        self.on_drag, self.on_release = on_drag, on_release
        self.set_size_request(width, height)
        self.add_events(Gdk.EventMask.BUTTON_PRESS_MASK | Gdk.EventMask.BUTTON_RELEASE_MASK
                        | Gdk.EventMask.POINTER_MOTION_MASK)
        self.connect("draw", self._draw)
        self.connect("button-press-event", self._press)
        self.connect("motion-notify-event", self._motion)
        self.connect("button-release-event", self._release)
        self.connect("size-allocate", lambda *_: self._layout())
        self.canvas = None
        self.view = None                # (x, y, w, h) in image pixels
        self.scale, self.origin = 1.0, (0.0, 0.0)
        self._cache = None              # (scale, shown surface, selection surface)
        self.rest, self.joints = [], []
        self.rest_cage, self.cage = [], []
        self.posed = False              # a pose from the worker is shown
        self.overlay = None             # (scale, surface, x, y): the posed part over the base
        self.show_cage = True
        self.active = None              # index of the joint being dragged
        self._check_pattern = None

    # ------------------------------------------------------------------ geometry

    def frame(self, canvas):
        self.canvas, self.view = canvas, canvas.view
        self._cache = None
        self.posed = False
        self.overlay = None
        self._layout()

    def _layout(self):
        if not self.view:
            return
        w, h = self.get_allocated_width(), self.get_allocated_height()
        vx, vy, vw, vh = self.view
        scale = max(1e-3, min(w / vw, h / vh, 4.0))
        if self._cache is not None and abs(self._cache[0] - scale) > 1e-9:
            self._cache = None
        self.scale = scale
        self.origin = (round((w - vw * scale) / 2), round((h - vh * scale) / 2))
        self.queue_draw()

    def to_screen(self, p):
        return (self.origin[0] + (p[0] - self.view[0]) * self.scale,
                self.origin[1] + (p[1] - self.view[1]) * self.scale)

    def to_image(self, sx, sy):
        return (self.view[0] + (sx - self.origin[0]) / self.scale,
                self.view[1] + (sy - self.origin[1]) / self.scale)

    def screen_rect(self):
        """Where the preview's image area is, in widget pixels: (x, y, w, h)."""
        return (self.origin[0], self.origin[1], self.view[2] * self.scale, self.view[3] * self.scale)

    # ------------------------------------------------------------------ pixels

    def _surfaces(self):
        if self._cache is None:
            self._cache = (self.scale, *self.canvas.surfaces(self.scale))
        return self._cache[1:]

    def show_base(self, canvas, scale, base):
        """Paint ``base`` (a patch of the layer without the part, from :meth:`Canvas.update` of
        ``canvas`` at ``scale``) into the cached picture."""
        if canvas is not self.canvas:
            return
        self.posed = True
        patch, X, Y = base
        if self._cache is not None and abs(self._cache[0] - scale) < 1e-9:
            cr = cairo.Context(self._cache[1])
            cr.rectangle(X, Y, patch.get_width(), patch.get_height())
            cr.clip()
            cr.set_operator(cairo.OPERATOR_SOURCE)
            cr.set_source_surface(patch, X, Y)
            cr.paint()
        self.queue_draw()

    def show_part(self, canvas, scale, part):
        """Show ``part`` (the posed part, from :meth:`Canvas.overlay`; None: nothing) on top."""
        if canvas is not self.canvas:
            return
        self.posed = True
        self.overlay = (scale, *part) if part is not None else None
        self.queue_draw()

    # ------------------------------------------------------------------ drawing

    def _draw(self, _widget, cr):
        if not self.view:
            return False
        x, y, w, h = self.screen_rect()
        cr.save()
        cr.rectangle(x, y, w, h)
        cr.clip()
        self._checks(cr, x, y, w, h)
        shown, mask = self._surfaces()
        cr.set_source_surface(shown, x, y)
        cr.paint()
        if self.overlay is not None and abs(self.overlay[0] - self.scale) < 1e-9:
            _, part, px, py = self.overlay
            cr.set_source_surface(part, x + px, y + py)
            cr.paint()
        if not self.posed:
            cr.set_source_rgba(*SELECTION_RGBA)
            cr.mask_surface(mask, x, y)
        if self.show_cage:
            self._polygon(cr, self.rest_cage, CAGE_RGB + (0.55,), dashed=True, closed=True)
            self._polygon(cr, self.cage, CAGE_RGB + (1.0,), closed=True)
        if self.rest != self.joints:
            self._polygon(cr, self.rest, BONE_RGB + (0.6,), dashed=True)
        self._polygon(cr, self.joints, BONE_RGB + (1.0,), width=2.5)
        for i, p in enumerate(self.joints):
            px, py = self.to_screen(p)
            cr.arc(px, py, HANDLE + (2 if i == self.active else 0), 0, 6.2832)
            cr.set_source_rgb(1, 1, 1) if i else cr.set_source_rgb(1.0, 0.85, 0.3)
            cr.fill_preserve()
            cr.set_source_rgb(*BONE_RGB)
            cr.set_line_width(2)
            cr.stroke()
        cr.restore()
        return False

    def _checks(self, cr, x, y, w, h):
        if self._check_pattern is None:
            tile = cairo.ImageSurface(cairo.FORMAT_RGB24, 2 * CHECK, 2 * CHECK)
            t = cairo.Context(tile)
            t.set_source_rgb(0.6, 0.6, 0.6)
            t.paint()
            t.set_source_rgb(0.75, 0.75, 0.75)
            t.rectangle(0, 0, CHECK, CHECK)
            t.rectangle(CHECK, CHECK, CHECK, CHECK)
            t.fill()
            self._check_pattern = cairo.SurfacePattern(tile)
            self._check_pattern.set_extend(cairo.EXTEND_REPEAT)
        cr.set_source(self._check_pattern)
        cr.rectangle(x, y, w, h)
        cr.fill()

    def _polygon(self, cr, points, rgba, dashed=False, closed=False, width=1.5):
        if len(points) < 2:
            return
        cr.new_path()
        for p in points:
            cr.line_to(*self.to_screen(p))
        if closed:
            cr.close_path()
        cr.set_source_rgba(*rgba)
        cr.set_line_width(width)
        cr.set_dash([5.0, 4.0] if dashed else [])
        cr.stroke()
        cr.set_dash([])

    # ------------------------------------------------------------------ mouse

    def joint_at(self, sx, sy):
        best, best_d = None, GRAB
        for i, p in enumerate(self.joints):
            px, py = self.to_screen(p)
            d = ((px - sx) ** 2 + (py - sy) ** 2) ** 0.5
            if d <= best_d:
                best, best_d = i, d
        return best

    def _press(self, _widget, event):
        if event.button != 1 or not self.view:
            return False
        self.active = self.joint_at(event.x, event.y)
        self.queue_draw()
        return self.active is not None

    def _motion(self, _widget, event):
        if self.active is None:
            return False
        ik = bool(event.state & Gdk.ModifierType.SHIFT_MASK)
        self.on_drag(self.active, self.to_image(event.x, event.y), ik)
        return True

    def _release(self, _widget, event):
        if event.button != 1 or self.active is None:
            return False
        self.active = None
        self.on_release()
        self.queue_draw()
        return True
