"""The study's units of work, run by any executor (:mod:`conbots_cli.runtime.executors`).

Three kinds, all picklable, each writing into the study folder (on a cluster the folder must be on
a file system every node sees, docs/study.md):

* :class:`TeacherWork` — train one ``[teachers.NAME]`` teacher (``train-teacher``'s loop,
  :func:`conbots_cli.teachers.training.train_teacher`, resumable);
* a population of one cell — the batched engine's
  :class:`~conbots_cli.learners.population.engine.PopulationJob` (or, for an algorithm without a
  batched implementation, the sb3 engine's :class:`~conbots_cli.learners.chains.ChainJob`):
  exactly the work of ``conbots train-learner`` on the cell's run folder;
* :class:`EvaluateWork` — ``conbots evaluate`` of one cell's run folder.

:func:`run_work` is the one function the executor runs; it dispatches on the kind.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from conbots_cli.learners.chains import ChainJob, train_chain
from conbots_cli.learners.population.engine import PopulationJob, train_population
from conbots_cli.learners.seeds import torch_threads
from conbots_cli.runtime.executors import Report, ShouldStop


@dataclass(frozen=True)
class TeacherWork:
    """Train the study's teacher ``name`` into ``out`` from ``expert``."""

    name: str
    expert: str
    config: dict[str, Any]
    out: str


@dataclass(frozen=True)
class EvaluateWork:
    """Evaluate the cell's run folder ``run_dir`` (every snapshot, the study's tasks and views)."""

    cell: str
    run_dir: str
    tasks: tuple[str, ...]
    views: tuple[str, ...]
    episodes: int | dict[str, int] | None
    seed: int
    task_options: dict[str, dict[str, Any]]
    units: tuple[int, ...] | None = None
    """Game units scored (``None``: every snapshot)."""


def train_study_teacher(work: TeacherWork) -> str:
    """Train (or resume) the teacher of ``work``; returns the teacher folder (``OUT/teacher``)."""
    from pathlib import Path

    from conbots_cli.data.expert import load_expert_dataset
    from conbots_cli.runtime.io import sha256_file
    from conbots_cli.teachers.training import train_teacher
    from conbots_cli.teachers.training_config import TeacherTrainingConfig

    config = TeacherTrainingConfig.model_validate(work.config)
    dataset = load_expert_dataset(work.expert)
    with torch_threads(1):
        train_teacher(config, dataset, work.out, data_checksum=sha256_file(work.expert), data_source=dataset.source,
                      resume=True)
    return str(Path(work.out) / "teacher")


def evaluate_cell(work: EvaluateWork) -> dict[str, Any]:
    """``conbots evaluate`` of one cell (one process); returns what it evaluated."""
    from conbots_cli.evaluation.run_evaluation import evaluate_run

    if isinstance(work.episodes, dict):  # per task: one evaluation each
        batches = [([task], work.episodes.get(task)) for task in work.tasks]
    else:
        batches = [(list(work.tasks), work.episodes)]
    evaluated = skipped = 0
    for tasks, episodes in batches:
        summary = evaluate_run(work.run_dir, tasks, views=list(work.views), episodes=episodes, seed=work.seed, workers=1,
                               task_options=work.task_options or None, units=work.units)
        evaluated, skipped = evaluated + summary.evaluated, skipped + summary.skipped
    return {"cell": work.cell, "evaluated": evaluated, "skipped": skipped}


def run_work(work: Any, report: Report, should_stop: ShouldStop) -> Any:
    """Run one unit of study work (module docstring) with this worker's progress channel."""
    if isinstance(work, TeacherWork):
        return train_study_teacher(work)
    if isinstance(work, PopulationJob):
        return train_population(work, report, should_stop)
    if isinstance(work, ChainJob):
        return train_chain(work, report, should_stop)
    if isinstance(work, EvaluateWork):
        return evaluate_cell(work)
    raise TypeError(f"not a unit of study work: {type(work).__name__}")


__all__ = ["EvaluateWork", "TeacherWork", "evaluate_cell", "run_work", "train_study_teacher"]
