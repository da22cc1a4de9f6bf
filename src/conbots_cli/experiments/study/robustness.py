"""The robustness grid as a study: ``conbots robustness`` runs the paper's noise level × noise type
sweep through the study engine, and its Tables 4–5 and heat map come from the study's cells.

:func:`robustness_study` turns a :class:`~conbots_cli.experiments.robustness.RobustnessConfig` into
a :class:`~conbots_cli.experiments.study.config.StudyConfig`: one linked axis ``setting`` whose
values are the grid's (noise type, level) pairs with their *setting seed*
(:func:`~conbots_cli.experiments.robustness.setting_seed`), a base run with the grid's learner,
board and units (no unit 0: the tables never use it), ``seeds`` = the grid's learners, and the
evaluation of the grid (its tasks and episodes, its views, its ``eval_seed``, and only the
snapshots of its ``report_units``: the tables use no other, so a cell's report says it was scored
at those units and ``conbots evaluate CELL`` adds the others). The shipped preset
``presets/robustness.toml`` is the paper's grid. A study cell is the learner run of which every
grid cell of that setting is one chain: chain ``(i, condition)`` of the study cell is grid cell
``(type, level, condition, i)`` (the seeds derive from the run seed, the learner and the condition
only).

:func:`run_robustness` runs (or resumes) the study into ``OUT`` on any executor, then writes the
study's findings (``OUT/report/``) and, with :func:`write_robustness`, the grid's
``robustness.{json,csv,md,png}`` and tidy ``scores.{parquet,csv}`` into ``OUT/robustness/`` from
the study's cells (:func:`study_results`; the table code is
:mod:`conbots_cli.experiments.robustness.tables`, :mod:`conbots_cli.analysis.robustness_tables`).
The bytes are those of the previous release's own sweep on the same grid (checked on a small
grid, docs/robustness.md). A folder written by that release (``manifest.json`` of format
``conbots-robustness``) is refused by :func:`refuse_foreign` with one line; ``conbots report
--robustness OLD`` still reads its tables.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from conbots_cli.errors import ConbotsError
from conbots_cli.evaluation.views import view_named
from conbots_cli.experiments.robustness.config import Cell as GridCell
from conbots_cli.experiments.robustness.config import (
    LEGACY_FORMAT, LEGACY_MANIFEST, OUTPUT_STEM, TABLES_DIR, RobustnessConfig, setting_seed,
)
from conbots_cli.experiments.study.cells import Cell, study_cells, teacher_spec
from conbots_cli.experiments.study.config import StudyConfig
from conbots_cli.experiments.study.runner import StudyLayout, StudySummary
from conbots_cli.runtime.executors import Executor


def robustness_fields(config: RobustnessConfig) -> dict[str, Any]:
    """The study fields (``seeds``, ``run``, ``axes``, ``evaluate``) of the robustness grid ``config``."""
    config = config.resolved()
    settings = [{"noise": noise_type, "noise_level": level, "seed": setting_seed(config.seed, noise_type, level)}
                for noise_type in config.noise_types for level in config.levels]
    env: dict[str, Any] = {
        "task": config.train_task, "coupling": config.coupling.model_dump(mode="json"), "step_scale": config.step_scale,
        "offset": config.offset, "objective": config.objective,
    }
    if config.task_options.get(config.train_task):
        env["task_options"] = {config.train_task: config.task_options[config.train_task]}
    run = {"env": env, "teacher": config.teacher, "units": config.units, "steps_per_unit": config.steps_per_unit,
           "conditions": list(config.conditions), "save_untrained": False, "paired_seeds": config.paired_seeds,
           "algo": config.algo, config.algo: config.params.model_dump(mode="json"),
           "engine": config.engine}  # auto: the algorithm's default, or an existing cell's engine (train-learner's rule)
    return {"seeds": config.learners, "run": run, "axes": {"setting": settings},
            "evaluate": {"tasks": list(config.tasks), "views": list(config.scored_views), "episodes": dict(config.episodes),
                         "seed": config.eval_seed, "units": list(config.report_units),
                         "task_options": {task: dict(options) for task, options in config.task_options.items()}}}


def robustness_study(config: RobustnessConfig, name: str = "robustness") -> StudyConfig:
    """The study of the robustness grid ``config`` (module docstring)."""
    # the engine as given (auto: the algorithm's default, or an existing run's; to_data says the resolved one)
    return StudyConfig.model_validate({"name": name, "robustness": {**config.to_data(), "engine": config.engine}})


def grid_of(study: StudyConfig) -> RobustnessConfig:
    """The robustness grid of a study made from one (:attr:`StudyConfig.robustness`)."""
    if study.robustness is None:
        raise ValueError("not a robustness study")
    return RobustnessConfig.model_validate(study.robustness)


def setting_of(cell: Cell) -> tuple[str, float]:
    """The (noise type, level) of a study cell of :func:`robustness_study`."""
    value = dict(cell.values)["setting"]
    return str(value["noise"]), float(value["noise_level"])


def _cell_scores(run_dir: Path) -> tuple[dict[str, Any], dict[tuple[str, str, str, int, int], tuple[list[float], list[float]]], dict[tuple[str, int, int], int]]:
    """A study cell's manifest, its per-episode scores by (task, evaluation key, condition, learner,
    unit) in episode order, and its steps by (condition, learner, unit)."""
    from conbots_cli.reporting.run_scores import load_run

    scores = load_run(run_dir)
    c = scores.columns
    order = np.lexsort((c["episode"], c["unit"], c["learner"], c["condition"], c["coupling"], c["task"]))
    found: dict[tuple[str, str, str, int, int], tuple[list[float], list[float]]] = {}
    steps: dict[tuple[str, int, int], int] = {}
    for i in order:
        key = (str(c["task"][i]), str(c["coupling"][i]), str(c["condition"][i]), int(c["learner"][i]), int(c["unit"][i]))
        entry = found.setdefault(key, ([], []))
        entry[0].append(float(c["similarity"][i]))
        entry[1].append(float(c["distance"][i]))
        steps[(key[2], key[3], key[4])] = int(c["steps"][i])
    return scores.manifest, found, steps


def study_results(study_dir: str | Path, config: RobustnessConfig) -> dict[GridCell, dict[str, Any]]:
    """Per grid cell, its data for the tables (:mod:`conbots_cli.experiments.robustness.tables`):
    ``scores`` (``{task: {unit: {"similarity": [per episode], "distance": [...]}}}`` in the primary
    view), ``view_scores`` (the same per other view), ``seeds.init`` and ``steps_at``, read from the
    study's cells (their ``scores.parquet`` and manifests)."""
    config = config.resolved()
    layout = StudyLayout(Path(study_dir))
    study = robustness_study(config)
    main_view, others = config.scored_views[-1], config.scored_views[:-1]
    results: dict[GridCell, dict[str, Any]] = {}
    for cell in study_cells(study):
        noise_type, level = setting_of(cell)
        manifest, found, steps = _cell_scores(layout.cell_dir(cell))
        for learner in range(config.learners):
            for condition in config.conditions:

                def view_data(view: str) -> dict[str, Any]:
                    key = view_named(view).key
                    return {task: {str(unit): dict(zip(("similarity", "distance"), found[(task, key, condition, learner, unit)]))
                                   for unit in config.report_units} for task in config.tasks}

                seeds = manifest["seeds"][f"learner-{learner:02d}"][condition]
                results[GridCell(noise_type, level, condition, learner)] = {
                    "seeds": {"init": seeds["init"]},
                    "steps_at": {str(unit): steps[(condition, learner, unit)] for unit in config.report_units},
                    "scores": view_data(main_view),
                    "view_scores": {view: view_data(view) for view in others},
                }
    return results


