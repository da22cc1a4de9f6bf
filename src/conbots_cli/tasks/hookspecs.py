"""The task plugin contract: the hook specifications below *are* the API documentation.

A *task* is something a learner is asked to draw on the board: the follow-the-cursor cursor (FC),
script letters (WESL), or any shape a third party ships. Tasks come from plugins: plain Python
distributions that declare an entry point in the group ``conbots`` pointing at a module (or
object) with ``@hookimpl``-decorated functions. ``examples/plugin-shapes/`` is a complete
third-party plugin to copy. Plugins import everything from :mod:`conbots_cli.tasks`.

Minimal plugin::

    # pyproject.toml
    [project.entry-points.conbots]
    circle = "conbots_circle"

    # conbots_circle.py
    import numpy as np
    from conbots_cli.tasks import TaskInfo, hookimpl, score_absolute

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
        return score_absolute(path, target)

The core never knows a task beyond these hooks: it validates everything a plugin returns (shapes,
finite values, inside the board, scores in [0, 1]) and reports a broken plugin by name
(:mod:`conbots_cli.tasks.registry`).

Episode convention: an episode is a ``(T, 2)`` float array of board coordinates; row t is the
target shown to the pair when it takes step t + 1 (row 0 is the target at reset). The pair starts at
the board's centre; an episode lasts T steps; the learner's path (its positions after each step) is
scored against the episode.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import NDArray

from conbots_cli.runtime.plugins import hookspec

if TYPE_CHECKING:  # matplotlib is heavy and only needed by a task that draws a figure
    from matplotlib.figure import Figure

Purpose = Literal["train", "evaluate"]
FloatArray = NDArray[np.float64]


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


@dataclass(frozen=True)
class TaskFigureInput:
    """What a task gets to draw its own report figure from one evaluated run (one task, coupling
    and modality), built by the report from ``RUN/scores.*`` and ``RUN/paths/<task>-<coupling>.npz``.

    Conditions are ``"connected"`` and ``"alone"`` (:data:`conbots_cli.board.config.CONDITIONS`);
    episodes are indexed ``e = 0 … n_episodes − 1`` in the order of the task's evaluation set
    (``purpose="evaluate"``, the run's evaluation seed). All coordinates are board units.

    Attributes:
        task: The task's name.
        modality: The teacher modality of the run (``"LH"``, ``"HL"``, …).
        coupling: How the learners were evaluated (``"teacher"`` attached or ``"alone"``).
        units: The game units of the learning curve's columns, ``(n_units,)``.
        curve: Per condition the per-learner similarity ``(n_learners, n_units)`` over ``units``.
        unit: The game unit after which the ``paths`` below were drawn (the last of ``units``).
        learners: Per condition the drawn learner, in words (``"learner 3"``): the one whose
            last-unit similarity is its condition's median.
        episode_names: One name per episode; generic (``"episode 7"``) — a task that names its
            episodes (WESL's letters) uses its own names.
        targets: Per episode the target ``(T_e, 2)``.
        paths: Per condition, per episode the chosen learner's path ``(T_e, 2)``, or ``None`` when
            it was not stored.
        similarity: Per condition, per episode the chosen learner's similarity (NaN if unknown).
        distance: Per condition, per episode the chosen learner's Fréchet distance (NaN if unknown).
        teacher_paths: Per condition, per episode the teacher's path ``(T_e, 2)`` when the run
            stored it (else ``None`` per episode, or an empty mapping).
        selection: Episode names the user asked to show (``conbots report --letters``), in order;
            empty: the task chooses.
    """

    task: str
    modality: str
    coupling: str
    units: tuple[int, ...]
    curve: Mapping[str, FloatArray]
    unit: int
    learners: Mapping[str, str]
    episode_names: tuple[str, ...]
    targets: tuple[FloatArray, ...]
    paths: Mapping[str, tuple[FloatArray | None, ...]]
    similarity: Mapping[str, tuple[float, ...]]
    distance: Mapping[str, tuple[float, ...]]
    teacher_paths: Mapping[str, tuple[FloatArray | None, ...]] = field(default_factory=dict)
    selection: tuple[str, ...] = ()

    @property
    def n_episodes(self) -> int:
        """The number of episodes (``len(targets)``)."""
        return len(self.targets)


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
    ) -> Sequence[FloatArray] | None:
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
    def conbots_task_episode_names(
        self, task: str, purpose: Purpose, count: int, seed: int, options: Mapping[str, Any]
    ) -> Sequence[str] | None:
        """Optional: one short name per episode of :meth:`conbots_task_episodes` with the same
        arguments (WESL: its letters), shown by ``conbots tasks show``; ``None`` when ``task`` is
        not this plugin's or its episodes have no names (they are then numbered)."""

    @hookspec(firstresult=True)
    def conbots_task_score(self, task: str, path: FloatArray, target: FloatArray) -> Score | None:
        """Score a learner's ``path`` ``(T, 2)`` against the episode ``target`` ``(T, 2)``.

        Returns a :class:`Score` whose ``similarity`` is in [0, 1] (1 for a perfect path), or
        ``None`` when ``task`` is not this plugin's. Building blocks: :mod:`conbots_cli.tasks.scoring`.
        """

    @hookspec(firstresult=True)
    def conbots_task_figure(self, task: str, figure_input: TaskFigureInput) -> Figure | None:
        """The task's own report figure of one evaluated run, or ``None``.

        Optional: a task without it gets only the report's generic figures. Return ``None`` when
        ``task`` is not this plugin's or there is nothing to draw (for example no stored paths).
        The report saves the figure as ``figures/<task>.png`` and closes it.

        Args:
            task: The task's name.
            figure_input: The run's learning curve, the chosen learners' paths, the targets and
                the scores (:class:`TaskFigureInput`, board units).

        Returns:
            A ``matplotlib.figure.Figure`` (import matplotlib inside the hook: the core loads
            plugins at start-up, and matplotlib is slow to import), or ``None``.
        """


__all__ = ["Purpose", "Score", "TaskFigureInput", "TaskHookSpecs", "TaskInfo"]
