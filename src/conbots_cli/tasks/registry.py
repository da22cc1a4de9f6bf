"""The task registry: every installed task, reached only through the plugin hooks
(:mod:`conbots_cli.tasks.hookspecs`), with everything a plugin returns validated.

A :class:`Task` is a validated view of one declared task; its methods (:meth:`Task.episodes`,
:meth:`Task.score`, :meth:`Task.figure`) call the hooks and check the results against the contract,
so a broken plugin is reported as a one-line :class:`PluginError` naming it. The registry is built
from the process's shared plugin manager (:func:`conbots_cli.runtime.plugins.plugin_manager`), to
which it adds the task hook specs.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import pluggy
from numpy.typing import NDArray

from conbots_cli.board.physics import BOARD_SIZE
from conbots_cli.runtime.plugins import PluginError, add_hookspecs, declarations, new_plugin_manager, plugin_manager, plugin_problems
from conbots_cli.tasks.hookspecs import Purpose, Score, TaskFigureInput, TaskHookSpecs, TaskInfo

if TYPE_CHECKING:  # matplotlib is heavy: imported only when a task returns a figure
    from matplotlib.figure import Figure


@dataclass(frozen=True)
class Task:
    """A validated view of one installed task; all calls go through the plugin hooks."""

    info: TaskInfo
    plugin: str
    _manager: pluggy.PluginManager = field(repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.info.name

    def episodes(
        self,
        purpose: Purpose,
        count: int | None = None,
        seed: int = 0,
        options: Mapping[str, Any] | None = None,
    ) -> list[NDArray[np.float64]]:
        """``count`` validated episodes (default: the evaluation size), each ``(T, 2)`` float64."""
        count = self.info.evaluation_size if count is None else int(count)
        if count < 1:
            raise PluginError(f"task {self.name!r}: episode count {count}: expected at least 1")
        try:
            result = self._manager.hook.conbots_task_episodes(
                task=self.name, purpose=purpose, count=count, seed=int(seed), options=dict(options or {})
            )
        except PluginError:
            raise
        except Exception as exc:  # a third party's bug is reported by name, not as our traceback
            raise PluginError(f"plugin {self.plugin!r} (task {self.name!r}): conbots_task_episodes failed: {exc}") from exc
        return validate_episodes(result, self.name, self.plugin, count)

    def episode_names(
        self, purpose: Purpose, count: int, seed: int = 0, options: Mapping[str, Any] | None = None
    ) -> list[str]:
        """The episodes' names from the optional ``conbots_task_episode_names`` hook, or
        ``"#1"``, ``"#2"``, … when the task names none (or its answer does not fit ``count``)."""
        try:
            names = self._manager.hook.conbots_task_episode_names(
                task=self.name, purpose=purpose, count=int(count), seed=int(seed), options=dict(options or {})
            )
        except Exception:  # names only label a figure: a plugin's failure here falls back to numbers
            names = None
        if names is None or len(names) != count:
            return [f"#{index + 1}" for index in range(count)]
        return [str(name) for name in names]

    def score(self, path: NDArray[np.float64], target: NDArray[np.float64]) -> Score:
        """The task's validated score of ``path`` ``(T, 2)`` against ``target`` ``(T, 2)``."""
        try:
            result = self._manager.hook.conbots_task_score(
                task=self.name, path=np.asarray(path, dtype=np.float64), target=np.asarray(target, dtype=np.float64)
            )
        except PluginError:
            raise
        except Exception as exc:
            raise PluginError(f"plugin {self.plugin!r} (task {self.name!r}): conbots_task_score failed: {exc}") from exc
        return validate_score(result, self.name, self.plugin)

    def figure(self, figure_input: TaskFigureInput) -> Figure | None:
        """The task's own report figure of a run (``conbots_task_figure``), or ``None`` when the
        task contributes none; anything but a matplotlib figure is a :class:`PluginError`."""
        try:
            result = self._manager.hook.conbots_task_figure(task=self.name, figure_input=figure_input)
        except PluginError:
            raise
        except Exception as exc:
            raise PluginError(f"plugin {self.plugin!r} (task {self.name!r}): conbots_task_figure failed: {exc}") from exc
        if result is None:
            return None
        from matplotlib.figure import Figure  # heavy: only once a task has returned something

        if not isinstance(result, Figure):
            raise PluginError(
                f"plugin {self.plugin!r} (task {self.name!r}): conbots_task_figure must return a matplotlib "
                f"Figure or None, got {type(result).__name__}"
            )
        return result


