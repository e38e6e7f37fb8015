#!/usr/bin/env python3
"""posecore for GIMP 3: Filters > Distorts > Pose...

Moves a selected body part of a layer to a new pose given by bones: the rest bone chain is an
open path whose anchors are the joints (root first); the target pose is a second path with as
many anchors, the rest path's second stroke, or joints dragged on the dialog's live preview.

This file registers the procedure and runs it; it holds no geometry.  The dialog is
:mod:`dialog`, the choice of paths :mod:`pathpick`, GIMP's pixels and layers :mod:`gimpdoc`, one
run's windows :mod:`session`; the engine is posecore's worker process (:mod:`engine`), run by
posecore's own Python (recorded in ``posecore.json`` by ``posecore install gimp``).
"""
import gc
import json
import os
import sys
import traceback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import gi  # noqa: E402
gi.require_version("Gimp", "3.0")
gi.require_version("Gegl", "0.4")
from gi.repository import Gegl, Gimp, GLib, GObject  # noqa: E402

import animation  # noqa: E402
import engine as engine_module  # noqa: E402
import gimpdoc  # noqa: E402
import pathpick  # noqa: E402
from pathpick import SECOND_STROKE, UserError  # noqa: E402

PROC_NAME = "plug-in-posecore-pose"
OUTPUTS = (("new-layers", "New layers (original kept, hidden)"),
           ("in-place", "In place (replace the layer's pixels)"))


def remembered(image, config):
    """The last run's path names and joints, when that run was on this very image."""
    name = f"{type(config).__gtype__.name}-last"
    if image.get_parasite(name) is None:
        return None, None
    rest, target = config.get_property("rest-name"), config.get_property("target-name")
    try:
        joints = json.loads(config.get_property("joints") or "null")
    except ValueError:
        joints = None
    return ((rest, target) if rest and target else None), joints


def interactive(image, layer, config, client):
    import dialog
    from session import Session
    paths = gimpdoc.path_infos(image)
    session = Session(image, layer, client)
    names, joints = remembered(image, config)
    settings = {k: config.get_property(k) for k in ("mode", "fill", "output", "drag-mode")}
    settings.update(remembered=names, joints=joints)
    chosen = dialog.PoseDialog(image, layer, paths, settings, session,
                               engine_module.choices(client)).run()
    if chosen is None:
        return None
    for key in ("mode", "fill", "output", "drag-mode", "rest-name", "target-name"):
        config.set_property(key, chosen[key])
    config.set_property("joints", json.dumps(chosen["joints"]))
    return apply(session, chosen["bones"], chosen["joints"], chosen["mode"], chosen["fill"],
                 chosen["output"])


def apply(session, bones, joints, mode, fill, output):
    with gimpdoc.progress_bar("Pose") as progress:
        return session.apply(bones, joints, mode, fill, output, progress)


def scripted(image, layer, config, client):
    from session import Session
    rest, target = config.get_property("bones-path"), config.get_property("pose-path")
    paths = gimpdoc.path_infos(image)
    if target is None or (rest is not None and target.get_id() == rest.get_id()):
        choice = SECOND_STROKE
    else:
        choice = target.get_id()
    bones, joints = pathpick.chains(paths, rest.get_id() if rest else None, choice)
    session = Session(image, layer, client)
    try:
        return apply(session, bones, joints, config.get_property("mode"), config.get_property("fill"),
                     config.get_property("output"))
    finally:
        report = os.environ.get("POSECORE_GIMP_TEST_STATE")
        if report:   # for the tests: which windows of the layer travelled
            with open(report, "w", encoding="utf-8") as f:
                json.dump({"reads": session.reads}, f)


def run(procedure, run_mode, image, drawables, config, data):
    def work(client):
        if run_mode == Gimp.RunMode.INTERACTIVE:
            done = interactive(image, drawables[0], config, client)
            # GIMP stores the settings after an interactive run; it cannot store path objects
            config.set_property("bones-path", None)
            config.set_property("pose-path", None)
            if done is None:
                return None
        else:
            done = scripted(image, drawables[0], config, client)
        new_layers, warnings = done
        return [GObject.Value(GObject.TYPE_INT, len(new_layers))], warnings
    return guarded(procedure, drawables, work)


