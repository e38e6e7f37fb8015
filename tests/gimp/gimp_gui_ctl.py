# Runs INSIDE the GIMP GUI (gimp-3.0 -b, python-fu-eval) for the dialog tests: a controller that
# sets up images the way a user would (picture, selection, bone paths drawn in a given order,
# shown in a display) and dumps layers on request, while xdotool drives the GUI itself.
# Commands arrive as /mnt/work/ctl/cmd-N.json; answers go to /mnt/work/ctl/res-N.json.
import json
import os
import sys
import time
import traceback

sys.path.insert(0, "/mnt/work")
from gimp_side import WORK, describe, load_with_selection, make_path  # noqa: E402

import gi  # noqa: E402
gi.require_version("Gimp", "3.0")
gi.require_version("Gegl", "0.4")
from gi.repository import Gegl, Gimp  # noqa: E402

images = {}


def open_image(cmd):
    image, layer = load_with_selection(cmd["image"], cmd["mask"], cmd.get("precision"))
    ids = {}
    for p in cmd["paths"]:            # in drawing order: each new path on top and selected
        path = make_path(image, p["name"], p["strokes"])
        path.set_visible(True)        # as the Paths tool shows it
        ids[p["name"]] = path.get_id()
    image.set_selected_layers([layer])
    image.clean_all()
    display = Gimp.Display.new(image)
    Gimp.displays_flush()
    images[cmd["tag"]] = (image, display)
    return {"image": image.get_id(), "paths": ids,
            "list": [p.get_name() for p in image.get_paths()],
            "selected": [p.get_name() for p in image.get_selected_paths()]}


def layers(cmd):
    image = images[cmd["tag"]][0]
    return {"layers": describe(image, cmd["dump"]), "dirty": image.is_dirty(),
            "paths": [p.get_name() for p in image.get_paths()]}


def names(cmd):
    """The layer names only: reads no pixels, so it can be polled while a plug-in writes them."""
    image = images[cmd["tag"]][0]
    return {"layers": [la.get_name() for la in image.get_layers()]}


def close(cmd):
    image, display = images.pop(cmd["tag"])
    image.clean_all()
    display.delete()
    return {}


def selection(cmd):
    """The image's selection as raw "Y u8" bytes (what the plug-in sends the worker)."""
    image = images[cmd["tag"]][0]
    w, h = image.get_width(), image.get_height()
    data = image.get_selection().get_buffer().get(Gegl.Rectangle.new(0, 0, w, h), 1.0, "Y u8",
                                                  Gegl.AbyssPolicy.NONE)
    with open(f"{WORK}/{cmd['dump']}", "wb") as f:
        f.write(data)
    return {"width": w, "height": h, "raw": cmd["dump"]}


def all_images(cmd):
    """Every open image: its name, size, layer names (top first) and whether it is dirty."""
    return {"images": [{"id": im.get_id(), "width": im.get_width(), "height": im.get_height(),
                        "layers": [la.get_name() for la in im.get_layers()], "dirty": im.is_dirty()}
                       for im in Gimp.get_images()]}


OPS = {"open": open_image, "layers": layers, "names": names, "close": close, "selection": selection, "images": all_images}


def serve():
    os.makedirs(f"{WORK}/ctl", exist_ok=True)
    with open(f"{WORK}/ctl/ready", "w") as f:
        f.write("ready")
    n = 0
    while True:
        path = f"{WORK}/ctl/cmd-{n}.json"
        if not os.path.exists(path):
            time.sleep(0.05)
            continue
        with open(path) as f:
            cmd = json.load(f)
        if cmd["op"] == "quit":
            break
        try:
            answer = {"ok": OPS[cmd["op"]](cmd)}
        except Exception:  # reported to the test
            answer = {"error": traceback.format_exc()}
        with open(f"{WORK}/ctl/res-{n}.json.tmp", "w") as f:
            json.dump(answer, f)
        os.replace(f"{WORK}/ctl/res-{n}.json.tmp", f"{WORK}/ctl/res-{n}.json")
        n += 1


def quit_gimp():
    proc = Gimp.get_pdb().lookup_procedure("gimp-quit")
    config = proc.create_config()
    config.set_property("force", True)
    proc.run(config)


serve()
quit_gimp()
