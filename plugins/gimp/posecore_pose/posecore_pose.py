#!/usr/bin/env python3
"""posecore for GIMP 3: Filters > Distorts > Pose...

Moves a selected body part of a layer to a new pose given by bones: the rest bone chain is an
open path whose anchors are the joints (root first); the target pose is a second path with the
same number of anchors (or the rest path's second stroke).  posecore builds the cage from the
bones, ties the pixels to it with harmonic coordinates, renders the posed part and fills the
area it left.

This file holds no geometry.  It runs in GIMP's own Python and only moves data: it writes the
layer, the selection and the joints to a temporary folder, runs posecore's worker
(``posecore_worker.py``) in posecore's own environment (recorded in ``posecore.json`` by
``posecore install gimp``; ``POSECORE_PYTHON`` overrides it), and loads the result back as new
layers in one undo group.
"""
import array
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import traceback
import zlib

import gi
gi.require_version("Gimp", "3.0")
gi.require_version("Gegl", "0.4")
from gi.repository import Gegl, Gimp, Gio, GLib, GObject  # noqa: E402

PROC_NAME = "plug-in-posecore-pose"
HERE = os.path.dirname(os.path.abspath(__file__))
WORKER = os.path.join(HERE, "posecore_worker.py")
MODES = (("natural", "Natural (bones bend and rotate the part)"),
         ("translate", "Translate (the part moves rigidly with the root)"))
OUTPUTS = (("new-layers", "New layers (original kept, hidden)"),
           ("in-place", "In place (replace the layer's pixels)"))


class UserError(Exception):
    """A one-line message for the user."""


# ------------------------------------------------------------------------ the engine process

def engine_python():
    override = os.environ.get("POSECORE_PYTHON")
    if override:
        return override
    try:
        with open(os.path.join(HERE, "posecore.json"), encoding="utf-8") as f:
            python = json.load(f).get("python")
    except (OSError, ValueError):
        python = None
    if not python:
        raise UserError("posecore is not set up for this plug-in: run `posecore install gimp` "
                        "in the environment where posecore is installed")
    if not os.path.exists(python):
        raise UserError(f"posecore's Python {python} is gone: run `posecore install gimp` again")
    return python


def _child_env():
    env = dict(os.environ)
    for key in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP"):   # GIMP's, not posecore's
        env.pop(key, None)
    env["PYTHONIOENCODING"] = "utf-8"
    return env


def _error_line(stderr_text, code):
    lines = [ln.strip() for ln in stderr_text.splitlines() if ln.strip()]
    for ln in reversed(lines):
        if ln.startswith("posecore:"):
            return ln
    if lines:
        return f"posecore: error: {lines[-1]}"
    return f"posecore: error: the posecore worker stopped with status {code}"


def engine_info():
    """posecore's version and choices, from the worker; a fallback when it cannot run."""
    try:
        out = subprocess.run([engine_python(), WORKER, "info"], capture_output=True, text=True,
                             timeout=120, env=_child_env(), stdin=subprocess.DEVNULL)
        if out.returncode == 0:
            return json.loads(out.stdout.strip().splitlines()[-1])
    except (UserError, OSError, ValueError, IndexError, subprocess.SubprocessError):
        pass
    return {"version": None, "fills": ["auto"], "modes": [m for m, _ in MODES]}


def run_worker(job_path):
    """Run ``pose`` in the worker, forwarding its progress lines to GIMP's progress bar."""
    with tempfile.TemporaryFile(mode="w+", encoding="utf-8") as err:
        try:
            proc = subprocess.Popen([engine_python(), WORKER, "pose", job_path],
                                    stdout=subprocess.PIPE, stderr=err, stdin=subprocess.DEVNULL,
                                    text=True, encoding="utf-8", env=_child_env())
        except OSError as exc:
            raise UserError(f"posecore: error: cannot start posecore's Python: {exc.strerror or exc}")
        for line in proc.stdout:
            parts = line.strip().split(" ", 2)
            if len(parts) >= 2 and parts[0] == "progress":
                try:
                    Gimp.progress_update(max(0.0, min(1.0, float(parts[1]))))
                    if len(parts) == 3:
                        Gimp.progress_set_text(f"Pose: {parts[2]}")
                except ValueError:
                    pass
        code = proc.wait()
        if code != 0:
            err.seek(0)
            raise UserError(_error_line(err.read(), code))


# ------------------------------------------------------------------------ pixels in and out