def guarded(procedure, drawables, work):
    """Run ``work(client)`` with posecore's worker on the one selected paint layer: its return
    values (None: cancelled) and warnings shown; every error one line, never a traceback."""
    client = None
    try:
        if len(drawables) != 1 or not isinstance(drawables[0], Gimp.Layer) or drawables[0].is_group():
            raise UserError("posecore: error: select exactly one paint layer (the one holding the part)")
        Gegl.init(None)
        client = engine_module.start()
        done = work(client)
        if done is None:
            return procedure.new_return_values(Gimp.PDBStatusType.CANCEL, GLib.Error())
        returned, warnings = done
        for message in warnings:
            Gimp.message(f"posecore: warning: {message}")
        Gimp.displays_flush()
    except UserError as exc:
        return procedure.new_return_values(Gimp.PDBStatusType.EXECUTION_ERROR, GLib.Error(str(exc)))
    except Exception as exc:  # noqa: BLE001 - never a traceback in the user's face
        if os.environ.get("POSECORE_DEBUG"):
            traceback.print_exc()
        message = (f"posecore: error: internal error in the GIMP plug-in: {type(exc).__name__}: {exc} "
                   f"(set POSECORE_DEBUG=1 for a traceback)")
        return procedure.new_return_values(Gimp.PDBStatusType.EXECUTION_ERROR, GLib.Error(message))
    finally:
        if client is not None:
            client.close()
        # the dialog's widgets and GEGL buffers sit in reference cycles: free them while GIMP still
        # listens (freed at exit, they would write to a closed pipe: "gimp_flush(): Broken pipe")
        gc.collect()
    values = procedure.new_return_values(Gimp.PDBStatusType.SUCCESS, GLib.Error())
    values.truncate(1)   # it comes with every return value at its default: ours replace them
    for value in returned:
        values.append(value)
    return values


def add_mode_and_fill(procedure, info):
    """The mode and fill arguments, with the choices posecore's worker offers."""
    procedure.add_choice_argument("mode", "Mode", "How the part follows the bones",
                                  _choice([(m, m.capitalize()) for m in info["modes"]]),
                                  info["modes"][0], GObject.ParamFlags.READWRITE)
    procedure.add_choice_argument("fill", "Fill", "How the vacated area is filled (posecore's "
                                  "hole-fillers)", _choice([(f, f) for f in info["fills"]]),
                                  info["default_fill"], GObject.ParamFlags.READWRITE)


def _choice(pairs):
    choice = Gimp.Choice.new()
    for i, (nick, label) in enumerate(pairs):
        choice.add(nick, i, label, "")
    return choice


class PosecorePose(Gimp.PlugIn):
    def do_query_procedures(self):
        return [PROC_NAME, animation.PROC_NAME]

    def do_set_i18n(self, name):
        return False, None, None

    def do_create_procedure(self, name):
        info = engine_module.installed_info()
        if name == animation.PROC_NAME:
            return animation.create_procedure(self, name, info, guarded, _choice, add_mode_and_fill)
        procedure = gimpdoc.image_procedure(
            self, name, run, label="_Pose...", menu="<Image>/Filters/Distorts",
            blurb="Change the pose of a selected body part by its bones (posecore)",
            help_text=(
                "Select the part, draw the rest bone chain as an open path whose anchors are the joints "
                "(root first) and the target pose as a second path with as many anchors (or as a second "
                "stroke of the first path); interactively, drag the joints on the dialog's preview "
                "instead. posecore builds a cage around the selection from the bones, ties the pixels to "
                "it with harmonic coordinates, renders the posed part and fills the area it left. The "
                "result comes as new layers (the original kept, hidden) or in place, in one undo step."),
            year="2025")
        procedure.add_path_argument("bones-path", "Rest bones",
                                    "Open path: one anchor per joint at rest, root first", True,
                                    GObject.ParamFlags.READWRITE)
        procedure.add_path_argument("pose-path", "Target pose",
                                    "Path with as many anchors, where the joints go (none: the rest "
                                    "path's second stroke)", True, GObject.ParamFlags.READWRITE)
        add_mode_and_fill(procedure, info)
        procedure.add_choice_argument("output", "Output", "Where the result goes", _choice(OUTPUTS),
                                      "new-layers", GObject.ParamFlags.READWRITE)
        for key, blurb in (("rest-name", "Name of the rest path used last"),
                           ("target-name", "Name of the target path used last (or drag/second-stroke)"),
                           ("drag-mode", "How dragging a joint moves the chain (fk, ik, free)"),
                           ("joints", "The joints dragged last (JSON)")):
            procedure.add_string_aux_argument(key, key, blurb, "fk" if key == "drag-mode" else "",
                                              GObject.ParamFlags.READWRITE)
        procedure.add_int_return_value("n-layers", "Layers", "How many layers the result made "
                                       "or changed", 0, 1000, 0, GObject.ParamFlags.READWRITE)
        return procedure


Gimp.main(PosecorePose.__gtype__, sys.argv)
