"""The hooks a posecore plugin can implement.

Every hook receives one argument, ``register``: call it with each strategy the
plugin provides.  A strategy is any object with a ``name`` attribute and the
methods of its family (see :mod:`posecore.strategies`).  Names are unique per
family across all installed plugins; a duplicate is an error.

A plugin is a module (or object) with functions decorated by
:data:`posecore.hookimpl`, published under the ``posecore`` entry-point group::

    [project.entry-points.posecore]
    myplugin = "myplugin"

The built-in strategies are registered in exactly this way.
"""
import pluggy

hookspec = pluggy.HookspecMarker("posecore")


@hookspec
def posecore_register_selection_sources(register):
    """Register selection sources (spec key in a selection entry, e.g. ``polygon``)."""


@hookspec
def posecore_register_cage_generators(register):
    """Register cage generators (bones -> rest cage, and posed bones -> posed cage)."""


@hookspec
def posecore_register_weight_solvers(register):
    """Register weight solvers (cage -> mesh with per-vertex cage coordinates)."""


@hookspec
def posecore_register_warpers(register):
    """Register warpers (part pixels + rest/deformed mesh -> posed pixels)."""


@hookspec
def posecore_register_hole_fillers(register):
    """Register hole-fillers (fill the area a part moved away from)."""


@hookspec
def posecore_register_image_formats(register):
    """Register image formats (read and write files by extension)."""
