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


# --------------------------------------------------------------------------- the contract

class Square(posecore.CageBase):
    """A throwaway generator: the selection's box, 6 px out; posing is the base class's."""
    name = "square"

    def build(self, bones, selection):
        x0, y0, x1, y1 = selection.bbox()
        return self.hang(bones, [[x0 - 6, y0 - 6], [x1 + 6, y0 - 6], [x1 + 6, y1 + 6], [x0 - 6, y1 + 6]])


class SquarePlugin:
    @posecore.hookimpl
    def posecore_register_cage_generators(self, register):
        register(Square())


def test_cage_base_poses_what_build_hangs():
    bones = np.array([[20.0, 50.0], [60.0, 50.0], [100.0, 50.0]])
    cov = np.zeros((100, 120), np.float32)
    cov[40:60, 15:105] = 1.0
    cage = Square().build(bones, posecore.Selection(cov))
    assert cage.generator == "square" and len(cage.vertices) == 4
    assert np.allclose(cage.vertices, [[9, 34], [111, 34], [111, 66], [9, 66]])
    # the whole chain turned 90 degrees about the root: natural mode turns every vertex with it
    turn = np.array([[0.0, -1.0], [1.0, 0.0]])
    pose = (bones - bones[0]) @ turn.T + bones[0]
    posed = Square().deform(cage, bones, pose, "natural", "moved")
    assert np.allclose(posed, (cage.vertices - bones[0]) @ turn.T + bones[0])
    # translate: each vertex moves with its bone's ends, orientation kept
    shifted = Square().deform(cage, bones, bones + [5.0, -3.0], "translate", "moved")
    assert np.allclose(shifted, cage.vertices + [5.0, -3.0])
    with pytest.raises(PosecoreError, match="not a simple polygon"):
        Square().hang(bones, [[0, 0], [10, 10], [10, 0], [0, 10]])


def test_a_runtime_generator_goes_through_the_pipeline_and_its_results_are_checked():
    plugins.register_plugin(SquarePlugin(), name="square-plugin")
    try:
        spec = json.loads((SAMPLES / "man_01.pose.json").read_text())
        spec["cage_generator"] = "square"
        spec = posecore.load_spec(spec, base_dir=SAMPLES)
        layer = posecore.read_document(SAMPLES / "man_01.png").composite()
        rig = posecore.build_rig(layer, spec.parts[0], spec)
        assert rig.cage.generator == "square" and len(rig.cage.vertices) == 4
        posed = posecore.pose_part(rig, spec.parts[0].pose)
        assert posed.patch.pixels.shape[2] == 4
        # a result of the wrong shape names the plugin (deform is checked too)
        with pytest.raises(PosecoreError, match=r"^cage generator 'square' \(plugin 'square-plugin'\): "
                                                r"deform\(\) returned an array of shape \(3, 2\)"):
            checked = plugins.get("cage_generators", "square")
            assert checked.name == "square"           # attributes pass through
            checked.strategy.deform = lambda *a, **k: np.zeros((3, 2))
            checked.deform(rig.cage, rig.bones, rig.bones, "natural", "moved")
    finally:
        plugins.unregister_plugin("square-plugin")


def test_misuse_is_refused_when_the_plugin_registers():
    class NoFill:
        name = "nofill"

    class Plugin:
        @posecore.hookimpl
        def posecore_register_hole_fillers(self, register):
            register(NoFill())

    plugins.register_plugin(Plugin(), name="nofill-plugin")
    try:
        with pytest.raises(PosecoreError, match=r"^plugin 'nofill-plugin': hole filler 'nofill' has no method 'fill'"):
            plugins.registry()
    finally:
        plugins.unregister_plugin("nofill-plugin")

    class Typo:
        @posecore.hookimpl
        def posecore_register_warper(self, register):
            pass

    with pytest.raises(PosecoreError, match=r"^plugin 'typo': unknown hook 'posecore_register_warper'"):
        plugins.register_plugin(Typo(), name="typo")
    assert not plugins.pm.has_plugin("typo")
    assert "mesh" in plugins.registry().names("warpers")


