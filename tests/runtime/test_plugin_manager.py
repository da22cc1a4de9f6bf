"""The shared plugin manager (conbots_cli.runtime.plugins): one per process, entry points loaded,
hook specs added by each registry once, broken plugins reported as one-line ConbotsErrors."""

from __future__ import annotations

import pluggy
import pytest

from conbots_cli.errors import ConbotsError
from conbots_cli.runtime import plugins
from conbots_cli.runtime.plugins import (
    PROJECT_NAME,
    PluginError,
    add_hookspecs,
    hookimpl,
    hookspec,
    new_plugin_manager,
    plugin_manager,
)


class GreetingSpecs:
    @hookspec(firstresult=True)
    def conbots_test_greeting(self, name: str) -> str | None:
        """A greeting for ``name``."""


class Greeter:
    @hookimpl
    def conbots_test_greeting(self, name):
        return f"hello {name}"


def test_one_manager_per_process_with_the_entry_points_until_refreshed(monkeypatch):
    monkeypatch.setattr(plugins, "_shared_manager", None)
    first = plugin_manager()
    assert plugin_manager() is first
    assert first.project_name == PROJECT_NAME
    assert {"fc", "wesl"} <= {name for name, _ in first.list_name_plugin()}
    assert plugin_manager(refresh=True) is not first


def test_specs_added_after_the_implementation_validate_it_and_adding_twice_does_nothing():
    manager = new_plugin_manager([Greeter()])
    add_hookspecs(manager, GreetingSpecs)
    add_hookspecs(manager, GreetingSpecs)
    assert manager.hook.conbots_test_greeting(name="ada") == "hello ada"


def test_an_implementation_that_does_not_match_the_spec_is_a_plugin_error_naming_it():
    class Rude:
        @hookimpl
        def conbots_test_greeting(self, nickname):
            return "hey"

    manager = new_plugin_manager()
    manager.register(Rude(), name="rude-plugin")
    with pytest.raises(PluginError, match=r"^plugin 'rude-plugin': .*conbots_test_greeting") as caught:
        add_hookspecs(manager, GreetingSpecs)
    assert isinstance(caught.value, ConbotsError)


def test_a_plugin_that_fails_to_load_is_a_plugin_error(monkeypatch):
    def broken(self, group, name=None):
        raise ImportError("No module named 'conbots_nothing'")

    monkeypatch.setattr(pluggy.PluginManager, "load_setuptools_entrypoints", broken)
    with pytest.raises(PluginError, match=r"entry-point group 'conbots' failed to load: No module named 'conbots_nothing'"):
        new_plugin_manager()
