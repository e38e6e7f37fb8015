"""One run of the filter on one layer: posecore's worker does the geometry, this moves windows.

The worker (``posecore.service``, through ``posecore_client``) asks for exactly the rectangles
of the layer it needs (the part with the margin its selection clean-up looks at; for the result,
the posed part and the fill's context as well) and answers with rectangles: the preview's
changed area, the posed part and the filled window.  So a run on a 4K image costs what it costs
on a 1K one with the same part.  Coordinates here are image pixels; the worker's are the
layer's (the layer's offsets apart).  GIMP is only called on the plug-in's main thread:
:meth:`Session.read_layer` hops there when the worker asks from a background request.
"""
from __future__ import annotations

import threading

import gi
gi.require_version("Gimp", "3.0")
gi.require_version("Gegl", "0.4")
from gi.repository import Gegl, GLib  # noqa: E402

import gimpdoc  # noqa: E402
from gimpdoc import Rect  # noqa: E402
from pathpick import UserError  # noqa: E402

LAYER, PART = "layer", "part"


def on_main_thread(fn):
    """``fn()`` run on the main thread (GIMP's wire is not thread-safe), waiting for it."""
    if threading.current_thread() is threading.main_thread():
        return fn()
    done, box = threading.Event(), {}

    def run():
        try:
            box["value"] = fn()
        except BaseException as exc:  # noqa: BLE001 - re-raised on the caller's thread
            box["error"] = exc
        done.set()
        return False
    GLib.idle_add(run)
    done.wait()
    if "error" in box:
        raise box["error"]
    return box["value"]


class Session:
    """The filter's work on ``layer`` of ``image`` through the worker ``client``."""

    def __init__(self, image, layer, client):
        self.image, self.layer, self.client = image, layer, client
        self.rect = gimpdoc.layer_rect(layer)
        self.part_rect = gimpdoc.selection_rect(image, layer)
        self.babl, dtype, _ = gimpdoc.pixel_format(image)
        self.fmt = {"dtype": dtype, "order": "RGBA"}
        self.name = layer.get_name()
        sel = self.part_rect
        self.selection = image.get_selection().get_buffer().get(sel.gegl(), 1.0, "Y u8",
                                                                Gegl.AbyssPolicy.NONE)
        client.open_layer(LAYER, (self.rect.w, self.rect.h), self.fmt, keep=False)
        self.rigged = None      # the bones the worker's rig was built from
        self.reads = []         # the rectangles the worker asked for (layer pixels)

    # ------------------------------------------------------------------ coordinates

    def _to_layer(self, points):
        return [[x - self.rect.x, y - self.rect.y] for x, y in points]

    def _to_image(self, points):
        return [[x + self.rect.x, y + self.rect.y] for x, y in points]

    def _rect_to_image(self, r):
        return Rect(r[0] + self.rect.x, r[1] + self.rect.y, r[2], r[3])

    def read_layer(self, x, y, w, h):
        """The layer's pixels over a rectangle of it (what the worker asks for)."""
        self.reads.append([x, y, w, h])

        def read():
            return self.layer.get_buffer().get(Gegl.Rectangle.new(x, y, w, h), 1.0, self.babl,
                                               Gegl.AbyssPolicy.NONE)
        return on_main_thread(read)

    # ------------------------------------------------------------------ the worker's calls

    def rig(self, bones):
        """Cage and weights for ``bones`` (image pixels); the rest cage, image pixels."""
        sel = self.part_rect
        try:
            reply = self.client.rig(LAYER, PART, f"{self.name} (posed)", self._to_layer(bones),
                                    (sel.x - self.rect.x, sel.y - self.rect.y, sel.w, sel.h),
                                    self.selection, self.read_layer)
        except Exception as exc:
            raise _user_error(exc) from None
        self.rigged = [list(b) for b in bones]
        return {"cage": self._to_image(reply["cage"])}

    def preview(self, joints, mode, draft=False):
        """A frame: the posed part alone over ``rect`` and, when it changed, the layer without the
        part over ``base_rect`` (image pixels; vacated area empty), and the posed cage.
        ``draft``: the user is dragging (a large part may come at half resolution)."""
        try:
            reply = self.client.preview(LAYER, [{"part": PART, "joints": self._to_layer(joints),
                                                 "mode": mode}], self.read_layer, draft=draft, split=True)
        except Exception as exc:
            raise _user_error(exc) from None
        rect = self._rect_to_image(reply["rect"]) if reply.get("rect") else None
        base = self._rect_to_image(reply["base_rect"]) if reply.get("base_rect") else None
        return {"rect": rect, "pixels": reply.get("pixels", b""), "base_rect": base,
                "base_pixels": reply.get("base_pixels", b""), "draft": bool(reply.get("draft")),
                "cage": self._to_image(reply["cages"][0]), "folded": bool(reply["folded"][0])}

    def apply(self, bones, joints, mode, fill, output, progress=None):
        """Pose, fill and put the result into the image as one undo step; the new layers."""
        if self.rigged != [list(b) for b in bones]:
            self.rig(bones)
        try:
            result = self.client.apply(LAYER, [{"part": PART, "joints": self._to_layer(joints),
                                                "mode": mode, "name": f"{self.name} (posed)"}],
                                       fill, self.read_layer, on_progress=progress, name=self.name)
        except Exception as exc:
            raise _user_error(exc) from None
        entries = [dict(e, rect=self._rect_to_image(e["rect"])) for e in result["layers"]]
        image = self.image
        image.undo_group_start()
        try:
            if output == "in-place":
                window, data = composite(entries, self.babl)
                gimpdoc.replace_rect(image, self.layer, window, self.babl, data)
                made = [self.layer]
            else:
                made = self._new_layers(entries)
        finally:
            image.undo_group_end()
        return made, list(result.get("warnings", []))

    def animate(self, keys, fps, loop, fill, progress=None):
        """The frames of ``keys`` (``[{"t", "joints", "mode", "ease"}]``, image pixels) of the part
        rigged last: (window in image pixels, ``[{"t", "duration_ms", "pixels"}]``, warnings)."""
        item = {"part": PART, "name": f"{self.name} (posed)",
                "keys": [dict(k, joints=self._to_layer(k["joints"])) for k in keys]}
        try:
            reply = self.client.animate(LAYER, [item], fps, loop, fill, self.read_layer,
                                        on_progress=progress, name=self.name)
        except Exception as exc:
            raise _user_error(exc) from None
        return self._rect_to_image(reply["window"]), reply["frames"], list(reply.get("warnings", []))

    def _new_layers(self, entries):
        image, layer = self.image, self.layer
        made, below = [], layer
        # entries come topmost first: stack them bottom-up, just above the source layer
        for entry in reversed(entries):
            rect = entry["rect"]
            if entry["role"] == "filled":
                new = gimpdoc.copy_layer(image, layer, entry["name"], below)
                gimpdoc.write_rect(new, rect, self.babl, entry["pixels"])
            else:
                new = gimpdoc.new_layer(image, layer, entry["name"], rect, self.babl,
                                        entry["pixels"], below)
                gimpdoc.cover(new, layer)
            made.insert(0, new)
            below = new
        layer.set_visible(False)    # its pixels stay as they were; the result shows
        image.set_selected_layers([made[0]])
        return made


