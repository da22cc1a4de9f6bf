"""Running a study: teachers, then every cell's populations, then its evaluation, on one executor.

:func:`run_study` plans every cell (its run folder's manifest written, its unfinished chains
listed, exactly as ``train-learner`` does: :func:`conbots_cli.learners.training.prepare_run`), then
feeds one executor run (:meth:`~conbots_cli.runtime.executors.Executor.run`) with work that grows as
results arrive: the teachers to train and the populations of the cells whose teacher is ready
first; a cell waiting for a teacher is planned when *its* teacher has finished; a cell's evaluation
is queued when its last population has finished. No barrier between unrelated cells.

Work is scheduled at the level of populations (the batched engine), not single learners: each
cell's unfinished chains are split into :func:`population_shares` populations (one population per
cell when there are more cells than workers). Where a chain runs and next to whom never changes
its numbers (:mod:`conbots_cli.learners.population.engine`), so the cells' results are the same
whatever the executor and the number of workers.

Resume: a cell is done when its marker ``OUT/progress/<label>.json`` holds the cell's config
digest and the evaluation's spec; otherwise its snapshots and evaluation parts resume as
``train-learner`` and ``evaluate`` do (a rerun after ``kill -9`` redoes only the game units and
evaluations that had not been written).
"""

from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from conbots_cli.errors import ConbotsError
from conbots_cli.experiments.study.cells import Cell, cell_config, cell_teacher, study_cells
from conbots_cli.experiments.study.config import FORMAT_VERSION, STUDY_FORMAT, StudyConfig
from conbots_cli.experiments.study.work import EvaluateWork, TeacherWork, run_work
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.training import PreparedRun, prepare_run
from conbots_cli.runtime.executors import Executor
from conbots_cli.runtime.io import read_json_file, write_json_atomic
from conbots_cli.runtime.run_folder import now_iso
from conbots_cli.runtime.versions import package_versions
from conbots_cli.tasks import get_task

MANIFEST = "study.json"
CELLS_DIR = "cells"
TEACHERS_DIR = "teachers"
PROGRESS_DIR = "progress"


@dataclass(frozen=True)
class StudyLayout:
    """The paths of a study folder."""

    root: Path

    @property
    def manifest(self) -> Path:
        return self.root / MANIFEST

    def cell_dir(self, cell: Cell) -> Path:
        return self.root / CELLS_DIR / cell.label

    def teacher_dir(self, name: str) -> Path:
        return self.root / TEACHERS_DIR / name

    def marker(self, cell: Cell) -> Path:
        return self.root / PROGRESS_DIR / f"{cell.label}.json"


