"""The plugin-misuse rows of the bad-input catalogue (tests/test_bad_input.py adds them to CASES).

Each row installs a small broken plugin the way pip would (a module plus a ``.dist-info``
with a ``posecore`` entry point) into ``site/`` of the run's folder, puts it on PYTHONPATH
and runs ``posecore pose``: every misuse is one line naming the plugin, exit 2.
"""
from __future__ import annotations

import copy
from pathlib import Path

HEAD = "import numpy as np\nimport posecore\n\n"
HOOK = "@posecore.hookimpl\ndef posecore_register_{family}(register):\n    register({obj})\n"

#: (id, what the user did, the plugin's source, spec changes, the message after "posecore: error: ")
ROWS = [
    ("plugin-import-error", "an installed plugin fails to import",
     "import nothere\n", {},
     "plugin 'bad' failed to load: ModuleNotFoundError: No module named 'nothere'"),
    ("plugin-unknown-hook", "a plugin's hook name is misspelt (`posecore_register_hole_filler`)",
     "@posecore.hookimpl\ndef posecore_register_hole_filler(register):\n    pass\n", {},
     "plugin 'bad': unknown hook 'posecore_register_hole_filler' (posecore's hooks: "
     "posecore_register_cage_generators, posecore_register_hole_fillers, "
     "posecore_register_image_formats, posecore_register_selection_sources, "
     "posecore_register_warpers, posecore_register_weight_solvers)"),
    ("plugin-hook-argument", "a plugin's hook takes `reg` instead of `register`",
     "@posecore.hookimpl\ndef posecore_register_hole_fillers(reg):\n    pass\n", {},
     "plugin 'bad': hook 'posecore_register_hole_fillers' takes (reg); posecore's hooks take (register)"),
    ("plugin-missing-method", "a plugin registers a hole-filler without `fill`",
     "class Lazy:\n    name = 'lazy'\n\n\n" + HOOK.format(family="hole_fillers", obj="Lazy()"), {},
     "plugin 'bad': hole filler 'lazy' has no method 'fill' (see posecore.strategies.HoleFiller)"),
    ("plugin-no-name", "a plugin registers a warper without a `name`",
     "class Anon:\n    def warp(self, *args):\n        pass\n\n\n" + HOOK.format(family="warpers", obj="Anon()"),
     {}, "plugin 'bad' registered a warper without a name (give it a `name` string)"),
    ("plugin-duplicate-name", "a plugin registers a second hole-filler named `auto`",
     "class Auto:\n    name = 'auto'\n\n    def fill(self, layer, hole, avoid):\n        return layer\n\n\n"
     + HOOK.format(family="hole_fillers", obj="Auto()"), {},
     "duplicate hole filler 'auto': provided by both 'bad' and 'fillers'"),
    ("plugin-hook-raises", "a plugin's hook raises while registering",
     "@posecore.hookimpl\ndef posecore_register_warpers(register):\n    1 / 0\n", {},
     "plugin 'bad' failed in posecore_register_warpers: ZeroDivisionError: division by zero"),
    ("plugin-fill-wrong-shape", "`\"fill\": \"rgb\"`, a plugin filler that returns RGB, not RGBA",
     "class Rgb:\n    name = 'rgb'\n\n    def fill(self, layer, hole, avoid):\n        return layer[..., :3]\n\n\n"
     + HOOK.format(family="hole_fillers", obj="Rgb()"), {"fill": "rgb"},
     "hole filler 'rgb' (plugin 'bad'): fill() returned an array of shape (80, 120, 3), "
     "not the filled layer (80, 120, 4)"),
    ("plugin-cage-not-a-cage", "`\"cage_generator\": \"square\"`, whose `build` returns a list",
     "class Square(posecore.CageBase):\n    name = 'square'\n\n    def build(self, bones, selection):\n"
     "        return [[0, 0], [10, 0], [10, 10]]\n\n\n" + HOOK.format(family="cage_generators", obj="Square()"),
     {"cage_generator": "square"},
     "spec parts[0] (bar): cage generator 'square' (plugin 'bad'): build() returned list, not a posecore.Cage"),
    ("plugin-format-bad-reader", "a plugin's `FormatBase` names its reader `posecore_bad.read` (no `:`)",
     "class Tga(posecore.FormatBase):\n    name = 'tga2'\n    extensions = ('tga',)\n"
     "    reader = 'posecore_bad.read'\n\n\n" + HOOK.format(family="image_formats", obj="Tga()"), {},
     "plugin 'bad': image format 'tga2': reader 'posecore_bad.read' is not 'module:function'"),
    ("plugin-format-missing-module", "a plugin's `FormatBase` names a writer in a module that is not there",
     "class Tga(posecore.FormatBase):\n    name = 'tga2'\n    extensions = ('tga',)\n"
     "    writer = 'posecore_bad_io:write'\n\n\n" + HOOK.format(family="image_formats", obj="Tga()"), {},
     "plugin 'bad': image format 'tga2': writer 'posecore_bad_io:write': no module named 'posecore_bad_io'"),
]


def plugin_cases(Case, E: str, GOOD: dict, write_spec, bar) -> list:
    """The rows, as ``Case``s of tests/test_bad_input.py."""
    def row(source: str, changes: dict):
        def make(d: Path):
            site = d / "site"
            (site / "bad-1.0.dist-info").mkdir(parents=True)
            (site / "posecore_bad.py").write_text(HEAD + source, encoding="utf-8")
            (site / "bad-1.0.dist-info" / "METADATA").write_text(
                "Metadata-Version: 2.1\nName: bad\nVersion: 1.0\n", encoding="utf-8")
            (site / "bad-1.0.dist-info" / "entry_points.txt").write_text(
                "[posecore]\nbad = posecore_bad\n", encoding="utf-8")
            bar(d)
            write_spec(d, {**copy.deepcopy(GOOD), **changes})
            return ["pose", "in.png", "-s", "spec.json", "-o", "out.png"]
        return make

    env = {"PYTHONPATH": "site", "PYTHONDONTWRITEBYTECODE": "1"}
    return [Case(id_, "plugins", what, E + message, row(source, changes), env=env)
            for id_, what, source, changes, message in ROWS]