def _png(path, width, height, channels, data16):
    """Write 16-bit big-endian PNG rows (grey or RGBA) from native uint16 bytes."""
    samples = array.array("H")
    samples.frombytes(data16)
    if sys.byteorder == "little":
        samples.byteswap()
    raw = samples.tobytes()
    stride = width * channels * 2
    rows = b"".join(b"\x00" + raw[y * stride:(y + 1) * stride] for y in range(height))
    color_type = 0 if channels == 1 else 6

    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 16, color_type, 0, 0, 0)))
        f.write(chunk(b"IDAT", zlib.compress(rows, 3)))
        f.write(chunk(b"IEND", b""))


def export_layer(layer, path):
    w, h = layer.get_width(), layer.get_height()
    data = layer.get_buffer().get(Gegl.Rectangle.new(0, 0, w, h), 1.0, "R'G'B'A u16",
                                  Gegl.AbyssPolicy.NONE)
    _png(path, w, h, 4, data)


def export_selection(image, layer, path):
    """The selection over the layer's rectangle, as a grey coverage mask."""
    w, h = layer.get_width(), layer.get_height()
    _, ox, oy = layer.get_offsets()
    data = image.get_selection().get_buffer().get(Gegl.Rectangle.new(ox, oy, w, h), 1.0, "Y u16",
                                                  Gegl.AbyssPolicy.NONE)
    _png(path, w, h, 1, data)


def load_layer(image, path, name):
    layer = Gimp.file_load_layer(Gimp.RunMode.NONINTERACTIVE, image, Gio.File.new_for_path(path))
    if layer is None:
        raise UserError(f"posecore: error: GIMP could not load the result {os.path.basename(path)}")
    layer.set_name(name)
    return layer


def cover(new, source):
    """Grow ``new`` to cover at least ``source``'s area (transparent outside its pixels).

    The posed part comes back as a patch; as a layer the size of the source it behaves like
    the filled layer (and survives GIMP 3.0's OpenRaster export, which mis-places layers with
    offsets that are not those of a canvas-sized layer).
    """
    _, nx, ny = new.get_offsets()
    _, sx, sy = source.get_offsets()
    x0, y0 = min(nx, sx), min(ny, sy)
    x1 = max(nx + new.get_width(), sx + source.get_width())
    y1 = max(ny + new.get_height(), sy + source.get_height())
    if (x0, y0, x1 - x0, y1 - y0) != (nx, ny, new.get_width(), new.get_height()):
        new.resize(x1 - x0, y1 - y0, nx - x0, ny - y0)


def copy_pixels(source, target):
    """Replace ``target``'s pixels by ``source``'s (same size), undoably, ignoring the selection."""
    image = target.get_image()
    if not target.has_alpha():
        target.add_alpha()
    saved = None
    if not Gimp.Selection.is_empty(image):
        saved = Gimp.Selection.save(image)      # merge_shadow writes only inside the selection
        Gimp.Selection.none(image)
    try:
        shadow = target.get_shadow_buffer()
        graph = Gegl.Node()
        src = graph.create_child("gegl:buffer-source")
        src.set_property("buffer", source.get_buffer())
        sink = graph.create_child("gegl:write-buffer")
        sink.set_property("buffer", shadow)
        src.link(sink)
        sink.process()
        shadow.flush()
        target.merge_shadow(True)
        target.update(0, 0, target.get_width(), target.get_height())
    finally:
        if saved is not None:
            image.select_item(Gimp.ChannelOps.REPLACE, saved)
            image.remove_channel(saved)


# ------------------------------------------------------------------------ the bones

def _stroke_joints(path, stroke_id):
    """The anchors of one stroke: control points come as (control, anchor, control) triples."""
    _, points, closed = path.stroke_get_points(stroke_id)
    anchors = [[points[i], points[i + 1]] for i in range(2, len(points) - 1, 6)]
    return anchors, closed


