"""posecore: change the pose of a character in a finished 2D illustration.

The public API (see :mod:`posecore.pipeline` for the pipeline, top to bottom)::

    spec = posecore.load_spec("pose.json")
    doc = posecore.read_document("picture.png")
    result = posecore.apply_spec(doc, spec)           # all parts, filled, composited
    posecore.write_document("posed.png", result.document)

    # interactive: build once, pose many times
    rig = posecore.build_rig(layer_pixels, spec.parts[0], spec)
    posed = posecore.pose_part(rig, new_joints)       # posed.patch holds the pixels

Plugins (``docs/plugins.md``): :data:`hookimpl`, the Protocols of
:mod:`posecore.strategies`, :class:`CageBase` for cage generators, :class:`FillerBase`
for hole-fillers and :class:`FormatBase` for image formats.

Names are imported on first use, so that ``posecore`` on the command line can refuse a
bad file from its header before the numerical stack (numba, scipy) is loaded: a refused
bomb then costs a few tens of MB, not hundreds.
"""
import importlib

__version__ = "0.1.0"

_EXPORTS = {
    ".cages.base": ("CageBase",),
    ".fillers.base": ("FillerBase",),
    ".formats.base": ("FormatBase",),
    ".data": ("Cage", "Patch", "PixelFormat", "Rig", "Selection", "Weights"),
    ".document": ("Document", "Group", "Layer"),
    ".errors": ("PosecoreError", "PosecoreWarning"),
    ".formats": ("read_document", "write_document"),
    ".limits": ("Limits",),
    ".pipeline": ("Composition", "PosedPart", "apply_spec", "build_rig", "compose", "pose_part"),
    ".plugins": ("hookimpl", "registry"),
    ".spec": ("PartSpec", "SelectionStep", "Spec", "load_spec"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name):
    if name in _WHERE:
        value = getattr(importlib.import_module(_WHERE[name], __name__), name)
        globals()[name] = value
        return value
    try:  # a submodule: posecore.pipeline, posecore.formats, ...
        return importlib.import_module(f".{name}", __name__)
    except ModuleNotFoundError as exc:
        if exc.name != f"{__name__}.{name}":
            raise
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None


def __dir__():
    return sorted(set(globals()) | set(_WHERE))
