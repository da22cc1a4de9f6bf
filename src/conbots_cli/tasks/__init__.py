"""Tasks: the package's public API, what task plugins and the other stages import (``from
conbots_cli.tasks import hookimpl, TaskInfo, Score, score_absolute``); everything else is imported
from the module that defines it.

* the plugin contract, whose hook specifications are its documentation:
  :mod:`conbots_cli.tasks.hookspecs` (:class:`TaskInfo`, :class:`Score`, :class:`TaskFigureInput`);
* the registry of installed tasks with validation of everything a plugin returns:
  :mod:`conbots_cli.tasks.registry` (:func:`get_task`, :func:`get_registry`, :class:`Task`);
* the scoring rules plugins build on: :mod:`conbots_cli.tasks.scoring` (``score_absolute``,
  ``score_shape`` here; the rest from the module).
"""

from conbots_cli.runtime.plugins import ENTRY_POINT_GROUP, PluginError, hookimpl
from conbots_cli.tasks.hookspecs import Score, TaskFigureInput, TaskHookSpecs, TaskInfo
from conbots_cli.tasks.registry import Task, TaskRegistry, get_registry, get_task, make_plugin_manager
from conbots_cli.tasks import scoring
from conbots_cli.tasks.scoring import score_absolute, score_shape

__all__ = [
    "ENTRY_POINT_GROUP",
    "PluginError",
    "Score",
    "Task",
    "TaskFigureInput",
    "TaskHookSpecs",
    "TaskInfo",
    "TaskRegistry",
    "get_registry",
    "get_task",
    "hookimpl",
    "make_plugin_manager",
    "score_absolute",
    "score_shape",
    "scoring",
]
