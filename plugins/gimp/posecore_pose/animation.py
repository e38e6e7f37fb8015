"""Filters > Animation > Pose Animation...: key poses drawn as paths -> one layer per frame.

Which paths are the keys is :mod:`timeline`'s rule; the worker renders the frames
(:mod:`posecore.animate` through the service: bones interpolated by angle and length, the
vacated area of every frame filled once, so the background does not flicker).  The frames come
as a new image, one layer per frame named ``Frame N (NNms) (replace)`` - what GIMP's Filters >
Animation > Playback and its GIF / WebP export read - so the source image is left as it was.
Each frame is the source layer with the posed window written in; other layers are not in it.
"""
from __future__ import annotations

import gi
gi.require_version("Gimp", "3.0")
from gi.repository import Gimp, GLib, GObject  # noqa: E402

import gimpdoc  # noqa: E402
import pathpick  # noqa: E402
import timeline  # noqa: E402

PROC_NAME = "plug-in-posecore-animate"
EASES = (("ease-in-out", "Ease in and out"), ("linear", "Linear"), ("step", "Step (hold each key)"))


def frames_image(image, layer, window, frames, babl):
    """A new image of ``image``'s size and precision holding one layer per frame, first at the
    bottom (GIMP plays layers bottom-up); each is ``layer`` with ``window`` replaced."""
    new = Gimp.Image.new_with_precision(image.get_width(), image.get_height(), image.get_base_type(),
                                        image.get_precision())
    new.undo_disable()   # built from scratch: nothing to undo
    made = []
    for i, frame in enumerate(frames):
        copy = Gimp.Layer.new_from_drawable(layer, new)
        new.insert_layer(copy, None, 0)
        copy.set_name(timeline.frame_name(i, frame["duration_ms"]))
        copy.set_visible(True)
        if not copy.has_alpha():
            copy.add_alpha()
        gimpdoc.write_rect(copy, window, babl, frame["pixels"])
        made.append(copy)
    new.undo_enable()
    return new, made


def run(procedure, run_mode, image, drawables, config, guarded):
    def work(client):
        from session import Session
        layer = drawables[0]
        paths = gimpdoc.path_infos(image)
        rest = config.get_property("bones-path")
        rest_id = rest.get_id() if rest is not None else pathpick.preselect(paths).rest
        chains = timeline.key_chains(paths, rest_id)
        keys = timeline.keys_for(chains, config.get_property("duration"), config.get_property("loop"),
                                 config.get_property("mode"), config.get_property("ease"))
        session = Session(image, layer, client)
        session.rig(chains[0])
        with gimpdoc.progress_bar("Pose animation") as progress:
            window, frames, warnings = session.animate(keys, config.get_property("fps"),
                                                       config.get_property("loop"),
                                                       config.get_property("fill"), progress)
        new, made = frames_image(image, layer, window, frames, session.babl)
        if run_mode == Gimp.RunMode.INTERACTIVE:
            Gimp.Display.new(new)
        return [GObject.Value(Gimp.Image, new), GObject.Value(GObject.TYPE_INT, len(made))], warnings

    if run_mode == Gimp.RunMode.INTERACTIVE:
        gi.require_version("GimpUi", "3.0")
        from gi.repository import GimpUi
        GimpUi.init(PROC_NAME)
        dialog = GimpUi.ProcedureDialog.new(procedure, config, "Pose Animation")
        dialog.fill(None)
        ok = dialog.run()
        dialog.destroy()
        if not ok:
            return procedure.new_return_values(Gimp.PDBStatusType.CANCEL, GLib.Error())
    return guarded(procedure, drawables, work)


def create_procedure(plugin, name, info, guarded, choice, add_mode_and_fill):
    procedure = gimpdoc.image_procedure(
        plugin, name,
        lambda proc, mode, image, drawables, config, data: run(proc, mode, image, drawables, config, guarded),
        label="Pose _Animation...", menu="<Image>/Filters/Animation",
        blurb="Animate a selected body part through key poses drawn as paths (posecore)",
        help_text=(
            "Select the part; draw the rest bone chain as an open path whose anchors are the joints "
            "(root first), then one path per key pose with as many anchors, in the order they play (or "
            "add the key poses as further strokes of the rest path). posecore interpolates every bone's "
            "angle and length between the keys, renders the frames and fills the area the part leaves "
            "once for all frames. The frames come as a new image, one layer per frame named "
            "'Frame N (NNms) (replace)', ready for Filters > Animation > Playback and GIF/WebP export."),
        year="2026")
    procedure.add_path_argument("bones-path", "Rest bones",
                                "Open path: one anchor per joint at rest, root first (none: the path "
                                "named like 'bones', else the oldest)", True, GObject.ParamFlags.READWRITE)
    procedure.add_double_argument("duration", "Duration (s)", "Length of the animation in seconds",
                                  0.1, 60.0, 2.0, GObject.ParamFlags.READWRITE)
    procedure.add_double_argument("fps", "Frames per second", "Frame rate", 1.0, 60.0, 12.0,
                                  GObject.ParamFlags.READWRITE)
    procedure.add_boolean_argument("loop", "Loop", "End on the rest pose again, so the animation cycles",
                                   True, GObject.ParamFlags.READWRITE)
    procedure.add_choice_argument("ease", "Easing", "How the part moves from one key to the next",
                                  choice(EASES), EASES[0][0], GObject.ParamFlags.READWRITE)
    add_mode_and_fill(procedure, info)
    procedure.add_image_return_value("frames-image", "Frames", "The new image: one layer per frame",
                                     False, GObject.ParamFlags.READWRITE)
    procedure.add_int_return_value("n-frames", "Frames", "How many frames", 0, 100000, 0,
                                   GObject.ParamFlags.READWRITE)
    return procedure
