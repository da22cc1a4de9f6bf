"""The one pluggy plugin manager of the process, shared by every registry (tasks, learner and teacher
algorithms, hypotheses).

Plugins are plain Python distributions that declare an entry point in the group ``conbots``
(:data:`ENTRY_POINT_GROUP`, unchanged since the first release, so installed plugins keep working)
pointing at a module or object with functions decorated by :data:`hookimpl`. One plugin may
implement hooks of several registries (a task and its figure, a learner algorithm, …).

How a registry uses it::

    from conbots_cli.runtime.plugins import add_hookspecs, plugin_manager

    manager = plugin_manager()                # the process's manager, entry points loaded
    add_hookspecs(manager, MyHookSpecs)       # once per manager; repeated calls do nothing
    manager.hook.conbots_my_hook(...)

The registry adds its own hook specifications when it first needs them: pluggy keeps the
implementations of a hook it does not know yet and validates them against the spec when the spec
is added (``PluginManager.add_hookspecs``), so the order of loading and adding does not matter. A
plugin whose implementation does not match the spec (wrong argument names) is reported here as a
:class:`PluginError` naming it. Do not keep the manager in a module global: ``plugin_manager(
refresh=True)`` replaces it (after a ``pip install`` of a plugin in the same process); call
:func:`plugin_manager` when you need it.

Tests and callers that want toy plugins without touching the process's manager use
:func:`new_plugin_manager`.
"""

from __future__ import annotations

import importlib.metadata
from collections.abc import Sequence
from typing import Any

import pluggy

from conbots_cli.errors import ConbotsError

PROJECT_NAME = "conbots"
"""pluggy's project name: markers and manager must agree on it."""
ENTRY_POINT_GROUP = "conbots"
"""The entry-point group plugins declare (``[project.entry-points.conbots]``)."""

hookspec = pluggy.HookspecMarker(PROJECT_NAME)
"""Marks a hook specification (in a registry's ``hookspecs`` module)."""
hookimpl = pluggy.HookimplMarker(PROJECT_NAME)
"""Marks a plugin's implementation of a hook."""


class PluginError(ConbotsError):
    """A plugin is missing, failed to load, or returned something outside its contract."""


def new_plugin_manager(extra_plugins: Sequence[object] = ()) -> pluggy.PluginManager:
    """A fresh manager holding every ``conbots`` entry point and then ``extra_plugins``.

    It holds no hook specifications: each registry adds its own (:func:`add_hookspecs`). A plugin
    that fails to import is reported as :class:`PluginError` (one line, no traceback).
    """
    manager = pluggy.PluginManager(PROJECT_NAME)
    try:
        manager.load_setuptools_entrypoints(ENTRY_POINT_GROUP)
    except Exception as exc:  # a third party's import error must not become our traceback
        raise PluginError(f"a plugin in the entry-point group {ENTRY_POINT_GROUP!r} failed to load: {exc}") from exc
    for plugin in extra_plugins:
        manager.register(plugin)
    return manager


def load_entry_points(manager: pluggy.PluginManager, problems: list[str]) -> None:
    """Register every ``conbots`` entry point that imports; one that fails is skipped and its
    one-line problem appended to ``problems`` (so one broken third-party plugin does not take the
    built-in tasks down with it)."""
    for distribution in importlib.metadata.distributions():
        for entry in distribution.entry_points:
            if entry.group != ENTRY_POINT_GROUP or manager.get_plugin(entry.name) is not None or manager.is_blocked(entry.name):
                continue
            try:
                manager.register(entry.load(), name=entry.name)
            except Exception as exc:  # a third party's import error must not become our traceback
                first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                problems.append(f"plugin {entry.name!r} failed to load ({type(exc).__name__}: {first})")


_shared_manager: pluggy.PluginManager | None = None
_shared_problems: list[str] = []


def plugin_manager(refresh: bool = False) -> pluggy.PluginManager:
    """The process's plugin manager (built on first use, rebuilt when ``refresh``). Entry points
    that fail to import are skipped (:func:`load_entry_points`) and listed by :func:`plugin_problems`."""
    global _shared_manager
    if _shared_manager is None or refresh:
        _shared_problems.clear()
        manager = pluggy.PluginManager(PROJECT_NAME)
        load_entry_points(manager, _shared_problems)
        _shared_manager = manager
    return _shared_manager


def plugin_problems() -> list[str]:
    """The one-line problems of the plugins the shared manager skipped (failed imports)."""
    return list(_shared_problems)


def add_hookspecs(manager: pluggy.PluginManager, specs: object) -> None:
    """Add the hook specifications of ``specs`` (a class or module) to ``manager`` unless it has
    them already; implementations registered earlier are validated now, and a mismatch is
    reported as :class:`PluginError` naming the plugin."""
    names = [name for name in dir(specs) if manager.parse_hookspec_opts(specs, name) is not None]
    callers = [getattr(manager.hook, name, None) for name in names]
    if names and all(caller is not None and caller.spec is not None and caller.spec.namespace is specs
                     for caller in callers):
        return
    try:
        manager.add_hookspecs(specs)
    except pluggy.PluginValidationError as exc:
        plugin = manager.get_name(exc.plugin) or repr(exc.plugin)
        raise PluginError(f"plugin {plugin!r}: {exc}") from exc


def declarations(
    manager: pluggy.PluginManager, hook_name: str, problems: list[str] | None = None
) -> list[tuple[str, list[Any]]]:
    """``(plugin name, declared entries)`` of every plugin implementing the declaration hook
    ``hook_name`` (e.g. ``conbots_tasks``), in registration order: the one loop of the task,
    hypothesis and learner-algorithm registries. The hook's specification must have been added
    (:func:`add_hookspecs`). A hook returning ``None`` declares nothing; one that raises is a
    :class:`PluginError` naming the plugin — or, given ``problems``, that plugin is skipped and
    the message appended there."""
    declared = []
    for impl in getattr(manager.hook, hook_name).get_hookimpls():
        try:
            entries = list(impl.function() or ())  # None: declares nothing
        except Exception as exc:  # a third party's bug must not become our traceback
            error = PluginError(f"plugin {impl.plugin_name!r}: {hook_name} failed: {exc}")
            if problems is None:
                raise error from exc
            problems.append(str(error))
            continue
        declared.append((impl.plugin_name, entries))
    return declared


__all__ = [
    "ENTRY_POINT_GROUP",
    "PROJECT_NAME",
    "PluginError",
    "add_hookspecs",
    "declarations",
    "hookimpl",
    "hookspec",
    "load_entry_points",
    "new_plugin_manager",
    "plugin_manager",
    "plugin_problems",
]
