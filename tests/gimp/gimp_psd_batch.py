# Runs INSIDE gimp-console-3.0 (python-fu-eval): GIMP's own PSD export and import.
# JOB (set by the caller) names a JSON file {"scenarios": [...]}; each scenario either builds a
# layered image and exports it as PSD ("export"), or opens a PSD ("open"); both describe the
# layer tree and dump GIMP's projection (visible layers merged) as raw straight R'G'B'A u8.
import json
import traceback

import gi
gi.require_version("Gimp", "3.0")
gi.require_version("Gegl", "0.4")
from gi.repository import Gegl, Gimp, Gio  # noqa: E402

WORK = "/mnt/work"
job = json.load(open(JOB))  # noqa: F821 - JOB comes from the -b command


def tree(items):
    out = []
    for layer in items:  # GIMP lists topmost first
        _, x, y = layer.get_offsets()
        entry = {"name": layer.get_name(), "visible": layer.get_visible(), "x": x, "y": y,
                 "width": layer.get_width(), "height": layer.get_height(),
                 "opacity": layer.get_opacity(), "mode": layer.get_mode().value_nick,
                 "group": layer.is_group(), "mask": layer.get_mask() is not None,
                 "composite_space": layer.get_composite_space().value_nick,
                 "blend_space": layer.get_blend_space().value_nick}
        if layer.is_group():
            entry["children"] = tree(layer.get_children())
        out.append(entry)
    return out


def projection(image, name):
    dup = image.duplicate()
    merged = dup.merge_visible_layers(Gimp.MergeType.CLIP_TO_IMAGE)
    w, h = dup.get_width(), dup.get_height()
    _, x, y = merged.get_offsets()
    data = merged.get_buffer().get(Gegl.Rectangle.new(x, y, w, h), 1.0, "R'G'B'A u8", Gegl.AbyssPolicy.NONE)
    open(f"{WORK}/{name}", "wb").write(data)
    dup.delete()
    return name


MODES = {"normal": Gimp.LayerMode.NORMAL, "multiply": Gimp.LayerMode.MULTIPLY,
         "multiply-legacy": Gimp.LayerMode.MULTIPLY_LEGACY, "screen": Gimp.LayerMode.SCREEN}


def export(sc):
    image = Gimp.Image.new(sc["width"], sc["height"], Gimp.ImageBaseType.RGB)
    made = {}
    for spec in sc["layers"]:  # bottom first
        parent = made.get(spec.get("parent"))
        if spec.get("group"):
            layer = Gimp.GroupLayer.new(image, spec["name"])
        else:
            x, y, w, h = spec["rect"]
            layer = Gimp.Layer.new(image, spec["name"], w, h, Gimp.ImageType.RGBA_IMAGE,
                                   spec.get("opacity", 100.0), MODES[spec.get("mode", "normal")])
        image.insert_layer(layer, parent, 0)  # position 0: on top of its siblings
        if not spec.get("group"):
            layer.set_offsets(x, y)
            buf = layer.get_buffer()
            pixels = spec.get("pixels")
            data = bytes(pixels) if pixels else bytes(spec["rgba"]) * (w * h)
            buf.set(Gegl.Rectangle.new(0, 0, w, h), "R'G'B'A u8", data)
            buf.flush()
            layer.update(0, 0, w, h)
        if spec.get("hidden"):
            layer.set_visible(False)
        if "mask" in spec:  # a layer mask: grey values over the layer
            mask = layer.create_mask(Gimp.AddMaskType.WHITE)
            layer.add_mask(mask)
            mbuf = mask.get_buffer()
            mbuf.set(Gegl.Rectangle.new(0, 0, w, h), "Y u8", bytes(spec["mask"]))  # coverage: linear
            mbuf.flush()
            mask.update(0, 0, w, h)
        if sc.get("perceptual"):  # composite as Photoshop does (GIMP's default is linear light)
            layer.set_composite_space(Gimp.LayerColorSpace.RGB_PERCEPTUAL)
            layer.set_blend_space(Gimp.LayerColorSpace.RGB_PERCEPTUAL)
        made[spec["name"]] = layer
    proj = projection(image, sc["projection"])
    Gimp.file_save(Gimp.RunMode.NONINTERACTIVE, image, Gio.File.new_for_path(f"{WORK}/{sc['path']}"), None)
    record = {"tree": tree(image.get_layers()), "projection": proj}
    image.delete()
    return record


def open_(sc):
    image = Gimp.file_load(Gimp.RunMode.NONINTERACTIVE, Gio.File.new_for_path(f"{WORK}/{sc['path']}"))
    record = {"width": image.get_width(), "height": image.get_height(),
              "precision": image.get_precision().value_nick, "tree": tree(image.get_layers()),
              "projection": projection(image, sc["projection"])}
    image.delete()
    return record


results = {}
for sc in job["scenarios"]:
    try:
        results[sc["name"]] = (export if sc["kind"] == "export" else open_)(sc)
    except Exception:  # recorded for the test to report, so one scenario cannot hide the others
        results[sc["name"]] = {"exception": traceback.format_exc()}
with open(JOB.replace(".job.json", ".result.json"), "w") as f:  # noqa: F821
    json.dump(results, f)
