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
from pathlib import Path

import pluggy

from . import hookspecs
from .contract import Checked, check_strategy, pretty
from .errors import PosecoreError
from .strategies import PROTOCOLS, Strategy

hookimpl = pluggy.HookimplMarker("posecore")

ENTRY_POINT_GROUP = "posecore"

#: family name -> hook name (``posecore_register_<family>``); the order is the pipeline's order.
FAMILIES = {family: hookspecs.hook_name(family) for family in PROTOCOLS}


def builtin_modules() -> dict[str, str]:
    """entry-point name -> module of posecore's built-in plugins: every ``posecore/<family>/
    builtin.py`` (pyproject's entry points list the same; ``tests/test_plugins.py`` checks).
    Used when posecore runs from a source tree that was never installed."""
    root = Path(__file__).resolve().parent
    return {d.name: f"posecore.{d.name}.builtin" for d in sorted(root.iterdir())
            if (d / "builtin.py").is_file()}


@dataclass(frozen=True)
class Entry:
    """One registered strategy: its name, the object, and the plugin that provided it."""

    name: str
    strategy: Strategy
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
            known = ", ".join(sorted(entries)) or "none"
            raise PosecoreError(f"unknown {pretty(family)} {name!r} (known: {known})")
        return entries[name]

    def get(self, family: str, name: str) -> Strategy:
        """The strategy as posecore calls it: its results checked (:class:`~posecore.contract.Checked`)."""
        entry = self.entry(family, name)
        return Checked(entry.strategy, family, entry.plugin)  # type: ignore[return-value]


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
    """Load the built-ins and every allowed plugin of the ``posecore`` entry-point group.

    A plugin that fails to import, implements a hook posecore does not have, or takes
    another argument than ``register`` is a :class:`~posecore.errors.PosecoreError` naming it.
    """
    global _loaded
    if _loaded:
        return
    _loaded = True
    allowed = _allowed()
    builtins = builtin_modules()
    builtin_seen = False
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = ep.dist.name if ep.dist is not None else ""
        is_builtin = dist == "posecore" and ep.value in builtins.values()
        builtin_seen |= is_builtin
        if not is_builtin and allowed is not None and ep.name not in allowed:
            continue
        if pm.has_plugin(ep.name):
            continue
        try:
            module = ep.load()
        except Exception as exc:  # a broken third-party plugin must not take posecore down
            raise PosecoreError(f"plugin {ep.name!r} failed to load: {type(exc).__name__}: {exc}") from None
        _register(module, ep.name)
    if not builtin_seen:
        for name, module_name in builtins.items():
            if not pm.has_plugin(name):
                _register(importlib.import_module(module_name), name)


def _register(plugin: object, name: str | None) -> None:
    """``pm.register`` and ``pm.check_pending``, their errors as one line naming the plugin."""
    try:
        pm.register(plugin, name=name)
    except ValueError as exc:  # pluggy: a plugin of that name (or that object) is registered
        raise PosecoreError(f"plugin {name!r}: {exc}") from None
    except pluggy.PluginValidationError as exc:
        raise PosecoreError(f"plugin {name or exc.plugin!r}: {_hook_problem(plugin)}") from None
    try:
        pm.check_pending()
    except pluggy.PluginValidationError as exc:
        pm.unregister(plugin)
        raise PosecoreError(f"plugin {pm_name(exc.plugin, name)!r}: {_hook_problem(exc.plugin)}") from None


def pm_name(plugin: object, fallback: str | None) -> str:
    return pm.get_name(plugin) or fallback or repr(plugin)


def _hook_problem(plugin: object) -> str:
    """What is wrong with the plugin's hooks (a name posecore has no hook for, or the arguments)."""
    hooks = sorted(FAMILIES.values())
    for attr in dir(plugin):
        fn = getattr(plugin, attr, None)
        if not callable(fn) or not hasattr(fn, "posecore_impl"):
            continue
        if attr not in hooks:
            return f"unknown hook {attr!r} (posecore's hooks: {', '.join(hooks)})"
        args = [a for a in fn.__code__.co_varnames[:fn.__code__.co_argcount] if a != "self"]
        if args != ["register"]:
            return f"hook {attr!r} takes ({', '.join(args)}); posecore's hooks take (register)"
    return "its hooks do not match posecore's hook specifications"


def register_plugin(plugin: object, name: str | None = None) -> None:
    """Register a plugin object or module at run time (tests, embedding applications)."""
    load_plugins()
    _register(plugin, name)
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
        for impl in getattr(pm.hook, hook_name).get_hookimpls():
            plugin_name = pm.get_name(impl.plugin) or repr(impl.plugin)

            def register(strategy, _plugin=plugin_name, _entries=entries, _family=family):
                name = check_strategy(strategy, _family, _plugin)
                if name in _entries:
                    raise PosecoreError(
                        f"duplicate {pretty(_family)} {name!r}: provided by both "
                        f"{_entries[name].plugin!r} and {_plugin!r}")
                _entries[name] = Entry(name, strategy, _plugin)

            try:
                impl.function(register)
            except PosecoreError:
                raise
            except Exception as exc:  # the plugin's own code failed while registering
                raise PosecoreError(f"plugin {plugin_name!r} failed in {hook_name}: "
                                    f"{type(exc).__name__}: {exc}") from None
        reg.families[family] = entries
    _registry = reg
    return reg


def get(family: str, name: str) -> Strategy:
    """The strategy registered under ``name`` in ``family`` (its results checked)."""
    return registry().get(family, name)
