"""runtime.plugins.declarations: the one loop of the registries over a declaration hook."""

from __future__ import annotations

import pluggy
import pytest

from conbots_cli.runtime.plugins import PROJECT_NAME, PluginError, declarations, hookimpl, hookspec


class Specs:
    @hookspec
    def conbots_things(self):
        """Declare things."""


class First:
    @hookimpl
    def conbots_things(self):
        return ["a", "b"]


class Second:
    @hookimpl
    def conbots_things(self):
        return ("c",)


class Silent:
    def conbots_things(self):  # not marked: not an implementation
        return ["never"]


class Broken:
    @hookimpl
    def conbots_things(self):
        raise RuntimeError("boom")


def manager(*plugins: tuple[str, object]) -> pluggy.PluginManager:
    pm = pluggy.PluginManager(PROJECT_NAME)
    pm.add_hookspecs(Specs)
    for name, plugin in plugins:
        pm.register(plugin, name=name)
    return pm


def test_entries_by_plugin_in_registration_order():
    pm = manager(("second", Second()), ("silent", Silent()), ("first", First()))
    assert declarations(pm, "conbots_things") == [("second", ["c"]), ("first", ["a", "b"])]
    assert declarations(manager(), "conbots_things") == []


def test_a_failing_hook_names_its_plugin():
    with pytest.raises(PluginError, match=r"plugin 'broken': conbots_things failed: boom"):
        declarations(manager(("ok", First()), ("broken", Broken())), "conbots_things")
