# Runs INSIDE gimp-console-3.0 (python-fu-eval): loads the picture with its selection, draws the
# rest bones and key poses as paths (in the order they play), runs Filters > Animation > Pose
# Animation non-interactively, and dumps the frames image's layers and the source image's state.
import json
import sys

sys.path.insert(0, "/mnt/work")
from gimp_side import run_scenarios, describe, load_with_selection, make_path  # noqa: E402

import gi  # noqa: E402
gi.require_version("Gimp", "3.0")
from gi.repository import Gimp  # noqa: E402

job = json.load(open(JOB))  # noqa: F821 - JOB comes from the -b command


def scenario(sc):
    image, layer = load_with_selection(job["image"], job["mask"], sc.get("precision"))
    paths = [make_path(image, name, [joints]) for name, joints in sc["paths"]]
    image.set_selected_layers([layer])
    image.clean_all()
    before = describe(image, f"{sc['name']}-before")
    proc = Gimp.get_pdb().lookup_procedure("plug-in-posecore-animate")
    config = proc.create_config()
    config.set_property("run-mode", Gimp.RunMode.NONINTERACTIVE)
    config.set_property("image", image)
    config.set_core_object_array("drawables", [layer])
    config.set_property("bones-path", paths[0] if sc.get("name_rest") else None)
    for key in ("duration", "fps", "loop", "ease", "mode", "fill"):
        if key in sc:
            config.set_property(key, sc[key])
    result = proc.run(config)
    status = result.index(0)
    record = {"status": status.value_nick, "menu": list(proc.get_menu_paths()) + [proc.get_menu_label()],
              "error": Gimp.get_pdb().get_last_error() if status != Gimp.PDBStatusType.SUCCESS else ""}
    if status == Gimp.PDBStatusType.SUCCESS:
        frames = result.index(1)
        record.update(n_frames=result.index(2), frames=describe(frames, sc["name"]),
                      size=[frames.get_width(), frames.get_height()])
        frames.delete()
    record.update(before=before, after=describe(image, f"{sc['name']}-after"), dirty=image.is_dirty(),
                  n_images=len(Gimp.get_images()))
    image.delete()
    return record


results = {}
run_scenarios(JOB, job["scenarios"], scenario, results)  # noqa: F821 - JOB comes from the -b command
