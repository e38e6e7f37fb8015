"""OpenCV's inpainting as posecore hole-fillers: a third-party plugin registered through
the ``posecore`` entry-point group (see this package's ``pyproject.toml``).

Spec names: ``{"fill": "opencv-telea"}``, ``"opencv-ns"``, ``"opencv-fsr"`` (xphoto
FSR, fast), ``"opencv-fsr-best"`` and ``"opencv-shiftmap"`` (xphoto).
"""
from posecore.plugins import hookimpl

from .fillers import METHODS, OpenCVFiller, inpaint_rgba

__all__ = ["METHODS", "OpenCVFiller", "inpaint_rgba", "posecore_register_hole_fillers"]


@hookimpl
def posecore_register_hole_fillers(register):
    for method in METHODS:
        register(OpenCVFiller(method))
