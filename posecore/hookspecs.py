"""The hooks a posecore plugin can implement (the guide: ``docs/plugins.md``).

Every hook receives one argument, ``register`` (typed ``Register[T]``, ``T`` the family's
Protocol): call it with each strategy the plugin provides.  A strategy is any object with a ``name`` and the methods of its
family's Protocol (:mod:`posecore.strategies`); posecore checks that when it
registers.  Names are unique per family across all installed plugins; a duplicate
is an error.

A plugin is a module (or object) with functions decorated by
:data:`posecore.hookimpl`, published under the ``posecore`` entry-point group::

    [project.entry-points.posecore]
    myplugin = "myplugin"

The built-in strategies are registered in exactly this way.  A hook with a name not
listed here, or with an argument other than ``register``, is an error naming the plugin.
"""
from __future__ import annotations

import pluggy

from .strategies import (CageGenerator, HoleFiller, ImageFormat, Register, SelectionSource,
                         Warper, WeightSolver)

hookspec = pluggy.HookspecMarker("posecore")


@hookspec
def posecore_register_selection_sources(register: Register[SelectionSource]) -> None:
    """Register selection sources: the key of a selection entry, e.g. ``{"op": "add", "polygon": ...}``."""


@hookspec
def posecore_register_cage_generators(register: Register[CageGenerator]) -> None:
    """Register cage generators (bones -> rest cage, posed bones -> posed cage; see ``CageBase``)."""


@hookspec
def posecore_register_weight_solvers(register: Register[WeightSolver]) -> None:
    """Register weight solvers (cage -> mesh with per-vertex cage coordinates)."""


@hookspec
def posecore_register_warpers(register: Register[Warper]) -> None:
    """Register warpers (part pixels + rest/posed mesh -> posed pixels)."""


@hookspec
def posecore_register_hole_fillers(register: Register[HoleFiller]) -> None:
    """Register hole-fillers (fill the area a part moved away from; see ``FillerBase``)."""


@hookspec
def posecore_register_image_formats(register: Register[ImageFormat]) -> None:
    """Register image formats (read and write files by extension)."""