def read_chains(bones_path, pose_path):
    if bones_path is None:
        raise UserError("posecore: error: choose the path of the rest bones (draw it with the Paths "
                        "tool: one anchor per joint, root first)")
    strokes = list(bones_path.get_strokes())
    if not strokes:
        raise UserError(f"posecore: error: the path {bones_path.get_name()!r} is empty")
    if pose_path is None or pose_path.get_id() == bones_path.get_id():
        if len(strokes) < 2:
            raise UserError(f"posecore: error: no target pose: choose a second path, or draw the target "
                            f"as a second stroke of {bones_path.get_name()!r}")
        rest, rest_closed = _stroke_joints(bones_path, strokes[0])
        target, target_closed = _stroke_joints(bones_path, strokes[1])
        rest_name = f"{bones_path.get_name()!r} (first stroke)"
        target_name = f"{bones_path.get_name()!r} (second stroke)"
    else:
        target_strokes = list(pose_path.get_strokes())
        if not target_strokes:
            raise UserError(f"posecore: error: the target path {pose_path.get_name()!r} is empty")
        rest, rest_closed = _stroke_joints(bones_path, strokes[0])
        target, target_closed = _stroke_joints(pose_path, target_strokes[0])
        rest_name, target_name = repr(bones_path.get_name()), repr(pose_path.get_name())
    for name, closed in ((rest_name, rest_closed), (target_name, target_closed)):
        if closed:
            raise UserError(f"posecore: error: the bone path {name} is closed; draw an open path "
                            f"(one anchor per joint, root first)")
    if len(rest) != len(target):
        raise UserError(f"posecore: error: the target pose {target_name} has {len(target)} anchors but "
                        f"the rest bones {rest_name} have {len(rest)}; give both the same joints")
    return rest, target


# ------------------------------------------------------------------------ the procedure

def pose(image, layer, bones_path, pose_path, mode, fill, output):
    """Do the work; raise UserError with a one-line message on any problem."""
    if Gimp.Selection.is_empty(image):
        raise UserError("posecore: error: nothing is selected: select the part to move first "
                        "(any selection tool)")
    rest, target = read_chains(bones_path, pose_path)
    _, ox, oy = layer.get_offsets()
    # joints are image coordinates; the engine works on the layer's own pixels
    rest = [[x - ox, y - oy] for x, y in rest]
    target = [[x - ox, y - oy] for x, y in target]
    name = layer.get_name()
    work = tempfile.mkdtemp(prefix="posecore-gimp-")
    try:
        export_layer(layer, os.path.join(work, "layer.png"))
        export_selection(image, layer, os.path.join(work, "mask.png"))
        job = {"image": "layer.png", "mask": "mask.png", "layer_name": name,
               "part_name": f"{name} (posed)", "bones": rest, "pose": target,
               "mode": mode, "fill": fill}
        job_path = os.path.join(work, "job.json")
        with open(job_path, "w", encoding="utf-8") as f:
            json.dump(job, f)
        Gimp.progress_init("Pose")
        run_worker(job_path)
        with open(os.path.join(work, "result.json"), encoding="utf-8") as f:
            result = json.load(f)

        image.undo_group_start()
        try:
            if output == "in-place":
                comp = load_layer(image, os.path.join(work, result["composite"]), f"{name} (posed)")
                try:
                    copy_pixels(comp, layer)
                finally:
                    comp.delete()
                new_layers = [layer]
            else:
                parent = layer.get_parent()
                position = image.get_item_position(layer)
                new_layers = []
                # result layers come topmost first; insert bottom-up just above the original
                for entry in reversed(result["layers"]):
                    new = load_layer(image, os.path.join(work, entry["file"]), entry["name"])
                    image.insert_layer(new, parent, position)
                    new.set_offsets(ox + int(entry["x"]), oy + int(entry["y"]))
                    cover(new, layer)
                    new.set_opacity(layer.get_opacity())
                    new.set_mode(layer.get_mode())
                    new_layers.insert(0, new)
                layer.set_visible(False)   # its pixels stay as they were; the result shows
                image.set_selected_layers([new_layers[0]])
        finally:
            image.undo_group_end()
        for message in result.get("warnings", []):
            Gimp.message(f"posecore: warning: {message}")
        Gimp.progress_end()
        Gimp.displays_flush()
        return new_layers
    finally:
        shutil.rmtree(work, ignore_errors=True)


