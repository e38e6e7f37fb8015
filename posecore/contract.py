"""The plugin contract, checked: what a strategy must have, and what its methods must return.

:func:`check_strategy` runs when a plugin registers a strategy: a missing ``name`` or a
missing method of the family's Protocol (:data:`posecore.strategies.PROTOCOLS`) is a
:class:`~posecore.errors.PosecoreError` naming the plugin and the method.
:class:`Checked` is a strategy as posecore calls it: the results of the methods in
:data:`RESULT_CHECKS` are checked (a filler returning the wrong shape, a generator returning
no :class:`~posecore.data.Cage`, ...) and a wrong one is an error naming the plugin.
"""
from __future__ import annotations

from typing import Any, Callable

import numpy as np

from .data import Cage, Patch, Weights
from .document import Document
from .errors import PosecoreError
from .strategies import PROTOCOLS

#: a method required only when the strategy says it can (image formats)
CONDITIONAL = {("image_formats", "read"): "can_read", ("image_formats", "write"): "can_write"}


def pretty(family: str) -> str:
    """``cage_generators`` -> ``cage generator``."""
    return family.replace("_", " ")[:-1]


def required_members(family: str) -> tuple[list[str], list[str]]:
    """(attributes, methods) a strategy of ``family`` must have, read off its Protocol
    (an attribute the Protocol gives a value is optional)."""
    proto = PROTOCOLS[family]
    attributes = [a for a in getattr(proto, "__annotations__", {})
                  if not a.startswith("_") and a not in vars(proto)]
    methods = [m for m, v in vars(proto).items() if not m.startswith("_") and callable(v)]
    return attributes, methods


def check_strategy(strategy: Any, family: str, plugin: str) -> str:
    """The strategy's name, after checking it against its family's Protocol."""
    name = getattr(strategy, "name", None)
    if not isinstance(name, str) or not name:
        raise PosecoreError(f"plugin {plugin!r} registered a {pretty(family)} without a name "
                            f"(give it a `name` string)")
    attributes, methods = required_members(family)
    for attr in attributes:
        if not hasattr(strategy, attr):
            raise PosecoreError(f"plugin {plugin!r}: {pretty(family)} {name!r} has no attribute {attr!r}")
    for method in methods:
        flag = CONDITIONAL.get((family, method))
        if flag is not None and not getattr(strategy, flag, True):
            continue
        if not callable(getattr(strategy, method, None)):
            raise PosecoreError(f"plugin {plugin!r}: {pretty(family)} {name!r} has no method "
                                f"{method!r} (see posecore.strategies.{PROTOCOLS[family].__name__})")
    problem = FAMILY_CHECKS[family](strategy) if family in FAMILY_CHECKS else None
    if problem:
        raise PosecoreError(f"plugin {plugin!r}: {pretty(family)} {name!r}: {problem}")
    return name


def _format_problem(strategy: Any) -> str | None:
    """What is wrong with an image format beyond its Protocol (``None``: nothing)."""
    from .formats.base import FormatBase, target_problem
    if not (getattr(strategy, "can_read", True) or getattr(strategy, "can_write", True)):
        return "it can neither read nor write (a FormatBase names a `reader` or a `writer`)"
    if isinstance(strategy, FormatBase):
        for attr in ("reader", "writer", "header_reader"):
            value = getattr(strategy, attr)
            problem = value and target_problem(value)
            if problem:
                return f"{attr} {problem}"
    return None


#: family -> check(strategy) giving None or what is wrong, run after the Protocol's
FAMILY_CHECKS: dict[str, Callable[[Any], str | None]] = {"image_formats": _format_problem}


# --------------------------------------------------------------------------- results

def _array(value, shape: tuple, what: str) -> str | None:
    """None when ``value`` is a finite numeric array of ``shape`` (None in it: any size)."""
    if not isinstance(value, np.ndarray):
        return f"{type(value).__name__}, not {what} (a numpy array)"
    ok = value.ndim == len(shape) and all(s is None or s == v for s, v in zip(shape, value.shape))
    if not ok:
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        return f"an array of shape {value.shape}, not {what} {want}"
    if value.dtype.kind not in "fiub":
        return f"an array of {value.dtype}, not numbers"
    if value.dtype.kind == "f" and not np.isfinite(value).all():
        return f"{what} with NaN or infinite values"
    return None


def _cage(result, *_, **__) -> str | None:
    if not isinstance(result, Cage):
        return f"{type(result).__name__}, not a posecore.Cage"
    k = len(result.vertices)
    problem = _array(np.asarray(result.vertices), (None, 2), "cage vertices")
    if problem is None and k < 3:
        problem = f"a cage of {k} vertices (a polygon needs 3)"
    for attr in ("owners", "frames", "extra"):
        problem = problem or _array(np.asarray(getattr(result, attr)), (k,), f"{attr} (one per vertex)")
    return problem or _array(np.asarray(result.local), (k, 2), "local (one [u, v] per vertex)")


def _weights(result, cage, *_, **__) -> str | None:
    if not isinstance(result, Weights):
        return f"{type(result).__name__}, not posecore.Weights"
    m = len(result.points)
    return (_array(result.points, (None, 2), "mesh points")
            or _array(result.triangles, (None, 3), "triangles")
            or _array(result.values, (m, len(cage.vertices)), "values (mesh points x cage vertices)"))


def _posed_cage(result, cage, *_, **__) -> str | None:
    return _array(result, (len(cage.vertices), 2), "posed cage vertices")


def _patch(result, *_, **__) -> str | None:
    if not isinstance(result, Patch):
        return f"{type(result).__name__}, not a posecore.Patch"
    return _array(result.pixels, (None, None, 4), "pixels (h, w, 4)")


def _filled(result, layer, *_, **__) -> str | None:
    return _array(result, layer.shape, "the filled layer")


def _document(result, *_, **__) -> str | None:
    return None if isinstance(result, Document) else f"{type(result).__name__}, not a posecore.Document"


#: (family, method) -> check(result, *the call's arguments) giving None or what is wrong (extra
#: arguments a strategy takes beyond its Protocol's pass through unchecked)
RESULT_CHECKS: dict[tuple[str, str], Callable[..., str | None]] = {
    ("cage_generators", "build"): _cage,
    ("cage_generators", "deform"): _posed_cage,
    ("weight_solvers", "solve"): _weights,
    ("warpers", "warp"): _patch,
    ("hole_fillers", "fill"): _filled,
    ("image_formats", "read"): _document,
}


class Checked:
    """A registered strategy as posecore calls it: attributes pass through, the results of
    the methods in :data:`RESULT_CHECKS` are checked, naming the plugin when one is wrong."""

    __slots__ = ("strategy", "family", "plugin")

    def __init__(self, strategy: Any, family: str, plugin: str):
        self.strategy, self.family, self.plugin = strategy, family, plugin

    def __getattr__(self, attr: str):
        if attr in Checked.__slots__ or attr.startswith("__"):  # not set yet (copy, pickle)
            raise AttributeError(attr)
        value = getattr(self.strategy, attr)
        check = RESULT_CHECKS.get((self.family, attr))
        if check is None:
            return value

        def checked(*args, **kwargs):
            result = value(*args, **kwargs)
            problem = check(result, *args, **kwargs)
            if problem:
                raise PosecoreError(f"{pretty(self.family)} {self.strategy.name!r} (plugin "
                                    f"{self.plugin!r}): {attr}() returned {problem}")
            return result
        return checked

    def __repr__(self) -> str:
        return f"Checked({self.strategy!r}, plugin={self.plugin!r})"
