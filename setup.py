"""Ships the Krita and GIMP adapters inside the wheel, as package data of ``posecore``.

The adapters live in ``plugins/krita`` and ``plugins/gimp`` (one copy, edited there); building
copies them to ``posecore/data/krita`` and ``posecore/data/gimp`` in the build tree, where
``posecore install krita|gimp`` finds them in an installed wheel (``posecore.install_*``).
It also builds ``posecore.warpers._mapfill``, the source-map kernel and the bilinear sampler in
C (AVX2; the sampler also FMA), an optional extension: where it does not build (no compiler, not
x86-64) or the CPU lacks AVX2, ``posecore.warpers.maps`` runs the same kernel in numba and
samples with ``cv2.remap``.  Everything else is in ``pyproject.toml``.
"""
import shutil
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext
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


class BuildKernel(build_ext):
    """GCC/Clang flags that keep the C kernel's floats bitwise those of the numba kernel: no
    fused multiply-add contraction, no fast-math; -O2 (faster than -O3 for this kernel).  The
    sampler's fused multiply-adds (OpenCV's) are intrinsics, which -ffp-contract=off keeps."""

    def build_extensions(self):
        if self.compiler.compiler_type == "unix":
            for ext in self.extensions:
                ext.extra_compile_args = ["-O2", "-ffp-contract=off", "-fno-fast-math"]
        super().build_extensions()


MAPFILL = Extension("posecore.warpers._mapfill", ["posecore/warpers/_mapfill.c"], optional=True)

setup(cmdclass={"build_py": BuildWithAdapters, "build_ext": BuildKernel}, ext_modules=[MAPFILL])
