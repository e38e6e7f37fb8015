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

There is one hook per family of :data:`posecore.strategies.PROTOCOLS`, made here from that
table: ``posecore_register_<family>(register: Register[<Protocol>]) -> None``, documented by
the Protocol's docstring.  A new family is one row there and gets its hook, its check
(:mod:`posecore.contract`) and its line in ``posecore plugins``.
"""
from __future__ import annotations

import inspect
from typing import Callable

import pluggy

from .strategies import PROTOCOLS, Register

hookspec = pluggy.HookspecMarker("posecore")


def hook_name(family: str) -> str:
    """``hole_fillers`` -> ``posecore_register_hole_fillers``."""
    return f"posecore_register_{family}"


def _hookspec(family: str, protocol: type) -> Callable[..., None]:
    """The typed, documented hookspec of one family."""
    def hook(register):
        """(the docstring is set below, from the Protocol)"""
    hook.__name__ = hook.__qualname__ = hook_name(family)
    hook.__annotations__ = {"register": Register[protocol], "return": None}
    hook.__doc__ = (f"Register {family.replace('_', ' ')}: call ``register`` once with each "
                    f"strategy, a :class:`posecore.strategies.{protocol.__name__}`.\n\n"
                    + inspect.getdoc(protocol))
    return hookspec(hook)


#: family -> its hookspec, in the pipeline's order
HOOKS: dict[str, Callable[..., None]] = {family: _hookspec(family, protocol)
                                         for family, protocol in PROTOCOLS.items()}
globals().update({hook.__name__: hook for hook in HOOKS.values()})
__all__ = ["hookspec", "hook_name", "HOOKS", *(hook.__name__ for hook in HOOKS.values())]
