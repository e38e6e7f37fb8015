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
:mod:`posecore.strategies`, :class:`CageBase` for cage generators and :class:`FillerBase`
for hole-fillers.
"""
__version__ = "0.1.0"

from .cages.base import CageBase  # noqa: E402
from .data import Cage, Patch, PixelFormat, Rig, Selection, Weights  # noqa: E402
from .document import Document, Group, Layer  # noqa: E402
from .errors import PosecoreError, PosecoreWarning  # noqa: E402
from .fillers.base import FillerBase  # noqa: E402
from .formats import read_document, write_document  # noqa: E402
from .limits import Limits  # noqa: E402
from .pipeline import (Composition, PosedPart, apply_spec, build_rig, compose,  # noqa: E402
                       pose_part)
from .plugins import hookimpl, registry  # noqa: E402
from .spec import PartSpec, SelectionStep, Spec, load_spec  # noqa: E402

__all__ = [
    "Cage", "CageBase", "Composition", "Document", "FillerBase", "Group", "Layer", "Limits",
    "PartSpec", "Patch",
    "PixelFormat", "PosecoreError", "PosecoreWarning", "PosedPart", "Rig", "Selection",
    "SelectionStep", "Spec", "Weights", "apply_spec", "build_rig", "compose", "hookimpl",
    "load_spec", "pose_part", "read_document", "registry", "write_document",
]