# --------------------------------------------------------------------------- format plugins

class FlipFormat(posecore.FormatBase):
    """A throwaway format: ``.flip`` files are PNGs read upside down (functions named, not imported)."""
    name = "flip"
    extensions = ("flip",)
    reader = "test_plugins:read_flip"
    writer = "test_plugins:write_flip"


def read_flip(path, limits):
    import shutil
    png = path.with_suffix(".tmp.png")
    shutil.copyfile(path, png)
    doc = posecore.read_document(png, limits)
    png.unlink()
    flipped = np.ascontiguousarray(doc.composite()[::-1])
    return posecore.Document(doc.width, doc.height, posecore.Group(children=(posecore.Layer("flip", flipped),)),
                             doc.pixel_format)


def write_flip(path, document):
    path.write_bytes(b"FLIP" + document.composite().tobytes())


class FormatPlugin:
    def __init__(self, fmt):
        self.fmt = fmt

    @posecore.hookimpl
    def posecore_register_image_formats(self, register):
        register(self.fmt)


def test_format_base_reads_and_writes_through_the_named_functions(tmp_path):
    fmt = FlipFormat()
    assert fmt.can_read and fmt.can_write and fmt.layered
    plugins.register_plugin(FormatPlugin(fmt), name="flip-plugin")
    try:
        src = tmp_path / "in.flip"
        src.write_bytes((SAMPLES / "man_01.png").read_bytes())
        doc = posecore.read_document(src)
        plain = posecore.read_document(SAMPLES / "man_01.png").composite()
        assert np.array_equal(doc.composite(), plain[::-1])
        posecore.write_document(tmp_path / "out.flip", doc)
        assert (tmp_path / "out.flip").read_bytes()[:4] == b"FLIP"
        # a reader returning something else than a Document names the plugin
        with pytest.raises(PosecoreError, match=r"^image format 'flip' \(plugin 'flip-plugin'\): "
                                                r"read\(\) returned ndarray, not a posecore.Document"):
            fmt.read = lambda path, limits: np.zeros(3)
            posecore.read_document(src)
        del fmt.read
        fmt.reader = "posecore:no_such_function"
        with pytest.raises(PosecoreError, match=r"^image format 'flip': cannot load 'posecore:no_such_function'"):
            posecore.read_document(src)
    finally:
        plugins.unregister_plugin("flip-plugin")


def test_a_format_that_can_do_nothing_is_refused():
    class Nothing(posecore.FormatBase):
        name = "nothing"
        extensions = ("nothing",)

    plugins.register_plugin(FormatPlugin(Nothing()), name="nothing-plugin")
    try:
        with pytest.raises(PosecoreError, match=r"^plugin 'nothing-plugin': image format 'nothing': "
                                                r"it can neither read nor write"):
            plugins.registry()
    finally:
        plugins.unregister_plugin("nothing-plugin")


def test_every_family_has_a_typed_documented_hookspec():
    import inspect
    from posecore import hookspecs
    from posecore.strategies import PROTOCOLS, Register
    assert sorted(plugins.FAMILIES.values()) == sorted(  # (a misspelt hook leaves a caller without spec)
        name for name, caller in vars(plugins.pm.hook).items() if getattr(caller, "spec", None))
    for family, protocol in PROTOCOLS.items():
        spec = getattr(hookspecs, plugins.FAMILIES[family])
        assert list(inspect.signature(spec).parameters) == ["register"]
        assert spec.__annotations__["register"] == Register[protocol]
        assert protocol.__name__ in spec.__doc__ and inspect.getdoc(protocol) in spec.__doc__
        assert vars(protocol).get("__doc__")  # its own docstring, not Protocol's
        assert plugins.pm.hook.__dict__[plugins.FAMILIES[family]].spec.argnames == ("register",)
