"""Plugin loading and the name -> strategy registries.

Plugins come from the ``posecore`` entry-point group.  posecore's own built-in
strategies are published there too (see ``pyproject.toml``), so they go through
exactly the path a third-party plugin does.

``POSECORE_PLUGINS`` is an allow-list: when set (comma separated entry-point
names, or empty for none), only the listed third-party plugins are loaded.  The
built-ins always load.
"""
from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field
from importlib import metadata

import pluggy

from . import hookspecs
from .errors import PosecoreError

hookimpl = pluggy.HookimplMarker("posecore")

ENTRY_POINT_GROUP = "posecore"

#: family name -> hook name; the order is the pipeline's order.
FAMILIES = {
    "selection_sources": "posecore_register_selection_sources",
    "cage_generators": "posecore_register_cage_generators",
    "weight_solvers": "posecore_register_weight_solvers",
    "warpers": "posecore_register_warpers",
    "hole_fillers": "posecore_register_hole_fillers",
    "image_formats": "posecore_register_image_formats",
}

#: The built-in plugin modules, as listed in pyproject's entry points.  Used only
#: when posecore runs from a source tree that was never installed.
BUILTIN_MODULES = {
    "selection": "posecore.selection.builtin",
    "cages": "posecore.cages.builtin",
    "solvers": "posecore.solvers.builtin",
    "warpers": "posecore.warpers.builtin",
    "fillers": "posecore.fillers.builtin",
    "formats": "posecore.formats.builtin",
}


@dataclass(frozen=True)
class Entry:
    """One registered strategy: its name, the object, and the plugin that provided it."""

    name: str
    strategy: object
    plugin: str


@dataclass
class Registry:
    """name -> :class:`Entry`, one mapping per hook family."""

    families: dict = field(default_factory=dict)

    def names(self, family: str) -> list[str]:
        return sorted(self.families[family])

    def entry(self, family: str, name: str) -> Entry:
        entries = self.families[family]
        if name not in entries:
            pretty = family.replace("_", " ")[:-1]
            known = ", ".join(sorted(entries)) or "none"
            raise PosecoreError(f"unknown {pretty} {name!r} (known: {known})")
        return entries[name]

    def get(self, family: str, name: str):
        return self.entry(family, name).strategy


pm = pluggy.PluginManager("posecore")
pm.add_hookspecs(hookspecs)
_loaded = False
_registry: Registry | None = None


def _allowed() -> set[str] | None:
    raw = os.environ.get("POSECORE_PLUGINS")
    if raw is None:
        return None
    return {name.strip() for name in raw.split(",") if name.strip()}


def load_plugins() -> None:
    """Load the built-ins and every allowed plugin of the ``posecore`` entry-point group."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    allowed = _allowed()
    builtin_seen = False
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = ep.dist.name if ep.dist is not None else ""
        is_builtin = dist == "posecore" and ep.value in BUILTIN_MODULES.values()
        builtin_seen |= is_builtin
        if not is_builtin and allowed is not None and ep.name not in allowed:
            continue
        if pm.has_plugin(ep.name):
            continue
        try:
            module = ep.load()
        except Exception as exc:  # a broken third-party plugin must not take posecore down
            raise PosecoreError(f"plugin {ep.name!r} failed to load: {exc}") from exc
        pm.register(module, name=ep.name)
    if not builtin_seen:
        for name, module_name in BUILTIN_MODULES.items():
            if not pm.has_plugin(name):
                pm.register(importlib.import_module(module_name), name=name)


def register_plugin(plugin: object, name: str | None = None) -> None:
    """Register a plugin object or module at run time (tests, embedding applications)."""
    load_plugins()
    pm.register(plugin, name=name)
    _reset()


def unregister_plugin(name: str) -> None:
    pm.unregister(name=name)
    _reset()


def _reset() -> None:
    global _registry
    _registry = None


def registry() -> Registry:
    """The registries of all loaded plugins (built once, after loading)."""
    global _registry
    if _registry is not None:
        return _registry
    load_plugins()
    reg = Registry()
    for family, hook_name in FAMILIES.items():
        entries: dict[str, Entry] = {}
        hook = getattr(pm.hook, hook_name)
        for impl in hook.get_hookimpls():
            plugin_name = pm.get_name(impl.plugin) or repr(impl.plugin)

            def register(strategy, _plugin=plugin_name, _entries=entries, _family=family):
                name = getattr(strategy, "name", None)
                if not isinstance(name, str) or not name:
                    raise PosecoreError(
                        f"plugin {_plugin!r} registered a {_family} strategy without a name")
                if name in _entries:
                    raise PosecoreError(
                        f"duplicate {_family.replace('_', ' ')[:-1]} {name!r}: provided by both "
                        f"{_entries[name].plugin!r} and {_plugin!r}")
                _entries[name] = Entry(name, strategy, _plugin)

            impl.function(register)
        reg.families[family] = entries
    _registry = reg
    return reg


def get(family: str, name: str):
    """The strategy registered under ``name`` in ``family``."""
    return registry().get(family, name)
