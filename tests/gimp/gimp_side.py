"""Helpers that run INSIDE GIMP (python-fu-eval) for the GIMP tests, like a user's script.

Shared by the batch scenarios (gimp_pose_batch.py) and the GUI session's controller
(gimp_gui_ctl.py): load the picture with a selection, draw bone paths, dump layers.
"""
import hashlib

import gi
gi.require_version("Gimp", "3.0")
gi.require_version("Gegl", "0.4")
from gi.repository import Gegl, Gimp, Gio  # noqa: E402

WORK = "/mnt/work"


def pixels(drawable):
    w, h = drawable.get_width(), drawable.get_height()
    return drawable.get_buffer().get(Gegl.Rectangle.new(0, 0, w, h), 1.0, "R'G'B'A u16",
                                     Gegl.AbyssPolicy.NONE)


def describe(image, tag):
    """Every layer's name, placement, visibility and pixels (dumped as raw R'G'B'A u16)."""
    out = []
    for i, layer in enumerate(image.get_layers()):
        raw = f"{tag}-{i}.raw"
        data = pixels(layer)
        with open(f"{WORK}/{raw}", "wb") as f:
            f.write(data)
        _, x, y = layer.get_offsets()
        out.append({"name": layer.get_name(), "visible": layer.get_visible(), "x": x, "y": y,
                    "width": layer.get_width(), "height": layer.get_height(), "raw": raw,
                    "sha1": hashlib.sha1(data).hexdigest()})
    return out


def make_path(image, name, strokes):
    """A path drawn like the Paths tool does: new on top of the list, and selected."""
    path = Gimp.Path.new(image, name)
    image.insert_path(path, None, 0)
    for joints in strokes:
        points = []
        for x, y in joints:          # control, anchor, control: a polyline through the joints
            points += [x, y, x, y, x, y]
        path.stroke_new_from_points(Gimp.PathStrokeType.BEZIER, points, False)
    image.set_selected_paths([path])
    return path


def load_with_selection(image_file, mask_file, precision=None):
    """The picture, its one layer, and the selection taken from a PNG's alpha (posecore's lasso)."""
    image = Gimp.file_load(Gimp.RunMode.NONINTERACTIVE, Gio.File.new_for_path(f"{WORK}/{image_file}"))
    if precision == "u16":   # 16-bit: the selection keeps posecore's coverage exactly
        image.convert_precision(Gimp.Precision.U16_NON_LINEAR)
    layer = image.get_layers()[0]
    mask = Gimp.file_load_layer(Gimp.RunMode.NONINTERACTIVE, image,
                                Gio.File.new_for_path(f"{WORK}/{mask_file}"))
    image.insert_layer(mask, None, 0)
    image.select_item(Gimp.ChannelOps.REPLACE, mask)
    image.remove_layer(mask)
    return image, layer


def run_scenarios(job_file, scenarios, scenario, results=None):
    """Run ``scenario(sc)`` for each and write the results beside the job file; an exception is
    recorded for the test to report, so one scenario cannot hide the others."""
    import json
    import traceback
    results = {} if results is None else results
    for sc in scenarios:
        try:
            results[sc["name"]] = scenario(sc)
        except Exception:
            results[sc["name"]] = {"exception": traceback.format_exc()}
    with open(job_file.replace(".job.json", ".result.json"), "w") as f:
        json.dump(results, f)