def write_robustness(study_dir: str | Path, study: StudyConfig, base: Path) -> list[Path]:
    """For a robustness study: its Tables 4–5, heat map and tidy scores into ``STUDY/robustness/``
    (``conbots report RUN --robustness STUDY`` takes them), from the study's cells."""
    from conbots_cli.experiments.robustness.identity import tables_header
    from conbots_cli.experiments.study.cells import teacher_spec
    from conbots_cli.learners.training import teacher_identity

    grid = grid_of(study).resolved()
    teacher = teacher_identity(teacher_spec(grid.teacher, study, base, Path(study_dir)))
    grid = grid.model_copy(update={"teacher": teacher["spec"]})
    _, paths = write_study_tables(Path(study_dir) / TABLES_DIR, grid, tables_header(grid, teacher), study_results(study_dir, grid))
    return paths


def write_study_tables(out: str | Path, config: RobustnessConfig, header: Mapping[str, Any],
                       results: Mapping[GridCell, Mapping[str, Any]]) -> tuple[dict[str, Any], list[Path]]:
    """``robustness.{json,csv,md,png}`` and ``scores.{parquet,csv}`` of ``results`` into ``out``;
    ``header``: the ``digest`` and ``teacher`` of ``robustness.json``
    (:func:`~conbots_cli.experiments.robustness.identity.tables_header`). Returns the tables and the paths."""
    from conbots_cli.experiments.robustness.render import write_scores, write_tables
    from conbots_cli.experiments.robustness.tables import build_rows, tables_data

    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    rows = build_rows(config, results)
    by_view = {view: build_rows(config, results, view) for view in config.scored_views}
    tables = tables_data(config, header, rows, by_view)
    return tables, write_tables(folder, tables, rows) + write_scores(folder, config, results)


# --------------------------------------------------------------------------------------------
# conbots robustness