def is_study(folder: str | Path) -> bool:
    """Whether ``folder`` holds a study's manifest."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return False
    try:
        return json.loads(path.read_text(encoding="utf-8")).get("format") == STUDY_FORMAT
    except (OSError, ValueError, AttributeError):
        return False


def evaluation_digest(study: StudyConfig) -> str:
    """SHA-256 of the evaluation spec (a marker from another spec is not a finished cell)."""
    return hashlib.sha256(json.dumps(study.evaluate.model_dump(mode="json"), sort_keys=True).encode()).hexdigest()


def population_shares(chains: int, cells: int, workers: int, largest: int) -> int:
    """How many populations a cell's ``chains`` are split into: enough for every worker to have
    work when there are fewer cells than workers, chains of at most ``largest`` each."""
    if chains <= 0:
        return 0
    wanted = max(1, -(-int(workers) // max(1, int(cells))))
    return max(1, min(chains, max(wanted, -(-chains // largest))))


@dataclass
class CellPlan:
    """A cell on its way: its config, its prepared run (once its teacher exists) and what is left."""

    cell: Cell
    config: LearnerRunConfig
    teacher: str | None
    """The ``[teachers.NAME]`` it waits for (``None``: its teacher needs no training)."""
    prepared: PreparedRun | None = None
    populations_left: int = 0
    done: bool = False


@dataclass
class StudySummary:
    """What :func:`run_study` did."""

    out: Path
    cells: int
    cells_skipped: int
    learner_steps: int
    """Learner-steps trained by this invocation (chains × units × steps per unit)."""
    wall_seconds: float = 0.0
    train_seconds: float = 0.0
    outputs: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


OnPlan = Callable[[int, int, int], None]
"""``on_plan(cells, cells_done, game_units_pending)`` once every ready cell is planned."""


def study_manifest(study: StudyConfig, source: str, cells: list[Cell], configs: dict[str, LearnerRunConfig]) -> dict[str, Any]:
    """The manifest of a study folder: the study, its cells and their configs."""
    return {
        "format": STUDY_FORMAT,
        "format_version": FORMAT_VERSION,
        "source": source,
        "study": study.model_dump(mode="json"),
        "cells": [{**cell.to_data(), "folder": f"{CELLS_DIR}/{cell.label}", "config": configs[cell.label].to_data()}
                  for cell in cells],
        "versions": package_versions(),
    }


def plan_study(study: StudyConfig, base: Path, out: Path, source: str = "study") -> tuple[list[Cell], dict[str, LearnerRunConfig]]:
    """Every cell and its validated run config (nothing written): the dry run's and the runner's first step."""
    cells = study_cells(study)
    if len({cell.label for cell in cells}) != len(cells):
        raise ConbotsError(f"{source}: two cells have the same folder name; give the axes' values distinct names")
    configs = {cell.label: cell_config(study, cell, base, out, source) for cell in cells}
    for name in study.evaluate.tasks:
        get_task(name)
    for label, config in configs.items():
        get_task(config.env.task)
        outside = [u for u in study.evaluate.units or () if not config.first_unit <= u <= config.units]
        if outside:
            raise ConbotsError(f"{source}: evaluate.units: unit {', '.join(map(str, outside))} is not trained "
                               f"(cell {label} has snapshots of game units {config.first_unit}..{config.units})")
    for name, spec in study.teachers.items():
        expert = Path(spec.expert).expanduser()
        if not (expert if expert.is_absolute() else base / expert).is_file():
            raise ConbotsError(f"{source}: teachers.{name}.expert: {spec.expert} not found")
    return cells, configs


def _teacher_work(study: StudyConfig, name: str, base: Path, layout: StudyLayout) -> TeacherWork:
    from conbots_cli.teachers.training_config import TeacherTrainingConfig
    from pydantic import ValidationError
    from conbots_cli.runtime.config import describe_validation_error

    spec = study.teachers[name]
    try:
        config = TeacherTrainingConfig.model_validate(spec.config)
    except ValidationError as exc:
        raise ConbotsError(describe_validation_error(exc, f"teachers.{name}.config")) from None
    expert = Path(spec.expert).expanduser()
    expert = expert if expert.is_absolute() else base / expert
    return TeacherWork(name, str(expert.resolve()), config.model_dump(mode="json"), str(layout.teacher_dir(name)))


def run_study(
    out: str | Path,
    study: StudyConfig,
    base: Path,
    executor: Executor,
    *,
    source: str = "study",
    force: bool = False,
    on_event: Callable[[Any], None] | None = None,
    on_plan: OnPlan | None = None,
    on_cell: Callable[[Cell], None] | None = None,
) -> StudySummary:
    """Run (or resume) every cell of ``study`` into ``out`` on ``executor`` (module docstring)."""
    started = time.perf_counter()
    layout = StudyLayout(Path(out))
    cells, configs = plan_study(study, base, layout.root, source)
    layout.root.mkdir(parents=True, exist_ok=True)
    previous = read_json_file(layout.manifest) if layout.manifest.is_file() else None
    if previous is not None and previous.get("format") != STUDY_FORMAT:
        raise ConbotsError(f"{layout.root}: {MANIFEST} is not a conbots study manifest")
    manifest = study_manifest(study, source, cells, configs)
    manifest["executions"] = list((previous or {}).get("executions", []))
    write_json_atomic(layout.manifest, manifest)
    evaluation = evaluation_digest(study)
    workers = int(getattr(executor, "workers", 1) or 1)

    plans: dict[str, CellPlan] = {}
    skipped = 0
    for cell in cells:
        config = configs[cell.label]
        waiting = cell_teacher(study, cell)
        plan = CellPlan(cell, config, waiting if waiting in study.teachers else None)
        marker = read_json_file(layout.marker(cell)) if layout.marker(cell).is_file() and not force else None
        if marker is not None and marker.get("evaluation") == evaluation and marker.get("config") == config.to_data():
            plan.done = True
            skipped += 1
        plans[cell.label] = plan

    work: list[Any] = []
    owners: list[tuple[str, str]] = []
    """Per work index: (kind, cell label or teacher name)."""
    learner_steps = 0
    pending_units = 0
    active = [plan for plan in plans.values() if not plan.done]
    teachers_needed = sorted({plan.teacher for plan in active if plan.teacher is not None})
    ready_teachers: set[str] = set()  # a teacher's work always runs: it resumes, and returns at once when complete

    def submit_cell(plan: CellPlan, ready_cells: int) -> None:
        nonlocal learner_steps, pending_units
        prepared = prepare_run(layout.cell_dir(plan.cell), plan.config, force=force)
        plan.prepared = prepared
        pending_units += prepared.units_pending
        learner_steps += sum(
            len([u for u in range(job.first_unit, job.last_unit + 1) if u > 0]) for job in prepared.jobs
        ) * prepared.config.steps_per_unit
        if prepared.config.engine == "batched":
            shares = prepared.populations(population_shares(len(prepared.jobs), ready_cells, workers, study.population))
        else:
            shares = list(prepared.jobs)
        plan.populations_left = len(shares)
        for share in shares:
            work.append(share)
            owners.append(("train", plan.cell.label))
        if not shares:
            submit_evaluation(plan)

    def submit_evaluation(plan: CellPlan) -> None:
        spec = study.evaluate
        work.append(EvaluateWork(plan.cell.label, str(layout.cell_dir(plan.cell)), tuple(spec.tasks), tuple(spec.views),
                                 spec.episodes, spec.seed, {k: dict(v) for k, v in spec.task_options.items()}, spec.units))
        owners.append(("evaluate", plan.cell.label))

    for name in teachers_needed:
        if name not in ready_teachers:
            work.append(_teacher_work(study, name, base, layout))
            owners.append(("teacher", name))
    ready = [plan for plan in active if plan.teacher is None or plan.teacher in ready_teachers]
    for plan in ready:
        submit_cell(plan, len(active))
    if on_plan is not None:
        on_plan(len(cells), skipped, pending_units)

    execution: dict[str, Any] = {"started": now_iso(), **executor.describe(), "cells_pending": len(active)}
    train_seconds = 0.0
    try:
        with closing(executor.run(run_work, work, on_event)) as finished:
            for index, result in finished:
                kind, owner = owners[index]
                if kind == "teacher":
                    for plan in active:
                        if plan.teacher == owner:
                            submit_cell(plan, len(active))
                elif kind == "train":
                    plan = plans[owner]
                    results = result if isinstance(result, list) else [result]
                    train_seconds += sum(sum(r.seconds) for r in results)
                    plan.populations_left -= 1
                    if plan.populations_left == 0:
                        submit_evaluation(plan)
                else:
                    plan = plans[owner]
                    write_json_atomic(layout.marker(plan.cell), {
                        "cell": plan.cell.to_data(), "config": plan.config.to_data(), "evaluation": evaluation,
                        "finished": now_iso(),
                    })
                    plan.done = True
                    if on_cell is not None:
                        on_cell(plan.cell)
    finally:
        execution.update({"finished": now_iso(), "cells_done": sum(plan.done for plan in plans.values()),
                          "learner_steps": learner_steps})
        manifest["executions"] = [*manifest["executions"], execution]
        write_json_atomic(layout.manifest, manifest)
    return StudySummary(layout.root, len(cells), skipped, learner_steps, time.perf_counter() - started, train_seconds)


__all__ = ["CellPlan", "StudyLayout", "StudySummary", "evaluation_digest", "is_study", "plan_study",
           "population_shares", "run_study", "study_manifest"]
