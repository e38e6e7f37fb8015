# Runs INSIDE gimp-console-3.0 (python-fu-eval), like a user's script would: loads the picture,
# makes the selection and the bone paths, calls the posecore procedure non-interactively, and
# dumps what came out (layer names, offsets, visibility, pixels as raw R'G'B'A u16) to /mnt/work.
# JOB (set by the caller) names a JSON file: {"image", "mask", "scenarios": [...]}.
import json
import os
import sys
import time
import traceback

sys.path.insert(0, "/mnt/work")
from gimp_side import run_scenarios, WORK, describe, load_with_selection, make_path  # noqa: E402

import gi  # noqa: E402
gi.require_version("Gimp", "3.0")
from gi.repository import Gimp, Gio  # noqa: E402

job = json.load(open(JOB))  # noqa: F821 - JOB comes from the -b command
READS = f"{WORK}/reads.json"   # the plug-in writes there which windows it sent (test hook)


def scenario(sc):
    image, layer = load_with_selection(job["image"], job["mask"], sc.get("precision"))
    rest, target_joints = sc["rest"], sc["target"]
    if sc.get("canvas"):   # the same picture on a big canvas: the layer grows with it
        w0, h0 = image.get_width(), image.get_height()
        cw, ch, ox, oy = sc["canvas"]
        image.resize(cw, ch, ox, oy)
        layer.resize_to_image_size()
        rest = [[x + ox, y + oy] for x, y in rest]
        target_joints = [[x + ox, y + oy] for x, y in target_joints]
    if sc.get("two_strokes"):
        bones = make_path(image, "bones", [rest, target_joints])
        target = None
    else:
        bones = make_path(image, "bones", [rest])
        target = make_path(image, "pose", [target_joints])
    image.set_selected_layers([layer])
    image.clean_all()
    before = describe(image, f"{sc['name']}-before") if not sc.get("canvas") else []
    n_paths = len(image.get_paths())
    if os.path.exists(READS):
        os.unlink(READS)

    pdb = Gimp.get_pdb()
    proc = pdb.lookup_procedure("plug-in-posecore-pose")
    config = proc.create_config()
    config.set_property("run-mode", Gimp.RunMode.NONINTERACTIVE)
    config.set_property("image", image)
    config.set_core_object_array("drawables", [layer])
    config.set_property("bones-path", bones)
    config.set_property("pose-path", target)
    config.set_property("mode", sc.get("mode", "natural"))
    config.set_property("fill", sc.get("fill", "auto"))
    config.set_property("output", sc.get("output", "new-layers"))
    t0 = time.monotonic()
    result = proc.run(config)
    seconds = time.monotonic() - t0
    status = result.index(0)
    if sc.get("canvas"):   # back to the picture's own area, to compare with the small canvas
        image.crop(w0, h0, ox, oy)
    error = pdb.get_last_error() if status != Gimp.PDBStatusType.SUCCESS else ""
    after = describe(image, sc["name"])
    record = {"status": status.value_nick, "error": error, "before": before, "after": after,
              "n_paths": [n_paths, len(image.get_paths())],
              "dirty": image.is_dirty(), "procedure": proc.get_name(), "seconds": seconds,
              "returned": [repr(result.index(i)) for i in range(1, result.length())],
              "reads": json.load(open(READS))["reads"] if os.path.exists(READS) else None}
    if sc.get("save_ora"):
        Gimp.file_save(Gimp.RunMode.NONINTERACTIVE, image, Gio.File.new_for_path(f"{WORK}/{sc['save_ora']}"),
                       None)
        record["ora"] = sc["save_ora"]
    image.delete()
    return record


results = {}
try:  # what the dialog offers: the choices the procedure registered
    proc = Gimp.get_pdb().lookup_procedure("plug-in-posecore-pose")
    results["choices"] = {arg: list(Gimp.param_spec_choice_get_choice(proc.find_argument(arg)).list_nicks())
                          for arg in ("mode", "fill", "output")}
    results["menu"] = list(proc.get_menu_paths()) + [proc.get_menu_label()]
except Exception:
    results["choices"] = {"exception": traceback.format_exc()}
run_scenarios(JOB, job["scenarios"], scenario, results)  # noqa: F821 - JOB comes from the -b command