def refuse_foreign(out: Path, force: bool) -> None:
    """Refuse an ``--out`` that cannot hold this grid's study, with one line: a robustness folder
    of the previous release (how to rerun it), a folder of another kind (a learner run, a teacher
    …), or a non-empty folder that is not a study (unless ``force``)."""
    from conbots_cli.experiments.study.runner import MANIFEST, is_study
    from conbots_cli.runtime.file_kinds import LABELS, identify

    if not out.exists() or is_study(out):
        return
    if not out.is_dir():
        raise ConbotsError(f"--out {out}: exists and is not a folder")
    legacy = out / LEGACY_MANIFEST
    if legacy.is_file():
        try:
            kind = json.loads(legacy.read_text(encoding="utf-8")).get("format")
        except (OSError, ValueError, AttributeError):
            kind = None
        if kind == LEGACY_FORMAT:
            raise ConbotsError(
                f"{out}: a robustness folder of an earlier release (its own sweep, one file per learner in cells/), which "
                f"this release cannot resume; conbots report --robustness {out} still reads its tables; to rerun the grid, "
                "give the same flags with a new --out DIR"
            )
        found = identify(out)
        label = LABELS.get(found or "", "another kind of folder")
        raise ConbotsError(f"{legacy}: not a robustness study ({MANIFEST}) but {label}; choose another --out")
    if any(not entry.name.startswith(".") for entry in out.iterdir()) and not force:  # .lock: this command's own
        raise ConbotsError(f"--out {out}: the folder is not empty and holds no study ({MANIFEST}); "
                           "choose a new folder, or --force to write into it")


@dataclass
class RobustnessSummary:
    """What :func:`run_robustness` did."""

    study: StudySummary
    cells_total: int
    """Grid cells (noise type × level × condition × learner)."""
    cells_skipped: int
    """Grid cells of settings that were already finished."""
    tables: dict[str, Any]
    """``robustness.json``'s content."""
    outputs: list[Path] = field(default_factory=list)

    @property
    def out(self) -> Path:
        return self.study.out

    @property
    def tables_dir(self) -> Path:
        return self.study.out / TABLES_DIR

    @property
    def summary(self) -> dict[str, Any]:
        """The primary view's (``eval_coupling``'s) Tables 4–5 summary."""
        return dict(self.tables["summary"])

    @property
    def views(self) -> dict[str, Any]:
        """Per scored view (primary first): its title and per-task summary."""
        return {view: {"title": data["title"], "summary": data["summary"]} for view, data in self.tables["views"].items()}


OnPlan = Callable[[int, int, int], None]
"""``on_plan(settings, settings_done, game_units_pending)`` before any work runs."""
OnUnits = Callable[[int, int], None]
"""``on_units(trained, total)``: game units (chain × unit) trained so far by this invocation, of ``total``."""


def run_robustness(
    out: str | Path,
    config: RobustnessConfig,
    executor: Executor,
    *,
    base: Path | None = None,
    force: bool = False,
    findings: bool = True,
    on_plan: OnPlan | None = None,
    on_cell: Callable[[Cell], None] | None = None,
    on_units: OnUnits | None = None,
) -> RobustnessSummary:
    """Run (or resume) the grid ``config`` as a study into ``out`` on ``executor``, then write the
    study's findings (unless not ``findings``) and the grid's tables (module docstring).

    Validates the tasks and the teacher first. ``base``: the folder a relative teacher path starts
    from (default: the working directory). ``on_cell(cell)`` after each setting's run is trained
    and evaluated (an exception from it stops the grid like a kill would: finished work is kept);
    ``on_units`` while chains train (the progress inside a population).
    """
    from conbots_cli.experiments.study.findings import write_findings
    from conbots_cli.experiments.study.runner import run_study
    from conbots_cli.learners.training import teacher_identity
    from conbots_cli.tasks import get_task

    out = Path(out)
    base = Path.cwd() if base is None else base
    refuse_foreign(out, force)
    for name in dict.fromkeys([config.train_task, *config.tasks]):
        get_task(name)
    if not get_task(config.train_task).info.trainable:
        raise ConbotsError(f"train_task {config.train_task!r}: the task's plugin says learners cannot be trained on it")
    study = robustness_study(config.resolved())
    teacher_identity(teacher_spec(config.teacher, study, base, out))  # a missing or broken teacher fails before any work
    units = {"done": 0, "total": 0}

    def plan(settings: int, done: int, pending: int) -> None:
        units["total"] = pending
        if on_plan is not None:
            on_plan(settings, done, pending)

    def event(item: Any) -> None:
        if getattr(item, "kind", "") == "unit_done" and on_units is not None:
            units["done"] += 1
            on_units(units["done"], units["total"])

    summary = run_study(out, study, base, executor, source="conbots robustness", force=force, on_event=event,
                        on_plan=plan, on_cell=on_cell)
    outputs = write_findings(out) if findings else []
    outputs += write_robustness(out, study, base)
    tables = json.loads((out / TABLES_DIR / f"{OUTPUT_STEM}.json").read_text(encoding="utf-8"))
    grid = grid_of(study)
    per_setting = grid.learners * len(grid.conditions)
    return RobustnessSummary(summary, len(grid.cells()), summary.cells_skipped * per_setting, tables, outputs)


__all__ = ["RobustnessSummary", "grid_of", "refuse_foreign", "robustness_fields", "robustness_study", "run_robustness",
           "setting_of", "study_results", "write_robustness", "write_study_tables"]
