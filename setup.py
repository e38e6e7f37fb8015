"""Ships the Krita and GIMP adapters inside the wheel, as package data of ``posecore``.

The adapters live in ``plugins/krita`` and ``plugins/gimp`` (one copy, edited there); building
copies them to ``posecore/data/krita`` and ``posecore/data/gimp`` in the build tree, where
``posecore install krita|gimp`` finds them in an installed wheel (``posecore.install_*``).
Everything else is in ``pyproject.toml``.
"""
import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
#: (folder in the source tree, folder inside the installed ``posecore`` package)
ADAPTERS = (("plugins/krita", "data/krita"), ("plugins/gimp", "data/gimp"))


class BuildWithAdapters(build_py):
    def run(self):
        super().run()
        for src, dest in ADAPTERS:
            if not (HERE / src).is_dir():   # an sdist made without them: nothing to ship
                continue
            target = Path(self.build_lib) / "posecore" / dest
            shutil.rmtree(target, ignore_errors=True)
            shutil.copytree(HERE / src, target,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "config.json",
                                                          "posecore.json", "README.md"))


setup(cmdclass={"build_py": BuildWithAdapters})