def validate_episodes(
    result: Any, task: str, plugin: str, count: int
) -> list[NDArray[np.float64]]:
    """Check a plugin's episodes against the contract; raise :class:`PluginError` naming it."""
    where = f"plugin {plugin!r} (task {task!r})"
    if result is None:
        raise PluginError(f"{where}: conbots_task_episodes returned nothing for this task")
    try:
        episodes = list(result)
    except TypeError:
        raise PluginError(f"{where}: episodes must be a list of (T, 2) arrays, got {type(result).__name__}") from None
    if len(episodes) != count:
        raise PluginError(f"{where}: asked for {count} episodes, got {len(episodes)}")
    checked = []
    for index, episode in enumerate(episodes):
        try:
            array = np.asarray(episode, dtype=np.float64)
        except (TypeError, ValueError):
            raise PluginError(f"{where}: episode {index} is not numeric") from None
        if array.ndim != 2 or array.shape[1] != 2 or array.shape[0] < 2:
            raise PluginError(f"{where}: episode {index} has shape {array.shape}, expected (T, 2) with T >= 2")
        if not np.isfinite(array).all():
            raise PluginError(f"{where}: episode {index} holds NaN or infinite values")
        if array.min() < 0.0 or array.max() > BOARD_SIZE:
            raise PluginError(
                f"{where}: episode {index} leaves the board ([{array.min():.2f}, {array.max():.2f}], expected within [0, {BOARD_SIZE:g}])"
            )
        checked.append(array)
    return checked


def validate_score(result: Any, task: str, plugin: str) -> Score:
    """Check a plugin's score; raise :class:`PluginError` naming the plugin."""
    where = f"plugin {plugin!r} (task {task!r})"
    if not isinstance(result, Score):
        raise PluginError(f"{where}: conbots_task_score must return a Score, got {type(result).__name__}")
    similarity, distance = _number(result.similarity, "similarity", where), _number(result.distance, "distance", where)
    if not (math.isfinite(similarity) and 0.0 <= similarity <= 1.0):
        raise PluginError(f"{where}: similarity {similarity!r} outside [0, 1]")
    if not (math.isfinite(distance) and distance >= 0.0):
        raise PluginError(f"{where}: distance {distance!r}: expected a finite value >= 0")
    if not isinstance(result.details, Mapping):
        raise PluginError(f"{where}: Score details must be a mapping of names to numbers, got {type(result.details).__name__}")
    details = {str(key): _number(value, f"details[{key!r}]", where) for key, value in result.details.items()}
    return Score(similarity, distance, details)


def _number(value: Any, name: str, where: str) -> float:
    """``value`` as a float if it is a real number (not a bool, not a string); else PluginError."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise PluginError(f"{where}: {name} {value!r:.40}: expected a number, got {type(value).__name__}")
    return float(value)


def _whole(value: Any, name: str, where: str) -> int:
    """``value`` if it is a whole number (an int, not a bool); else PluginError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise PluginError(f"{where}: {name} {value!r:.40}: expected a whole number, got {type(value).__name__}")
    return int(value)


