"""The board's environments on a task: the task lookup the board itself never does.

:class:`~conbots_cli.board.envs.LearnerEnv` and :class:`~conbots_cli.board.envs.TeacherEnv` take
an *episode source* (a callable ``episode seed → (T, 2) target rows``, board units) instead of a
task name, so the board imports nothing above it. This module, one stage up, turns a task name and
its options into such a source (:func:`task_episodes`) and builds the environments from task
keywords (:func:`learner_env`, :func:`teacher_env`). The gymnasium ids ``conbots/Learner-v0`` and
``conbots/Teacher-v0`` are registered on these two factories, so
``gymnasium.make("conbots/Learner-v0", task="fc", offset="random", modality="HH")`` works as before.

Every number is the board's: the source draws ``task.episodes("train", 1, episode_seed, options)[0]``
with ``options`` the task's options when given, else ``{"offset": offset}``, exactly what the
environments drew when they looked the task up themselves.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from conbots_cli.board.envs import LearnerEnv, TeacherEnv
from conbots_cli.tasks.registry import Task, get_task

DEFAULT_TASK = "fc"


def episode_options(offset: str | float, task_options: Mapping[str, Any] | None) -> dict[str, Any]:
    """The options of a task's episodes hook: ``task_options`` when given, else the FC offset alone."""
    return dict(task_options) if task_options is not None else {"offset": offset}


@dataclass(frozen=True)
class TaskEpisodes:
    """An episode source: ``source(episode_seed)`` is one training episode of ``task``, ``(T, 2)``
    float64 board units (``task.episodes("train", 1, episode_seed, options)[0]``)."""

    task: Task
    options: Mapping[str, Any] = field(default_factory=dict)

    def __call__(self, episode_seed: int) -> NDArray[np.float64]:
        episode = self.task.episodes("train", 1, int(episode_seed), dict(self.options))[0]
        return np.asarray(episode, dtype=np.float64)


def task_episodes(
    task: Task | str = DEFAULT_TASK,
    offset: str | float = "constant",
    task_options: Mapping[str, Any] | None = None,
) -> TaskEpisodes:
    """The episode source of ``task`` (a name is looked up now: an unknown task is a
    :class:`~conbots_cli.runtime.plugins.PluginError` naming it) with ``task_options``, else the
    FC ``offset`` alone."""
    resolved = get_task(task) if isinstance(task, str) else task
    return TaskEpisodes(resolved, episode_options(offset, task_options))


def learner_env(
    *,
    task: Task | str = DEFAULT_TASK,
    offset: str | float = "constant",
    task_options: Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> LearnerEnv:
    """A :class:`~conbots_cli.board.envs.LearnerEnv` playing ``task``'s training episodes
    (``task``, ``offset``, ``task_options`` as in :func:`task_episodes`; every other keyword is the
    environment's)."""
    return LearnerEnv(episode_source=task_episodes(task, offset, task_options), **kwargs)


def teacher_env(
    *,
    task: Task | str = DEFAULT_TASK,
    offset: str | float = "constant",
    task_options: Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> TeacherEnv:
    """A :class:`~conbots_cli.board.envs.TeacherEnv` playing ``task``'s training episodes (as
    :func:`learner_env`)."""
    return TeacherEnv(episode_source=task_episodes(task, offset, task_options), **kwargs)


__all__ = ["DEFAULT_TASK", "TaskEpisodes", "episode_options", "learner_env", "task_episodes", "teacher_env"]
