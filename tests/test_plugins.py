"""The plugin system: registries, duplicates, and an out-of-tree plugin selected by name."""
import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import posecore
from posecore import plugins
from posecore.errors import PosecoreError

from helpers import SAMPLES

BUILTINS = {
    "selection_sources": {"polygon", "alpha", "mask", "wand"},
    "cage_generators": {"bones"},
    "weight_solvers": {"harmonic", "harmonic-grid"},
    "warpers": {"mesh", "forward"},
    "hole_fillers": {"none", "auto"},
    "image_formats": {"oiio"},
}


def test_every_family_has_its_builtins_registered_as_plugins():
    reg = plugins.registry()
    for family, names in BUILTINS.items():
        assert names <= set(reg.names(family)), family
        for name in names:
            assert reg.entry(family, name).plugin in plugins.builtin_modules()


def test_builtins_come_through_the_entry_point_group():
    from importlib import metadata
    eps = {ep.value for ep in metadata.entry_points(group="posecore")}
    assert set(plugins.builtin_modules().values()) <= eps


class Twice:
    @posecore.hookimpl
    def posecore_register_warpers(self, register):
        register(type("W", (), {"name": "mesh", "warp": lambda self, *a: None})())


def test_duplicate_names_are_an_error():
    plugins.register_plugin(Twice(), name="twice")
    try:
        with pytest.raises(PosecoreError, match="duplicate warper 'mesh'.*'warpers' and 'twice'"):
            plugins.registry()
    finally:
        plugins.unregister_plugin("twice")
    assert plugins.registry().entry("warpers", "mesh").strategy.__class__.__name__ == "MeshWarper"


PLUGIN = '''
import numpy as np
import posecore


class Ellipse:
    """A selection source: {"op": "add", "ellipse": [cx, cy, rx, ry]}."""
    name = "ellipse"

    def parse(self, raw, where, base_dir):
        if not (isinstance(raw, list) and len(raw) == 4):
            raise posecore.PosecoreError(f"{where}: expected [cx, cy, rx, ry]")
        return [float(v) for v in raw]

    def coverage(self, params, layer, where):
        cx, cy, rx, ry = params
        h, w = layer.shape[:2]
        y, x = np.mgrid[0:h, 0:w] + 0.5
        return ((((x - cx) / rx) ** 2 + ((y - cy) / ry) ** 2) <= 1).astype(np.float32)


class Tint:
    """A hole-filler that paints the vacated area magenta (to be seen)."""
    name = "magenta"

    def fill(self, layer, hole, avoid):
        out = layer.copy()
        out[hole] = [1.0, 0.0, 1.0, 1.0]
        return out


@posecore.hookimpl
def posecore_register_selection_sources(register):
    register(Ellipse())


@posecore.hookimpl
def posecore_register_hole_fillers(register):
    register(Tint())
'''


def install_example(tmp_path):
    """Install an out-of-tree plugin the way pip would: a module + dist-info with an entry point."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "posecore_example.py").write_text(PLUGIN)
    info = site / "posecore_example-1.0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: posecore-example\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text("[posecore]\nexample = posecore_example\n")
    return site


def test_out_of_tree_plugin_is_listed_and_selected_by_name_from_a_spec(tmp_path):
    site = install_example(tmp_path)
    spec = json.loads((SAMPLES / "man_01.pose.json").read_text())
    spec["fill"] = "magenta"
    spec["parts"][0]["selection"] = [{"op": "add", "ellipse": [160, 360, 60, 150]}]
    (tmp_path / "spec.json").write_text(json.dumps(spec))
    env = {"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin"}
    listing = subprocess.run([sys.executable, "-m", "posecore", "plugins"], env=env,
                             capture_output=True, text=True, check=True).stdout
    assert "ellipse" in listing and "magenta" in listing and "example" in listing
    out = tmp_path / "out.png"
    run = subprocess.run([sys.executable, "-m", "posecore", "pose", str(SAMPLES / "man_01.png"),
                          "-s", str(tmp_path / "spec.json"), "-o", str(out)],
                         env=env, capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    pixels = posecore.read_document(out).composite()
    magenta = (pixels[..., 0] > 0.99) & (pixels[..., 1] < 0.01) & (pixels[..., 2] > 0.99)
    assert magenta.sum() > 1000  # the plugin's filler ran on the vacated area
    # the allow-list keeps it out
    env["POSECORE_PLUGINS"] = ""
    listing = subprocess.run([sys.executable, "-m", "posecore", "plugins"], env=env,
                             capture_output=True, text=True, check=True).stdout
    assert "ellipse" not in listing and "harmonic" in listing