def validate_info(info: Any, plugin: str) -> TaskInfo:
    """Check one declared :class:`TaskInfo`; raise :class:`PluginError` naming the plugin."""
    if not isinstance(info, TaskInfo):
        raise PluginError(f"plugin {plugin!r}: conbots_tasks must return TaskInfo objects, got {type(info).__name__}")
    if not info.name or info.name != info.name.lower() or not info.name.replace("-", "").replace("_", "").isalnum():
        raise PluginError(f"plugin {plugin!r}: task name {info.name!r}: expected a lowercase identifier")
    where = f"plugin {plugin!r}: task {info.name!r}"
    if _whole(info.evaluation_size, "evaluation_size", where) < 1:
        raise PluginError(f"plugin {plugin!r}: task {info.name!r}: evaluation_size {info.evaluation_size}: expected >= 1")
    if not 0.0 <= _number(info.h3_threshold, "h3_threshold", where) <= 1.0:
        raise PluginError(f"plugin {plugin!r}: task {info.name!r}: h3_threshold {info.h3_threshold}: expected within [0, 1]")
    if _whole(info.h4_convergence_unit, "h4_convergence_unit", where) < 0:
        raise PluginError(f"plugin {plugin!r}: task {info.name!r}: h4_convergence_unit {info.h4_convergence_unit}: expected >= 0")
    return info


class TaskRegistry:
    """All tasks declared by the plugins of ``manager`` (the task hook specs are added to it).

    ``strict`` (the default, for tests and toy registries): a broken declaration is a
    :class:`PluginError`. Otherwise (the process's registry, :func:`get_registry`) the broken
    plugin's tasks are skipped and its one-line problem kept in :attr:`problems`, so one broken
    third-party plugin does not block ``fc`` and ``wesl``.
    """

    def __init__(self, manager: pluggy.PluginManager, strict: bool = True) -> None:
        add_hookspecs(manager, TaskHookSpecs)
        self._manager = manager
        self._tasks: dict[str, Task] = {}
        self.problems: list[str] = []
        sink = None if strict else self.problems
        for name, declared in declarations(manager, "conbots_tasks", sink):
            try:
                infos = [validate_info(info, name) for info in declared]
                for info in infos:
                    if info.name in self._tasks:
                        other = self._tasks[info.name].plugin
                        raise PluginError(f"task {info.name!r} is declared by both plugin {other!r} and plugin {name!r}")
            except PluginError as exc:
                if strict:
                    raise
                self.problems.append(str(exc))
                continue
            self._tasks.update({info.name: Task(info, name, manager) for info in infos})

    @property
    def names(self) -> list[str]:
        """Installed task names, sorted."""
        return sorted(self._tasks)

    def __iter__(self) -> Iterator[Task]:
        return iter(self._tasks[name] for name in self.names)

    def __contains__(self, name: str) -> bool:
        return name in self._tasks

    def get(self, name: str) -> Task:
        """The task called ``name``; :class:`PluginError` listing the installed ones otherwise."""
        try:
            return self._tasks[name.lower()]
        except KeyError:
            installed = ", ".join(self.names) or "none"
            skipped = f" ({len(self.problems)} broken plugin(s) skipped: {self.problems[0]})" if self.problems else ""
            raise PluginError(f"unknown task {name!r}: installed tasks are {installed}{skipped}") from None


def make_plugin_manager(extra_plugins: Sequence[object] = ()) -> pluggy.PluginManager:
    """A fresh manager (not the process's) with the task hook specs, every ``conbots`` entry point
    and ``extra_plugins``: for tests and tools that want toy plugins in a registry of their own."""
    manager = new_plugin_manager(extra_plugins)
    add_hookspecs(manager, TaskHookSpecs)
    return manager


_default_registry: TaskRegistry | None = None


def get_registry(refresh: bool = False) -> TaskRegistry:
    """The registry of installed tasks, built once per process from the shared plugin manager;
    ``refresh`` rebuilds both (to see a plugin installed since)."""
    global _default_registry
    if _default_registry is None or refresh:
        registry = TaskRegistry(plugin_manager(refresh=refresh), strict=False)
        registry.problems[:0] = plugin_problems()
        for problem in registry.problems:  # reported once per process, the other tasks keep working
            print(f"warning: {problem}; its tasks are skipped", file=sys.stderr)
        _default_registry = registry
    return _default_registry


def get_task(name: str) -> Task:
    """Shortcut for ``get_registry().get(name)``."""
    return get_registry().get(name)


__all__ = [
    "PluginError",
    "Task",
    "TaskRegistry",
    "get_registry",
    "get_task",
    "make_plugin_manager",
    "validate_episodes",
    "validate_info",
    "validate_score",
]