def run(procedure, run_mode, image, drawables, config, data):
    try:
        if len(drawables) != 1 or not isinstance(drawables[0], Gimp.Layer) or drawables[0].is_group():
            raise UserError("posecore: error: select exactly one paint layer (the one holding the part)")
        layer = drawables[0]
        if run_mode == Gimp.RunMode.INTERACTIVE:
            gi.require_version("GimpUi", "3.0")
            from gi.repository import GimpUi
            GimpUi.init(PROC_NAME)
            selected = list(image.get_selected_paths())
            chosen = {p.get_id() for p in selected}
            paths = selected + [p for p in image.get_paths() if p.get_id() not in chosen]
            if config.get_property("bones-path") is None and paths:
                config.set_property("bones-path", paths[0])
            if config.get_property("pose-path") is None and len(paths) > 1:
                config.set_property("pose-path", paths[1])
            dialog = GimpUi.ProcedureDialog(procedure=procedure, config=config, title="Pose")
            dialog.fill(["bones-path", "pose-path", "mode", "fill", "output"])
            ok = dialog.run()
            dialog.destroy()
            if not ok:
                return procedure.new_return_values(Gimp.PDBStatusType.CANCEL, GLib.Error())
        Gegl.init(None)
        new_layers = pose(image, layer,
                          config.get_property("bones-path"), config.get_property("pose-path"),
                          config.get_property("mode"), config.get_property("fill"),
                          config.get_property("output"))
    except UserError as exc:
        Gimp.progress_end()
        return procedure.new_return_values(Gimp.PDBStatusType.EXECUTION_ERROR, GLib.Error(str(exc)))
    except Exception as exc:  # noqa: BLE001 - never a traceback in the user's face
        if os.environ.get("POSECORE_DEBUG"):
            traceback.print_exc()
        message = (f"posecore: error: internal error in the GIMP plug-in: {type(exc).__name__}: {exc} "
                   f"(set POSECORE_DEBUG=1 for a traceback)")
        return procedure.new_return_values(Gimp.PDBStatusType.EXECUTION_ERROR, GLib.Error(message))
    values = procedure.new_return_values(Gimp.PDBStatusType.SUCCESS, GLib.Error())
    values.append(GObject.Value(GObject.TYPE_INT, len(new_layers)))
    return values


class PosecorePose(Gimp.PlugIn):
    def do_query_procedures(self):
        return [PROC_NAME]

    def do_set_i18n(self, name):
        return False, None, None

    def do_create_procedure(self, name):
        info = engine_info()
        procedure = Gimp.ImageProcedure.new(self, name, Gimp.PDBProcType.PLUGIN, run, None)
        procedure.set_image_types("RGB*, GRAY*")
        procedure.set_sensitivity_mask(Gimp.ProcedureSensitivityMask.DRAWABLE)
        procedure.set_menu_label("_Pose...")
        procedure.add_menu_path("<Image>/Filters/Distorts")
        procedure.set_documentation(
            "Change the pose of a selected body part by its bones (posecore)",
            "Select the part, draw the rest bone chain as an open path whose anchors are the joints "
            "(root first) and the target pose as a second path with as many anchors (or as a second "
            "stroke of the first path). posecore builds a cage around the selection from the bones, "
            "ties the pixels to it with harmonic coordinates, renders the posed part and fills the "
            "area it left. The result comes as new layers (the original kept, hidden) or in place.",
            name)
        procedure.set_attribution("posecore", "posecore", "2025")
        procedure.add_path_argument("bones-path", "_Rest bones",
                                    "Open path: one anchor per joint at rest, root first", True,
                                    GObject.ParamFlags.READWRITE)
        procedure.add_path_argument("pose-path", "_Target pose",
                                    "Path with as many anchors, where the joints go (none: the rest "
                                    "path's second stroke)", True, GObject.ParamFlags.READWRITE)
        modes = Gimp.Choice.new()
        for i, (nick, label) in enumerate(MODES):
            if nick in info.get("modes", [nick]):
                modes.add(nick, i, label, "")
        procedure.add_choice_argument("mode", "_Mode", "How the part follows the bones", modes,
                                      "natural", GObject.ParamFlags.READWRITE)
        fills = Gimp.Choice.new()
        names = info.get("fills") or ["auto"]
        for i, nick in enumerate(names):
            fills.add(nick, i, nick, "")
        procedure.add_choice_argument("fill", "_Fill", "How the vacated area is filled "
                                      "(posecore's hole fillers)", fills,
                                      "auto" if "auto" in names else names[0],
                                      GObject.ParamFlags.READWRITE)
        outputs = Gimp.Choice.new()
        for i, (nick, label) in enumerate(OUTPUTS):
            outputs.add(nick, i, label, "")
        procedure.add_choice_argument("output", "_Output", "Where the result goes", outputs,
                                      "new-layers", GObject.ParamFlags.READWRITE)
        procedure.add_int_return_value("n-layers", "Layers", "How many layers the result made "
                                       "or changed", 0, 1000, 0, GObject.ParamFlags.READWRITE)
        return procedure


Gimp.main(PosecorePose.__gtype__, sys.argv)
