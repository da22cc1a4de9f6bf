"""Temporary alias, kept only while the other stages move their imports: the plugin manager is
:mod:`conbots_cli.runtime.plugins`, the task contract :mod:`conbots_cli.tasks.hookspecs`, the
task registry :mod:`conbots_cli.tasks.registry`, and plugins import from :mod:`conbots_cli.tasks`.
This module is deleted once nothing imports it."""

from conbots_cli.runtime.plugins import ENTRY_POINT_GROUP, PROJECT_NAME, PluginError, hookimpl, hookspec
from conbots_cli.tasks.hookspecs import Purpose, Score, TaskFigureInput, TaskHookSpecs, TaskInfo
from conbots_cli.tasks.registry import (
    Task,
    TaskRegistry,
    get_registry,
    get_task,
    make_plugin_manager,
    validate_episodes,
    validate_info,
    validate_score,
)