def composite(entries, babl):
    """The filled window with the posed parts over it (src-over, as their layers would show).

    Blended on the stored values as they are (labelled linear, so GEGL converts no tone curve),
    as posecore composites them.
    """
    babl = "RGBA " + babl.split(" ", 1)[1]
    filled = next(e for e in entries if e["role"] == "filled")
    window = filled["rect"]
    out = buffer_of(window, babl, filled["pixels"])
    for part in (e for e in reversed(entries) if e["role"] == "part"):
        graph = Gegl.Node()
        bottom = graph.create_child("gegl:buffer-source")
        bottom.set_property("buffer", out)
        top = graph.create_child("gegl:buffer-source")
        top.set_property("buffer", buffer_of(part["rect"], babl, part["pixels"]))
        over = graph.create_child("gegl:over")
        bottom.connect_to("output", over, "input")
        top.connect_to("output", over, "aux")
        result = Gegl.Buffer.new(babl, window.x, window.y, window.w, window.h)
        sink = graph.create_child("gegl:write-buffer")
        sink.set_property("buffer", result)
        over.connect_to("output", sink, "input")
        sink.process()
        out = result
    return window, out.get(window.gegl(), 1.0, babl, Gegl.AbyssPolicy.NONE)


def buffer_of(rect: Rect, babl, data):
    buf = Gegl.Buffer.new(babl, rect.x, rect.y, rect.w, rect.h)
    buf.set(rect.gegl(), babl, bytes(data))
    return buf


def _user_error(exc):
    """The worker's one-line message as the plug-in's error."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if not text.startswith("posecore:"):
        text = f"posecore: error: {text}"
    if type(exc).__name__ not in ("ServiceError", "UserError"):
        text = f"posecore: error: internal error in the GIMP plug-in: {type(exc).__name__}: {exc}"
    return UserError(text)

