"""Tasks: the public API task plugins import (``from conbots_cli.tasks import hookimpl, TaskInfo,
Score, score_absolute``).

* the plugin contract, whose hook specifications are its documentation:
  :mod:`conbots_cli.tasks.hookspecs` (:class:`TaskInfo`, :class:`Score`, :class:`TaskFigureInput`);
* the registry of installed tasks with validation of everything a plugin returns:
  :mod:`conbots_cli.tasks.registry` (:func:`get_task`, :func:`get_registry`, :class:`Task`);
* the scoring rules plugins build on: :mod:`conbots_cli.tasks.scoring`.
"""

from conbots_cli.runtime.plugins import ENTRY_POINT_GROUP, PluginError, hookimpl, hookspec
from conbots_cli.tasks.hookspecs import Purpose, Score, TaskFigureInput, TaskHookSpecs, TaskInfo
from conbots_cli.tasks.registry import Task, TaskRegistry, get_registry, get_task, make_plugin_manager
from conbots_cli.tasks import scoring
from conbots_cli.tasks.scoring import (
    frechet_distance,
    procrustes_align,
    score_absolute,
    score_shape,
    similarity_from_distance,
    target_radius,
)

__all__ = [
    "ENTRY_POINT_GROUP",
    "PluginError",
    "Purpose",
    "Score",
    "Task",
    "TaskFigureInput",
    "TaskHookSpecs",
    "TaskInfo",
    "TaskRegistry",
    "frechet_distance",
    "get_registry",
    "get_task",
    "hookimpl",
    "hookspec",
    "make_plugin_manager",
    "procrustes_align",
    "score_absolute",
    "score_shape",
    "scoring",
    "similarity_from_distance",
    "target_radius",
]
