"""The base class of image-format plugins: a format names its reader and writer, the rest is here.

posecore registers every installed format on every run, before it knows which file it will
open, so a format's module should import nothing heavy.  A :class:`FormatBase` subclass
names its functions as ``"module:function"`` strings (like an entry point); the base class

* imports each on first use (a failed import is a one-line error naming the format),
* derives ``can_read`` / ``can_write`` from which functions are named,
* provides ``read(path, limits)``, ``write(path, document)`` and, when a ``header_reader`` is
  named, ``header(path, limits)``;

and :func:`lazy_module_attributes` gives the plugin's package the same lazy import of the
names it re-exports.  posecore checks the strings when the format registers
(:mod:`posecore.contract`).  See ``plugins/ora`` and ``plugins/psd``, and ``docs/plugins.md``.
"""
from __future__ import annotations

import importlib
import importlib.util
from pathlib import Path
from typing import Any, Callable

from ..errors import PosecoreError


def load_target(target: str, what: str) -> Callable[..., Any]:
    """The function a ``"package.module:function"`` string names, imported now."""
    module, _, attr = target.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise PosecoreError(f"{what}: cannot load {target!r} ({type(exc).__name__}: {exc})") from None


def target_problem(target: Any) -> str | None:
    """Why ``target`` is not a ``"package.module:function"`` string of a module that is
    there (``None``: it is).  The module is found, not run (its parent packages are imported)."""
    if not isinstance(target, str):
        return f"is {type(target).__name__}, not a 'module:function' string"
    module, colon, attr = target.partition(":")
    if not colon or not all(n.isidentifier() for n in module.split(".") + [attr]):
        return f"{target!r} is not 'module:function'"
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        found = False
    return None if found else f"{target!r}: no module named {module!r}"


class FormatBase:
    """What a file-format plugin shares (see the module docstring).

    Subclasses set ``name``, ``extensions`` and at least one of ``reader`` / ``writer``::

        class OraFormat(posecore.FormatBase):
            name = "ora"
            extensions = ("ora",)
            reader = "posecore_ora.ora:read_ora"          # (path, limits) -> Document
            writer = "posecore_ora.ora:write_ora"         # (path, document) -> None
            header_reader = "posecore_ora.header:header_rows"
    """

    name: str = ""
    extensions: tuple[str, ...] = ()
    #: True: :meth:`write` gets the whole layer stack; False: the flat composite
    layered: bool = True
    #: ``"module:function"``: ``function(path, limits) -> Document`` ("": cannot read)
    reader: str = ""
    #: ``"module:function"``: ``function(path, document)``, writing exactly to ``path`` ("": cannot write)
    writer: str = ""
    #: optional ``"module:function"``: ``function(path, limits) -> [(width, height, channels,
    #: dtype), ...]``, the canvas and then every layer, read from the header alone
    header_reader: str = ""

    @property
    def can_read(self) -> bool:
        return bool(self.reader)

    @property
    def can_write(self) -> bool:
        return bool(self.writer)

    def _function(self, target: str) -> Callable[..., Any]:
        if not target:
            raise PosecoreError(f"image format {self.name!r} cannot do that (no function named)")
        return load_target(target, f"image format {self.name!r}")

    def read(self, path: Path, limits) -> Any:
        """The file as a :class:`~posecore.document.Document` (``reader``'s)."""
        return self._function(self.reader)(Path(path), limits)

    def write(self, path: Path, document) -> None:
        """Write ``document`` exactly to ``path`` (``writer``'s; posecore does the temp file and rename)."""
        self._function(self.writer)(Path(path), document)

    def header(self, path: Path, limits) -> list[tuple[int, int, int, str]]:
        """``(width, height, channels, dtype)`` of the canvas, then of every layer (``header_reader``'s)."""
        return self._function(self.header_reader)(Path(path), limits)


def lazy_module_attributes(package: str, where: dict[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` importing each name of ``where`` (name -> submodule, relative to
    ``package``) on first use: ``__getattr__ = lazy_module_attributes(__name__, {"read_ora": ".ora"})``."""
    def __getattr__(name: str) -> Any:
        if name in where:
            return getattr(importlib.import_module(where[name], package), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    return __getattr__

