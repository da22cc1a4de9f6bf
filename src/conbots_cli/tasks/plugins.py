"""The task plugin contract and the plugin manager.

A *task* is something a learner is asked to draw on the board: the follow-the-cursor cursor (FC),
script letters (WESL), or any shape a third party ships. Tasks come from plugins: plain Python
distributions that declare an entry point in the group ``conbots`` pointing at a module (or
object) with ``@hookimpl``-decorated functions. The hook specifications below *are* the API
documentation; ``examples/plugin-shapes/`` is a complete third-party plugin to copy.

Minimal plugin::

    # pyproject.toml
    [project.entry-points.conbots]
    circle = "conbots_circle"

    # conbots_circle.py
    import numpy as np
    from conbots_cli.tasks.plugins import hookimpl, TaskInfo
    from conbots_cli.tasks import scoring

    @hookimpl
    def conbots_tasks():
        return [TaskInfo(name="circle", description="...", evaluation_size=8,
                         h3_threshold=0.6, h4_convergence_unit=3)]

    @hookimpl
    def conbots_task_episodes(task, purpose, count, seed, options):
        if task != "circle":
            return None
        ...  # a list of `count` (T, 2) arrays of board coordinates

    @hookimpl
    def conbots_task_score(task, path, target):
        if task != "circle":
            return None
        return scoring.score_absolute(path, target)

The core never knows a task beyond these hooks: it validates everything a plugin returns (shapes,
finite values, inside the board, scores in [0, 1]) and reports a broken plugin by name.

Episode convention: an episode is a ``(T, 2)`` float array of board coordinates; row t is the
target shown to the pair when it takes step t + 1 (row 0 is the target at reset). The pair starts at
the board's centre; an episode lasts T steps; the learner's path (its positions after each step) is
scored against the episode.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import pluggy
from numpy.typing import NDArray

from conbots_cli.errors import ConbotsError
from conbots_cli.board.physics import BOARD_SIZE

PROJECT_NAME = "conbots"
ENTRY_POINT_GROUP = "conbots"

hookspec = pluggy.HookspecMarker(PROJECT_NAME)
hookimpl = pluggy.HookimplMarker(PROJECT_NAME)

Purpose = Literal["train", "evaluate"]


@dataclass(frozen=True)
class TaskInfo:
    """What a task declares about itself.

    Attributes:
        name: Unique, lowercase identifier used on the command line (``--task NAME``).
        description: One line for ``conbots tasks``.
        evaluation_size: Default number of evaluation episodes (FC 50, WESL 26).
        h3_threshold: Score, on this task's own similarity scale, above which a skill counts as
            acquired (hypothesis H3).
        h4_convergence_unit: Game unit after which learning counts as converged (hypothesis H4).
        trainable: Whether learners can be trained on this task's ``train`` episodes.
    """

    name: str
    description: str
    evaluation_size: int
    h3_threshold: float
    h4_convergence_unit: int
    trainable: bool = True


@dataclass(frozen=True)
class Score:
    """A task's score of one path: ``similarity`` in [0, 1] (1 = perfect) and the raw discrete
    Fréchet ``distance`` (board units) that it was mapped from."""

    similarity: float
    distance: float
    details: Mapping[str, float] = field(default_factory=dict)


class TaskHookSpecs:
    """Hook specifications of a task plugin."""

    @hookspec
    def conbots_tasks(self) -> Sequence[TaskInfo]:
        """Declare the tasks this plugin provides.

        Returns a sequence of :class:`TaskInfo`. Names must be unique across all installed plugins.
        """

    @hookspec(firstresult=True)
    def conbots_task_episodes(
        self, task: str, purpose: Purpose, count: int, seed: int, options: Mapping[str, Any]
    ) -> Sequence[NDArray[np.float64]] | None:
        """Target episodes of ``task``, or ``None`` when ``task`` is not this plugin's.

        Args:
            task: The task's name.
            purpose: ``"evaluate"``: the task's fixed evaluation set, the same for the same
                ``count`` and ``seed`` (``count`` is the evaluation size asked for).
                ``"train"``: ``count`` fresh training episodes drawn from ``seed``.
            count: How many episodes to return (≥ 1).
            seed: Seed for any randomness; identical arguments must give identical episodes.
            options: Task options from the run config (for example FC's ``offset``:
                ``"constant"``, ``"random"`` or a number). Ignore keys you do not know.

        Returns:
            ``count`` float arrays of shape ``(T, 2)`` in board coordinates inside [0, 60], T ≥ 2.
            Row t is the target shown at step t + 1.
        """

    @hookspec(firstresult=True)
    def conbots_task_score(
        self, task: str, path: NDArray[np.float64], target: NDArray[np.float64]
    ) -> Score | None:
        """Score a learner's ``path`` ``(T, 2)`` against the episode ``target`` ``(T, 2)``.

        Returns a :class:`Score` whose ``similarity`` is in [0, 1] (1 for a perfect path), or
        ``None`` when ``task`` is not this plugin's. Building blocks: :mod:`conbots_cli.tasks.scoring`.
        """


class PluginError(ConbotsError):
    """A task plugin is missing or returned something outside the contract."""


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
    similarity, distance = float(result.similarity), float(result.distance)
    if not (math.isfinite(similarity) and 0.0 <= similarity <= 1.0):
        raise PluginError(f"{where}: similarity {similarity!r} outside [0, 1]")
    if not (math.isfinite(distance) and distance >= 0.0):
        raise PluginError(f"{where}: distance {distance!r}: expected a finite value >= 0")
    return Score(similarity, distance, dict(result.details))


def validate_info(info: Any, plugin: str) -> TaskInfo:
    """Check one declared :class:`TaskInfo`; raise :class:`PluginError` naming the plugin."""
    if not isinstance(info, TaskInfo):
        raise PluginError(f"plugin {plugin!r}: conbots_tasks must return TaskInfo objects, got {type(info).__name__}")
    if not info.name or info.name != info.name.lower() or not info.name.replace("-", "").replace("_", "").isalnum():
        raise PluginError(f"plugin {plugin!r}: task name {info.name!r}: expected a lowercase identifier")
    if int(info.evaluation_size) < 1:
        raise PluginError(f"plugin {plugin!r}: task {info.name!r}: evaluation_size {info.evaluation_size}: expected >= 1")
    if not 0.0 <= float(info.h3_threshold) <= 1.0:
        raise PluginError(f"plugin {plugin!r}: task {info.name!r}: h3_threshold {info.h3_threshold}: expected within [0, 1]")
    if int(info.h4_convergence_unit) < 0:
        raise PluginError(f"plugin {plugin!r}: task {info.name!r}: h4_convergence_unit {info.h4_convergence_unit}: expected >= 0")
    return info


class TaskRegistry:
    """All installed tasks, found through the ``conbots`` entry-point group."""

    def __init__(self, manager: pluggy.PluginManager) -> None:
        self._manager = manager
        self._tasks: dict[str, Task] = {}
        for plugin in manager.get_plugins():
            name = manager.get_name(plugin) or repr(plugin)
            impl = getattr(plugin, "conbots_tasks", None)
            if impl is None:
                continue
            try:
                declared = list(impl())
            except Exception as exc:  # a third party's bug must not become our traceback
                raise PluginError(f"plugin {name!r}: conbots_tasks failed: {exc}") from exc
            for info in declared:
                info = validate_info(info, name)
                if info.name in self._tasks:
                    other = self._tasks[info.name].plugin
                    raise PluginError(f"task {info.name!r} is declared by both plugin {other!r} and plugin {name!r}")
                self._tasks[info.name] = Task(info, name, manager)

    @property
    def names(self) -> list[str]:
        """Installed task names, sorted."""
        return sorted(self._tasks)

    def __iter__(self):
        return iter(self._tasks[name] for name in self.names)

    def __contains__(self, name: str) -> bool:
        return name in self._tasks

    def get(self, name: str) -> Task:
        """The task called ``name``; :class:`PluginError` listing the installed ones otherwise."""
        try:
            return self._tasks[name.lower()]
        except KeyError:
            installed = ", ".join(self.names) or "none"
            raise PluginError(f"unknown task {name!r}: installed tasks are {installed}") from None


def make_plugin_manager(extra_plugins: Sequence[object] = ()) -> pluggy.PluginManager:
    """A plugin manager with the hook specs, every ``conbots`` entry point, and ``extra_plugins``."""
    manager = pluggy.PluginManager(PROJECT_NAME)
    manager.add_hookspecs(TaskHookSpecs)
    try:
        manager.load_setuptools_entrypoints(ENTRY_POINT_GROUP)
    except Exception as exc:
        raise PluginError(f"a plugin in the entry-point group {ENTRY_POINT_GROUP!r} failed to load: {exc}") from exc
    for plugin in extra_plugins:
        manager.register(plugin)
    return manager


_default_registry: TaskRegistry | None = None


def get_registry(refresh: bool = False) -> TaskRegistry:
    """The registry of installed tasks (built once per process unless ``refresh``)."""
    global _default_registry
    if _default_registry is None or refresh:
        _default_registry = TaskRegistry(make_plugin_manager())
    return _default_registry


def get_task(name: str) -> Task:
    """Shortcut for ``get_registry().get(name)``."""
    return get_registry().get(name)
