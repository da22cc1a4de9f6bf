"""The study file (``conbots study STUDY.toml``): a base learner run, the axes of the grid, the
teachers to train, the evaluation and the findings' options.

::

    seeds = 5                          # learners (seeds) per condition in every cell
    [run]                              # any train-learner config field (LearnerRunConfig)
    teacher = "oracle"
    units = 5
    conditions = ["connected", "alone"]
    [axes]                             # one list of values per run-config field
    modality = ["HH", "HL", "LH", "LL"]
    [evaluate]
    tasks = ["fc"]
    [findings]
    correction = "holm"

An axis key is a run-config field: a dotted path (``env.noise.level``, ``a2c.learning_rate``) or
one of the short names of :data:`AXIS_ALIASES` (``modality``, ``noise``, ``noise_level``,
``objective``, ``task_options.fc.offset`` …). A value that is a table sets several fields at once
(a *linked* axis: ``setting = [{noise = "normal", noise_level = 4, seed = 7}]``). The cells are the
product of the axes in file order; every cell's config is validated as a
:class:`~conbots_cli.learners.config.LearnerRunConfig` before anything runs (one-line errors naming
the axis and value). A teacher value naming a ``[teachers.NAME]`` table is trained once per study
(``train-teacher``'s config, plus ``expert``: the expert dataset) and shared by its cells.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationError, field_validator, model_validator

from conbots_cli.errors import ConbotsError
from conbots_cli.evaluation.config import GameUnits
from conbots_cli.evaluation.views import VIEWS
from conbots_cli.runtime.config import Seed, StrictModel, describe_validation_error
from conbots_cli.runtime.io import read_config_file

STUDY_FORMAT = "conbots-study"
FORMAT_VERSION = 1

AXIS_ALIASES: dict[str, str] = {
    "modality": "env.coupling.modality",
    "stiffness": "env.coupling.stiffness",
    "noise": "env.noise.kind",
    "noise_level": "env.noise.level",
    "objective": "env.objective",
    "step_scale": "env.step_scale",
    "offset": "env.offset",
    "task": "env.task",
}
"""Short axis names → the run-config field they set; ``task_options.T.K`` is ``env.task_options.T.K``."""

CORRECTIONS: dict[str, str] = {"holm": "Holm (family-wise error)", "bh": "Benjamini–Hochberg (false discovery rate)"}
"""Multiplicity corrections across the grid, by name."""


def field_path(key: str) -> str:
    """The run-config dotted path of an axis key (:data:`AXIS_ALIASES`, ``task_options.*``)."""
    if key in AXIS_ALIASES:
        return AXIS_ALIASES[key]
    if key.startswith("task_options."):
        return "env." + key
    return key


class TeacherSpec(StrictModel):
    """A teacher trained once per study: ``train-teacher`` on ``expert`` with ``config``."""

    expert: str = Field(..., description="expert dataset (.npz of record-import), relative to the study file")
    config: dict[str, Any] = Field(default_factory=dict, description="train-teacher config fields (TeacherTrainingConfig)")


class EvaluateSpec(StrictModel):
    """How every cell is evaluated (``conbots evaluate`` on the cell's run folder)."""

    tasks: tuple[str, ...] = ("fc",)
    views: tuple[str, ...] = tuple(view.name for view in VIEWS)
    episodes: int | dict[str, int] | None = Field(
        None, description="evaluation episodes: one number for every task, or per task (default: each task's own set)"
    )

    @field_validator("episodes")
    @classmethod
    def _positive(cls, value: int | dict[str, int] | None) -> int | dict[str, int] | None:
        counts = value.values() if isinstance(value, dict) else [] if value is None else [value]
        if any(count < 1 for count in counts):
            raise ValueError(f"episodes {value}: expected counts >= 1")
        return value
    seed: Seed = 0
    task_options: dict[str, dict[str, Any]] = Field(default_factory=dict)
    units: GameUnits = Field(
        None, description="game units whose snapshots are scored (default: every snapshot; the findings then cover these only)"
    )

    @field_validator("views")
    @classmethod
    def _known_views(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        names = {view.name for view in VIEWS}
        for name in value:
            if name not in names:
                raise ValueError(f"unknown view {name!r}: expected one of {', '.join(sorted(names))}")
        return value


class FindingsSpec(StrictModel):
    """The findings table's options."""

    correction: Literal["holm", "bh"] = Field("holm", description="multiplicity correction across the grid")
    confidence: float = Field(0.95, gt=0, lt=1)


class StudyConfig(StrictModel):
    """A validated study file (module docstring)."""

    name: str = Field("study", description="the study's name (titles)")
    seeds: int = Field(5, ge=1, le=10_000, description="learners (seeds) per condition in every cell")
    run: dict[str, Any] = Field(default_factory=dict, description="the base learner-run config")
    axes: dict[str, list[Any]] = Field(default_factory=dict, description="run-config field → its values")
    teachers: dict[str, TeacherSpec] = Field(default_factory=dict)
    evaluate: EvaluateSpec = Field(default_factory=EvaluateSpec)
    findings: FindingsSpec = Field(default_factory=FindingsSpec)
    population: int = Field(64, ge=1, le=4096, description="most chains of one cell trained as one population task")
    robustness: dict[str, Any] | None = Field(
        None, description="a robustness grid (conbots robustness's config): the study is that grid, and writes its Tables 4-5"
    )

    @model_validator(mode="before")
    @classmethod
    def _robustness_grid(cls, data: Any) -> Any:
        """A ``[robustness]`` table stands for the whole grid: run, axes, seeds and evaluation come
        from it (:func:`conbots_cli.experiments.study.robustness.robustness_study`)."""
        if not isinstance(data, dict) or data.get("robustness") is None:
            return data
        clash = sorted(set(data) & {"run", "axes", "seeds", "evaluate"})
        if clash:
            raise ValueError(f"{', '.join(clash)}: a study with a [robustness] grid takes them from the grid")
        from conbots_cli.experiments.robustness.config import RobustnessConfig  # the grid's own module
        from conbots_cli.experiments.study.robustness import robustness_fields

        grid = RobustnessConfig.model_validate(data["robustness"])
        return {**data, **robustness_fields(grid), "robustness": {**grid.to_data(), "engine": grid.engine}}

    @field_validator("axes")
    @classmethod
    def _axes(cls, value: dict[str, list[Any]]) -> dict[str, list[Any]]:
        for key, values in value.items():
            if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_\-]*(\.[A-Za-z0-9_\-]+)*", key):
                raise ValueError(f"axis {key!r}: expected a run-config field (a dotted name)")
            if not values:
                raise ValueError(f"axis {key!r}: expected at least one value")
            if field_path(key) == "learners":
                raise ValueError(f"axis {key!r}: the learners of a cell are the study's seeds (set seeds = N)")
        return value


def read_study(path: str | Path) -> tuple[StudyConfig, Path]:
    """The study file at ``path``, validated, and the folder its relative paths start from."""
    source = Path(path)
    data = read_config_file(source)
    try:
        return StudyConfig.model_validate(data), source.resolve().parent
    except ValidationError as exc:
        raise ConbotsError(describe_validation_error(exc, str(source))) from None


__all__ = ["AXIS_ALIASES", "CORRECTIONS", "EvaluateSpec", "FindingsSpec", "FORMAT_VERSION", "STUDY_FORMAT",
           "StudyConfig", "TeacherSpec", "field_path", "read_study"]
