"""A task's own report figure: the run's data as :class:`~conbots_cli.tasks.TaskFigureInput` for
the task's ``conbots_task_figure`` hook (:meth:`conbots_cli.tasks.Task.figure`).

The drawn learner of each condition is the one whose last-unit similarity is that condition's
median (the lower middle for an even count); the paths are those stored by ``conbots evaluate`` in
``RUN/paths/<task>-<coupling>.npz`` after the last game unit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from conbots_cli.board.config import CONDITIONS
from conbots_cli.reporting.run_scores import RunScores
from conbots_cli.reporting.task_analysis import TaskAnalysis
from conbots_cli.tasks import TaskFigureInput

FloatArray = NDArray[np.float64]


def choose_learner(a: TaskAnalysis, condition: str) -> int | None:
    """The learner whose last-unit similarity is the median of its condition (lower middle)."""
    matrix = a.similarity.get(condition)
    if matrix is None or matrix.shape[0] == 0:
        return None
    order = np.argsort(matrix[:, -1], kind="stable")
    return a.learners[condition][int(order[(len(order) - 1) // 2])]


def paths_file(scores: RunScores, a: TaskAnalysis) -> Path:
    """``RUN/paths/<task>-<coupling>.npz``."""
    return scores.root / "paths" / f"{a.task}-{a.coupling}.npz"


def _episode_scores(scores: RunScores, a: TaskAnalysis, condition: str, learner: int, unit: int,
                    n_episodes: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Per episode the learner's similarity and distance at ``unit`` (NaN where absent)."""
    c = scores.columns
    mask = ((c["task"] == a.task) & (c["coupling"] == a.coupling) & (c["modality"] == a.modality)
            & (c["condition"] == condition) & (c["learner"] == learner) & (c["unit"] == unit))
    similarity, distance = [math.nan] * n_episodes, [math.nan] * n_episodes
    for episode, s, d in zip(c["episode"][mask].tolist(), c["similarity"][mask].tolist(), c["distance"][mask].tolist()):
        if 0 <= episode < n_episodes and math.isnan(similarity[episode]):
            similarity[episode], distance[episode] = float(s), float(d)
    return tuple(similarity), tuple(distance)


def _teacher_path(arrays: dict[str, np.ndarray], row: int) -> FloatArray | None:
    """The teacher's path of stored row ``row`` (``teacher_paths``, NaN-padded; written by
    evaluations since the teacher's path is stored), or ``None`` when the file has none."""
    if "teacher_paths" not in arrays:
        return None
    path = arrays["teacher_paths"][row, : arrays["lengths"][row]]
    return path if path.size and np.isfinite(path).all() else None


def figure_input(scores: RunScores, a: TaskAnalysis, selection: Sequence[str] | None = None) -> TaskFigureInput | str:
    """The figure input of one analysis, or a note saying why there is none (no stored paths, a
    condition without learners)."""
    npz_path = paths_file(scores, a)
    if not npz_path.is_file():
        return f"no stored paths ({npz_path.name}): the task's figure is left out"
    who = {c: choose_learner(a, c) for c in CONDITIONS}
    if any(v is None for v in who.values()):
        return "one condition has no learner: the task's figure is left out"
    unit = a.units[-1]
    with np.load(npz_path, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    n = len(arrays["target_lengths"])
    targets = tuple(arrays["targets"][e, : arrays["target_lengths"][e]] for e in range(n))
    paths: dict[str, tuple[FloatArray | None, ...]] = {}
    teacher_paths: dict[str, tuple[FloatArray | None, ...]] = {}
    similarity, distance = {}, {}
    for condition, learner in who.items():
        per_episode: list[FloatArray | None] = []
        teacher: list[FloatArray | None] = []
        for e in range(n):
            rows = np.flatnonzero((arrays["learner"] == learner) & (arrays["condition"] == condition)
                                  & (arrays["unit"] == unit) & (arrays["episode"] == e))
            per_episode.append(arrays["paths"][int(rows[0]), : arrays["lengths"][int(rows[0])]] if rows.size else None)
            teacher.append(_teacher_path(arrays, int(rows[0])) if rows.size else None)
        paths[condition] = tuple(per_episode)
        if any(t is not None for t in teacher):
            teacher_paths[condition] = tuple(teacher)
        similarity[condition], distance[condition] = _episode_scores(scores, a, condition, int(learner), unit, n)
    # the learning curve with the untrained unit 0 when the run has it (and every condition has learners there)
    with_zero = bool(a.curve_similarity) and all(m.shape[0] for m in a.curve_similarity.values())
    units, curve = (tuple(a.curve_units), a.curve_similarity) if with_zero else (tuple(a.units), a.similarity)
    return TaskFigureInput(
        task=a.task, modality=a.modality, coupling=a.coupling, units=units, curve=curve, unit=unit,
        learners={c: f"learner {who[c]}" for c in CONDITIONS}, episode_names=tuple(f"episode {e}" for e in range(n)),
        targets=targets, paths=paths, similarity=similarity, distance=distance, selection=tuple(selection or ()),
        teacher_paths=teacher_paths,
    )


__all__ = ["choose_learner", "figure_input", "paths_file"]
