"""The robustness sweep (``conbots robustness``): the paper's noise level × noise type grid.

The paper ("Model Robustness", appendix Tables 4 and 5) trains learners with and without the
teacher under visual noise of levels 4, 6, 8 and 10, normal and uniform, 10 learners each, and
reports the mean similarity of both conditions at game units 4 and 5 on FC and WESL, summed up as
the mean, standard deviation, minimum and maximum improvement of connected over not connected.

Cells
-----
The grid's unit of work is a **cell**: one learner (a seed) in one condition under one noise
setting (type, level). A cell trains one A2C learner on the training task (FC) for ``units`` game
units of ``steps_per_unit`` steps with the stage functions of :mod:`conbots_cli.learners.training`, keeps
its policy at each reported unit, and scores those policies on every task's evaluation episodes
with the batched evaluator of :mod:`conbots_cli.evaluation.evaluate` (the learner sees the cell's noise while
evaluated, as in training). Cells are independent: :func:`run_cell` needs nothing but a
:class:`CellJob` and returns plain JSON data, so any :mod:`~conbots_cli.runtime.executors` executor can run
them anywhere (a Ray worker needs no shared file system for the results; the driver writes them).

Seeds
-----
Every seed of a cell comes from the config's ``seed`` and the cell's coordinates only, never from
the grid's extent or the order of execution:

* the *setting seed* of (noise type, level) is ``SeedSequence(seed, spawn_key=(code(type),
  code(level)))`` (:func:`setting_seed`; ``code`` = the first 4 bytes of a SHA-256);
* the learner's seeds are :func:`conbots_cli.learners.training.chain_seeds` of a learner run with that
  setting seed: a cell is bit for bit learner ``i`` of ``conbots train-learner --seed <setting
  seed> --noise <type> --noise-level <level>`` (recorded in each cell file), evaluated as
  ``conbots evaluate --eval-noise <type> --eval-noise-level <level>`` would (tested);
* with ``paired_seeds`` (the default) learner ``i`` starts from the same network and sees the same
  per-unit seeds in both conditions of a setting; different settings get independent learners;
* evaluation episodes and their noise come from ``eval_seed`` (common random numbers: every
  learner of a setting plays the same episodes through the same noise draws).

Files (``OUT``)
---------------
``manifest.json`` (validated config, its digest, teacher identity, versions, the executions),
``cells/<type>-L<level>-<condition>-learner-<i>-<digest12>.json`` (one per finished cell, written
atomically by the driver as soon as the cell returns), and, once every cell of the grid is there,
the tables ``robustness.{json,csv,md,png}`` and the tidy per-episode table ``scores.{parquet,csv}``
(the schema of ``conbots evaluate`` plus the setting's ``noise``/``noise_level``: the input of
``conbots report --robustness``). Finished cells are
skipped on a rerun, so killing the sweep and rerunning gives the same tables as an uninterrupted
run. The digest covers every field that changes a cell's result (not the grid's extent: levels,
noise types, conditions, learners may grow between invocations); another config in the same folder
is refused unless ``force``.

Improvement
-----------
For one task, setting and unit, the per-learner score is the mean similarity over the evaluation
episodes; ``mean_alone`` / ``mean_connected`` average it over the learners. The **improvement** is
``mean_connected − mean_alone`` in similarity points — what the paper calls "the difference between
the Frechet distance" and prints in percent (0.258 → "25.8 %"; its summary numbers are those of
its Tables 4/5 recomputed this way). The **relative improvement** is ``100 · improvement /
mean_alone`` percent. The summary over a task's rows (settings × reported units) gives the mean,
the standard deviation (population, ``ddof = 0``, which reproduces the paper's 0.05 and 0.025; the
sample SD is in the JSON too), the minimum and the maximum of both.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from contextlib import closing
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from conbots_cli.tasks import ENTRY_POINT_GROUP, Task, get_task
from conbots_cli.board.config import CouplingConfig, NoiseConfig, Offset
from conbots_cli.runtime.config import StrictModel
from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.executors import Executor
from conbots_cli.runtime.io import atomic_path, write_json_atomic, write_text_atomic
from conbots_cli.runtime.run_folder import FolderMessages, RunFolder, differences, now_iso
from conbots_cli.runtime.run_folder import identity as folder_identity
from conbots_cli.runtime.versions import entry_point_version, package_versions
from conbots_cli.board.config import CONDITIONS, ConditionName
from conbots_cli.learners.training import A2CConfig

FORMAT = "conbots-robustness"
CELL_FORMAT = "conbots-robustness-cell"
TABLES_FORMAT = "conbots-robustness-tables"
FORMAT_VERSION = 1
MANIFEST_FILE = "manifest.json"
CELLS_DIR = "cells"
OUTPUT_STEM = "robustness"
SCORES_FILES: tuple[str, ...] = ("scores.parquet", "scores.csv")
OUTPUT_FILES: tuple[str, ...] = ("robustness.json", "robustness.csv", "robustness.md", "robustness.png", *SCORES_FILES)
GRID_NOISE_TYPES: tuple[str, ...] = ("normal", "uniform")
"""Noise types a grid can sweep: the level is the standard deviation (normal) or the radius
(uniform). ``uniform-redraw`` draws its own radius and ``none`` has no level, so neither is a grid
axis."""
SCOPE_FIELDS: tuple[str, ...] = ("levels", "noise_types", "conditions", "learners")
"""The grid's extent: may change between invocations (cells do not depend on it)."""
CONDITION_ALIASES: dict[str, str] = {"not-connected": "alone", "not_connected": "alone", "notconnected": "alone"}
RELATIVE_FLOOR = 0.01
"""The relative improvement is left out (nan) when the not connected mean is below this: on the
project's scale a learner that scores < 0.01 is worse than standing still, and a ratio to it says
nothing (the absolute improvement is always given)."""
CONDITION_TITLES: dict[str, str] = {"alone": "not connected", "connected": "connected"}


def _split(value: Any) -> Any:
    """``"4,6, 8"`` → ``["4", "6", "8"]`` (comma-separated flags); other values unchanged."""
    if isinstance(value, str):
        return [part.strip() for part in value.split(",") if part.strip()]
    return value


def _distinct(name: str, values: Sequence[Any]) -> None:
    if not values:
        raise ValueError(f"expected at least one {name}")
    if len(set(values)) != len(values):
        raise ValueError(f"{', '.join(map(str, values))}: a {name} is listed twice")


class RobustnessConfig(StrictModel):
    """A robustness grid (file keys = these field names); the defaults are the paper's grid.

    Grid axes: ``levels`` × ``noise_types`` × ``conditions`` × ``learners``. Each learner trains
    ``units`` game units (default: the last reported unit) of ``steps_per_unit`` steps on
    ``train_task`` and is scored at ``report_units`` on each of ``tasks``.
    """

    levels: tuple[float, ...] = Field((4.0, 6.0, 8.0, 10.0), description="noise levels: normal σ / uniform radius")
    noise_types: tuple[str, ...] = Field(("normal", "uniform"), description="normal and/or uniform")
    conditions: tuple[ConditionName, ...] = CONDITIONS
    learners: int = Field(10, ge=1, le=10_000, description="learners (seeds) per condition and setting")
    units: int = Field(5, ge=1, le=1000, description="game units trained (default: the last reported unit)")
    report_units: tuple[int, ...] = Field((4, 5), description="game units reported in the tables")
    tasks: tuple[str, ...] = ("fc", "wesl")
    train_task: str = "fc"
    coupling: CouplingConfig = Field(default_factory=CouplingConfig)
    teacher: str = "oracle"
    steps_per_unit: int = Field(1500, ge=1)
    seed: int = Field(0, ge=0)
    episodes: dict[str, int] = Field(default_factory=dict, description="evaluation episodes per task (default: the task's size)")
    eval_seed: int = Field(0, ge=0)
    eval_coupling: Literal["teacher", "none"] = "teacher"
    step_scale: float = Field(1.0, gt=0)
    offset: Offset = "constant"
    paired_seeds: bool = True
    a2c: A2CConfig = Field(default_factory=A2CConfig)

    @model_validator(mode="before")
    @classmethod
    def _default_units(cls, data: Any) -> Any:
        if isinstance(data, dict) and data.get("units") is None:
            reported = _split(data.get("report_units", (4, 5)))
            try:
                data = {**data, "units": max(int(unit) for unit in reported)}
            except (TypeError, ValueError):
                data = {key: value for key, value in data.items() if key != "units"}
        return data

    @field_validator("levels", "noise_types", "report_units", "tasks", mode="before")
    @classmethod
    def _comma_lists(cls, value: Any) -> Any:
        return _split(value)

    @field_validator("conditions", mode="before")
    @classmethod
    def _conditions(cls, value: Any) -> Any:
        value = _split(value)
        if isinstance(value, (list, tuple)):
            value = [CONDITION_ALIASES.get(str(item).strip().lower(), str(item).strip().lower()) for item in value]
        return value

    @field_validator("levels")
    @classmethod
    def _levels(cls, value: tuple[float, ...]) -> tuple[float, ...]:
        _distinct("level", value)
        for level in value:
            if not math.isfinite(level) or level <= 0:
                raise ValueError(f"noise level {level:g}: expected a finite number > 0")
        return tuple(float(level) for level in value)

    @field_validator("noise_types")
    @classmethod
    def _types(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        value = tuple(name.strip().lower() for name in value)
        _distinct("noise type", value)
        for name in value:
            if name not in GRID_NOISE_TYPES:
                raise ValueError(
                    f"noise type {name!r}: expected normal or uniform (uniform-redraw draws its own radius and "
                    "none has no level, so neither can be a grid axis)"
                )
        return value

    @field_validator("conditions")
    @classmethod
    def _condition_order(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        _distinct("condition", value)
        return tuple(condition for condition in ("connected", "alone") if condition in value)

    @field_validator("report_units")
    @classmethod
    def _report_units(cls, value: tuple[int, ...]) -> tuple[int, ...]:
        _distinct("report unit", value)
        if min(value) < 1:
            raise ValueError(f"report unit {min(value)}: expected game units >= 1")
        return tuple(sorted(value))

    @field_validator("tasks")
    @classmethod
    def _tasks(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        value = tuple(name.strip().lower() for name in value)
        _distinct("task", value)
        return value

    @field_validator("train_task", "teacher")
    @classmethod
    def _not_blank(cls, value: str) -> str:
        if not value.strip():
            raise ValueError("expected a name")
        return value.strip()

    @field_validator("episodes")
    @classmethod
    def _episodes(cls, value: dict[str, int]) -> dict[str, int]:
        for name, count in value.items():
            if count < 1:
                raise ValueError(f"episodes for {name!r}: {count}: expected >= 1")
        return {name.lower(): count for name, count in sorted(value.items())}

    @model_validator(mode="after")
    def _consistent(self) -> RobustnessConfig:
        if max(self.report_units) > self.units:
            raise ValueError(f"report unit {max(self.report_units)} is after the last trained unit {self.units}")
        unknown = sorted(set(self.episodes) - set(self.tasks))
        if unknown:
            raise ValueError(f"episodes given for {', '.join(unknown)}, which is not in tasks ({', '.join(self.tasks)})")
        return self

    # ----------------------------------------------------------------------------------------

    def to_data(self) -> dict[str, Any]:
        """The config as plain JSON data (for the manifest and the cell jobs)."""
        return self.model_dump(mode="json")

    def resolved(self) -> RobustnessConfig:
        """A copy with every task's evaluation size explicit in ``episodes`` (so that a config that
        names the defaults and one that leaves them out are one config, with one digest). Looks
        the tasks up: an unknown task raises :class:`ConbotsError`."""
        episodes = {name: self.episodes.get(name, get_task(name).info.evaluation_size) for name in self.tasks}
        return self.model_copy(update={"episodes": dict(sorted(episodes.items()))})

    def cells(self) -> list[Cell]:
        """Every cell of the grid, in the canonical order (type, level, learner, condition)."""
        return [
            Cell(noise_type, level, condition, learner)
            for noise_type in self.noise_types
            for level in self.levels
            for learner in range(self.learners)
            for condition in self.conditions
        ]

    def learner_config(self, cell: Cell) -> Any:
        """The :class:`~conbots_cli.learners.training.LearnerRunConfig` of which ``cell`` is one chain."""
        from conbots_cli.learners.training import LearnerRunConfig

        return LearnerRunConfig.model_validate(
            {
                "env": {
                    "task": self.train_task,
                    "coupling": self.coupling.model_dump(mode="json"),
                    "noise": {"kind": cell.noise_type, "level": cell.level},
                    "step_scale": self.step_scale,
                    "offset": self.offset,
                },
                "teacher": self.teacher,
                "learners": cell.learner + 1,
                "units": self.units,
                "steps_per_unit": self.steps_per_unit,
                "conditions": [cell.condition],
                "seed": setting_seed(self.seed, cell.noise_type, cell.level),
                "save_untrained": False,
                "paired_seeds": self.paired_seeds,
                "a2c": self.a2c.model_dump(mode="json"),
            }
        )

    @property
    def modality_label(self) -> str:
        """The coupling as written in tables: the modality, or ``k=(teacher,learner)``."""
        if self.coupling.stiffness is not None:
            return f"k=({self.coupling.stiffness[0]:g},{self.coupling.stiffness[1]:g})"
        return self.coupling.modality


# --------------------------------------------------------------------------------------------
# Cells and seeds


def level_text(level: float) -> str:
    """A level as written in file names and tables: ``4.0`` → ``"4"``, ``6.5`` → ``"6.5"`` (exact)."""
    text = repr(float(level))
    return text[:-2] if text.endswith(".0") else text


@dataclass(frozen=True, order=True)
class Cell:
    """One learner (``learner``, 0-based) in one ``condition`` under noise (``noise_type``, ``level``)."""

    noise_type: str
    level: float
    condition: str
    learner: int

    @property
    def key(self) -> str:
        """``normal-L4-connected-learner-00``: the cell's coordinates as a file-name stem."""
        return f"{self.noise_type}-L{level_text(self.level)}-{self.condition}-learner-{self.learner:02d}"

    def to_data(self) -> dict[str, Any]:
        return {"noise_type": self.noise_type, "level": float(self.level), "condition": self.condition, "learner": self.learner}


def _code(text: str) -> int:
    return int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest()[:4], "little")


def setting_seed(seed: int, noise_type: str, level: float) -> int:
    """The 32-bit run seed of the learners of one noise setting (module docstring)."""
    sequence = np.random.SeedSequence(int(seed), spawn_key=(_code(noise_type), _code(repr(float(level)))))
    return int(sequence.generate_state(1, np.uint32)[0])


def cell_seeds(config: RobustnessConfig, cell: Cell) -> dict[str, Any]:
    """Every seed of ``cell``: ``setting`` (the learner run's seed), ``init`` and per unit
    ``torch``/``env`` (:func:`conbots_cli.learners.training.chain_seeds`), and ``eval``."""
    from conbots_cli.learners.training import chain_seeds

    learner_config = config.learner_config(cell)
    return {"setting": learner_config.seed, **chain_seeds(learner_config, cell.learner, cell.condition), "eval": config.eval_seed}


def identity(config: RobustnessConfig, teacher_checksum: str) -> dict[str, Any]:
    """The fields that decide a cell's result: the config without its extent
    (:data:`SCOPE_FIELDS`) and teacher spec, plus the teacher's checksum."""
    flat = folder_identity(config.to_data(), SCOPE_FIELDS)
    flat.pop("teacher", None)
    flat["teacher_checksum"] = teacher_checksum
    return flat


def config_digest(config: RobustnessConfig, teacher_checksum: str) -> str:
    """SHA-256 of the canonical JSON of :func:`identity` (in the manifest and every cell file)."""
    return hashlib.sha256(json.dumps(identity(config, teacher_checksum), sort_keys=True).encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class CellJob:
    """Everything a worker needs to run one cell (picklable; no paths to write to)."""

    config: dict[str, Any]
    teacher_spec: str
    teacher_checksum: str
    digest: str
    cell: Cell


_EVALUATION_SETS: dict[str, Any] = {}
"""Per worker process: evaluation sets already drawn, by their settings (they are deterministic)."""


def _evaluation_set(task: Task, settings: Any, offset: str | float) -> Any:
    from conbots_cli.evaluation.evaluate import evaluation_set

    key = json.dumps([settings.model_dump(mode="json"), offset], sort_keys=True)
    if key not in _EVALUATION_SETS:
        if len(_EVALUATION_SETS) > 64:
            _EVALUATION_SETS.clear()
        _EVALUATION_SETS[key] = evaluation_set(task, settings, offset)
    return _EVALUATION_SETS[key]


def evaluation_settings(config: RobustnessConfig, task: Task, cell: Cell) -> Any:
    """The :class:`~conbots_cli.evaluation.evaluate.EvaluationSettings` of ``cell`` on ``task``: the cell's
    noise for the learner's view, ``config.eval_coupling``, ``config.eval_seed``."""
    from conbots_cli.evaluation.evaluate import EvaluationSettings

    return EvaluationSettings(
        task=task.name,
        plugin=task.plugin,
        coupling=config.eval_coupling,
        episodes=config.episodes.get(task.name, task.info.evaluation_size),
        noise=NoiseConfig(kind=cell.noise_type, level=float(cell.level)),  # type: ignore[arg-type]
        seed=config.eval_seed,
    )


def score_policies(
    config: RobustnessConfig, cell: Cell, states: Mapping[int, Mapping[str, np.ndarray]], teacher: Any
) -> dict[str, dict[str, dict[str, list[float]]]]:
    """Scores of the policies ``states[unit]`` (SB3 policy state dicts as numpy arrays) on every
    task: ``{task: {str(unit): {"similarity": [per episode], "distance": [per episode]}}}``."""
    from conbots_cli.evaluation.evaluate import MeanPolicy, rollout_episodes

    units = sorted(states)
    policy = MeanPolicy.from_state_dicts([states[unit] for unit in units])
    stiffness = config.coupling.resolve()
    connected = config.eval_coupling == "teacher" and cell.condition == "connected"
    scores: dict[str, dict[str, dict[str, list[float]]]] = {}
    for name in config.tasks:
        task = get_task(name)
        episodes = _evaluation_set(task, evaluation_settings(config, task, cell), config.offset)
        paths = rollout_episodes(
            policy, teacher, episodes.episodes, episodes.offsets,
            stiffness=stiffness, connected=connected, step_scale=config.step_scale,
        )
        per_unit: dict[str, dict[str, list[float]]] = {}
        for position, unit in enumerate(units):
            similarity, distance = [], []
            for index, episode_paths in enumerate(paths):
                score = task.score(episode_paths[position], episodes.episodes[index])
                similarity.append(float(score.similarity))
                distance.append(float(score.distance))
            per_unit[str(unit)] = {"similarity": similarity, "distance": distance}
        scores[name] = per_unit
    return scores


def run_cell(job: CellJob) -> dict[str, Any]:
    """Train and evaluate one cell (module docstring); returns the cell file's JSON data.

    Runs with one torch thread. Checks that the teacher this worker sees has the checksum the
    driver recorded (on a cluster the teacher file must be readable at the same path on every node).
    """
    import platform

    from conbots_cli.learners.training import build_model, make_env, torch_threads, train_unit
    from conbots_cli.teachers.policies import resolve_teacher, teacher_checksum

    config = RobustnessConfig.model_validate(job.config)
    cell = job.cell
    found = teacher_checksum(job.teacher_spec)
    if found != job.teacher_checksum:
        raise ConbotsError(
            f"teacher {job.teacher_spec} on host {platform.node()}: checksum {found[:12]} differs from the driver's "
            f"{job.teacher_checksum[:12]} (every node must see the same teacher file)"
        )
    learner_config = config.learner_config(cell)
    seeds = cell_seeds(config, cell)
    started, cpu_started = time.perf_counter(), time.process_time()
    with torch_threads(1):
        teacher = resolve_teacher(job.teacher_spec)
        env = make_env(learner_config, cell.condition, teacher)
        model = build_model(learner_config, env, seeds["init"])
        states: dict[int, dict[str, np.ndarray]] = {}
        steps_at: dict[str, int] = {}
        for unit in range(1, config.units + 1):
            unit_seeds = seeds["units"][str(unit)]
            train_unit(model, config.steps_per_unit, unit_seeds["torch"], unit_seeds["env"])
            if unit in config.report_units:
                states[unit] = {name: tensor.detach().cpu().numpy().copy() for name, tensor in model.policy.state_dict().items()}
                steps_at[str(unit)] = int(model.num_timesteps)
        trained_steps = int(model.num_timesteps)
        model.get_env().close()
        trained = time.perf_counter()
        scores = score_policies(config, cell, states, teacher)
    finished = time.perf_counter()
    return {
        "format": CELL_FORMAT,
        "format_version": FORMAT_VERSION,
        "digest": job.digest,
        "cell": cell.to_data(),
        "seeds": seeds,
        "trained_steps": trained_steps,
        "steps_at": steps_at,
        "scores": scores,
        "timings": {
            "train_seconds": round(trained - started, 3),
            "evaluate_seconds": round(finished - trained, 3),
            "cpu_seconds": round(time.process_time() - cpu_started, 3),
            "host": platform.node(),
        },
    }


# --------------------------------------------------------------------------------------------
# The output folder


@dataclass(frozen=True)
class SweepLayout:
    """Paths inside a robustness folder (module docstring)."""

    root: Path

    @property
    def manifest(self) -> Path:
        return self.root / MANIFEST_FILE

    @property
    def cells_dir(self) -> Path:
        return self.root / CELLS_DIR

    def cell_path(self, cell: Cell, digest: str) -> Path:
        return self.cells_dir / f"{cell.key}-{digest[:12]}.json"

    def output(self, suffix: str) -> Path:
        return self.root / f"{OUTPUT_STEM}.{suffix}"


def read_cell(path: Path, cell: Cell, digest: str) -> dict[str, Any] | None:
    """The cell file at ``path`` if it is complete and belongs to ``cell`` under ``digest``, else
    ``None`` (missing, unreadable, foreign or stale files are recomputed)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None
    if (
        not isinstance(data, dict)
        or data.get("format") != CELL_FORMAT
        or data.get("digest") != digest
        or data.get("cell") != cell.to_data()
        or not isinstance(data.get("scores"), dict)
        or not isinstance(data.get("steps_at"), dict)
    ):
        return None
    return data


MESSAGES = FolderMessages(label="output folder", kind="conbots robustness")
"""The sweep's wording of the run-folder refusals."""


def sweep_folder(layout: SweepLayout) -> RunFolder:
    """The :class:`RunFolder` of a sweep: it owns the cells, the manifest and the tables."""
    return RunFolder(layout.root, FORMAT, (CELLS_DIR, MANIFEST_FILE, *OUTPUT_FILES), messages=MESSAGES)


def read_manifest(layout: SweepLayout) -> dict[str, Any] | None:
    """The folder's manifest, ``None`` when there is none; :class:`ConbotsError` when foreign."""
    return sweep_folder(layout).read_manifest()


def manifest_differences(old: Mapping[str, Any], new: Mapping[str, Any]) -> list[tuple[str, Any, Any]]:
    """The identity fields that differ between two sweep manifests (none when the digests agree)."""
    if old.get("digest") == new["digest"]:
        return []
    return differences(old.get("identity", {}), new["identity"]) or [("digest", old.get("digest"), new["digest"])]


def prepare_folder(layout: SweepLayout, manifest: dict[str, Any], force: bool) -> dict[str, Any]:
    """Create (or reopen) the folder for ``manifest`` and write it; returns the manifest written.

    A folder made with another config (another digest) is refused with the first differing field
    unless ``force``, which removes the cells and tables first. A non-empty folder without a
    manifest is refused unless ``force``. A resumed sweep keeps its ``created`` time and its log of
    ``executions``.
    """
    written, _ = sweep_folder(layout).claim(
        manifest, force, compare=manifest_differences, carry=("created", "executions")
    )
    return written


def build_manifest(config: RobustnessConfig, teacher: Mapping[str, Any]) -> dict[str, Any]:
    """The manifest of a sweep: config, identity and digest, teacher, tasks, versions."""
    task_names = dict.fromkeys([config.train_task, *config.tasks])
    tasks = {}
    for name in task_names:
        task = get_task(name)
        tasks[name] = {"plugin": task.plugin, "distribution": entry_point_version(ENTRY_POINT_GROUP, task.plugin)}
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "created": now_iso(),
        "config": config.to_data(),
        "identity": identity(config, teacher["checksum"]),
        "digest": config_digest(config, teacher["checksum"]),
        "teacher": dict(teacher),
        "tasks": tasks,
        "versions": package_versions(),
        "executions": [],
    }


# --------------------------------------------------------------------------------------------
# Tables


def _finite(values: Iterable[float]) -> list[float]:
    return [value for value in values if math.isfinite(value)]


def _mean(values: Sequence[float]) -> float:
    return float(np.mean(values)) if len(values) else math.nan


def _sd(values: Sequence[float], ddof: int) -> float:
    return float(np.std(values, ddof=ddof)) if len(values) > ddof else math.nan


def cell_score(data: Mapping[str, Any], task: str, unit: int) -> tuple[float, float]:
    """A cell's score at ``unit`` on ``task``: mean similarity and mean distance over its episodes."""
    entry = data["scores"][task][str(unit)]
    return _mean(entry["similarity"]), _mean(entry["distance"])


@dataclass(frozen=True)
class Row:
    """One row of a Table 4/5-style table: one task, setting and unit."""

    task: str
    noise_level: float
    noise_type: str
    unit: int
    n_alone: int
    n_connected: int
    mean_alone: float
    mean_connected: float
    sd_alone: float
    sd_connected: float
    distance_alone: float
    distance_connected: float
    improvement: float
    relative_improvement_pct: float
    p_value: float
    """Welch's two-sided t-test of the per-learner scores (:func:`conbots_cli.analysis.stats.compare`)."""


ROW_FIELDS: tuple[str, ...] = tuple(Row.__dataclass_fields__)


def make_row(task: str, level: float, noise_type: str, unit: int, alone: Sequence[tuple[float, float]], connected: Sequence[tuple[float, float]]) -> Row:
    """A :class:`Row` from the per-learner (similarity, distance) of both conditions (either may be empty)."""
    from conbots_cli.analysis.stats import compare

    a = [score for score, _ in alone]
    c = [score for score, _ in connected]
    mean_a, mean_c = _mean(a), _mean(c)
    improvement = mean_c - mean_a if a and c else math.nan
    relative = 100.0 * improvement / mean_a if a and c and mean_a >= RELATIVE_FLOOR else math.nan
    p_value = math.nan
    if len(a) >= 2 and len(c) >= 2:
        p_value = compare(c, a, hypothesis="robustness", unit=unit).p_value
    return Row(
        task, float(level), noise_type, int(unit), len(a), len(c), mean_a, mean_c, _sd(a, 1), _sd(c, 1),
        _mean([d for _, d in alone]), _mean([d for _, d in connected]), improvement, relative, float(p_value),
    )


def summarize(rows: Sequence[Row]) -> dict[str, Any]:
    """The paper's summary of one task's rows: mean, SD (population and sample), min and max of the
    improvement and of the relative improvement, the settings where they occur, and counts."""

    def describe(values: list[float]) -> dict[str, float]:
        return {
            "mean": _mean(values),
            "sd": _sd(values, 0),
            "sd_sample": _sd(values, 1),
            "min": float(min(values)) if values else math.nan,
            "max": float(max(values)) if values else math.nan,
        }

    compared = [row for row in rows if math.isfinite(row.improvement)]
    improvements = [row.improvement for row in compared]
    result: dict[str, Any] = {
        "rows": len(compared),
        "improvement": describe(improvements),
        "relative_improvement_pct": describe(_finite(row.relative_improvement_pct for row in compared)),
        "connected_better": sum(1 for value in improvements if value > 0),
        "significant_at_0.05": sum(1 for row in compared if math.isfinite(row.p_value) and row.p_value < 0.05),
    }
    if compared:
        low = min(compared, key=lambda row: row.improvement)
        high = max(compared, key=lambda row: row.improvement)
        result["min_at"] = {"noise_level": low.noise_level, "noise_type": low.noise_type, "unit": low.unit}
        result["max_at"] = {"noise_level": high.noise_level, "noise_type": high.noise_type, "unit": high.unit}
    return result


def build_rows(config: RobustnessConfig, results: Mapping[Cell, Mapping[str, Any]]) -> list[Row]:
    """Every row of every task, sorted by task (config order), level, noise type (config order),
    unit; cells missing from ``results`` are left out of the means."""
    rows = []
    for task in config.tasks:
        for level in sorted(config.levels):
            for noise_type in config.noise_types:
                for unit in config.report_units:
                    by_condition: dict[str, list[tuple[float, float]]] = {"alone": [], "connected": []}
                    for learner in range(config.learners):
                        for condition in config.conditions:
                            data = results.get(Cell(noise_type, level, condition, learner))
                            if data is not None:
                                by_condition[condition].append(cell_score(data, task, unit))
                    rows.append(make_row(task, level, noise_type, unit, by_condition["alone"], by_condition["connected"]))
    return rows


def paper_reference() -> dict[str, Any]:
    """The paper's Tables 4/5 rows, its printed summary, and that summary recomputed from the tables
    with :func:`summarize` (the printed numbers are truncated; WESL's printed max 20.1 % is 0.21 in
    Table 5)."""
    from conbots_cli.analysis.paper_numbers import ROBUSTNESS_SUMMARY, ROBUSTNESS_TABLES, SCALE_NOTE

    reference: dict[str, Any] = {"note": SCALE_NOTE, "tasks": {}}
    for task, paper_rows in ROBUSTNESS_TABLES.items():
        rows = [
            Row(task, r.noise_level, r.noise_type, r.unit, 0, 0, r.not_connected, r.connected, math.nan, math.nan,
                math.nan, math.nan, r.connected - r.not_connected, 100.0 * (r.connected - r.not_connected) / r.not_connected, math.nan)
            for r in paper_rows
        ]
        reference["tasks"][task] = {
            "rows": [{"noise_level": r.noise_level, "noise_type": r.noise_type, "unit": r.unit,
                      "not_connected": r.not_connected, "connected": r.connected} for r in paper_rows],
            "printed_summary": ROBUSTNESS_SUMMARY[task],
            "recomputed_summary": summarize(rows),
        }
    return reference


def json_ready(value: Any) -> Any:
    """``value`` with non-finite floats as the strings ``"nan"``, ``"inf"``, ``"-inf"`` (as
    :mod:`conbots_cli.analysis.stats` writes them) and tuples as lists."""
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return value
    if isinstance(value, Mapping):
        return {str(key): json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(item) for item in value]
    return value


DEFINITIONS: dict[str, str] = {
    "score": "per learner: the mean similarity (0-1, 1 = perfect) over the task's evaluation episodes at that game unit",
    "mean_alone / mean_connected": "the mean of the per-learner scores of the not connected / connected learners",
    "improvement": "mean_connected - mean_alone, in similarity points (the paper's 'difference', printed in % : 0.258 = 25.8 %)",
    "relative_improvement_pct": "100 * improvement / mean_alone; nan when mean_alone < 0.01 (a ratio to a near-zero score says nothing)",
    "sd": "population standard deviation (ddof 0) over the task's rows, as the paper's 0.05 / 0.025; sd_sample has ddof 1",
    "p_value": "Welch's two-sided t-test of the per-learner scores, connected vs not connected",
    "distance": "mean raw discrete Frechet distance (board units, after the task's alignment)",
}


def tables_data(config: RobustnessConfig, manifest: Mapping[str, Any], rows: Sequence[Row]) -> dict[str, Any]:
    """The content of ``robustness.json``: no timings or dates, so it is the same whichever
    executor produced the cells."""
    return json_ready(
        {
            "format": TABLES_FORMAT,
            "format_version": FORMAT_VERSION,
            "config": config.to_data(),
            "digest": manifest["digest"],
            "teacher": {key: manifest["teacher"].get(key) for key in ("spec", "checksum", "kind", "modality")},
            "cells": len(config.cells()),
            "definitions": DEFINITIONS,
            "rows": [asdict(row) for row in rows],
            "summary": {task: summarize([row for row in rows if row.task == task]) for task in config.tasks},
            "paper": paper_reference(),
        }
    )


def _csv_value(value: Any) -> str:
    if isinstance(value, float):
        return json_ready(value) if not math.isfinite(value) else repr(value)
    return str(value)


def rows_csv(rows: Sequence[Row]) -> str:
    """The rows as CSV (header :data:`ROW_FIELDS`; floats written exactly, ``nan`` when missing)."""
    lines = [",".join(ROW_FIELDS)]
    for row in rows:
        lines.append(",".join(_csv_value(getattr(row, name)) for name in ROW_FIELDS))
    return "\n".join(lines) + "\n"


def _fmt(value: float, spec: str = ".3f") -> str:
    return "–" if not math.isfinite(value) else format(value, spec)


def _number(value: Any) -> Any:
    """A number of ``robustness.json`` back as a float (``"nan"`` → nan); ints stay ints."""
    return float(value) if isinstance(value, str) else value


def _p_text(value: float) -> str:
    if not math.isfinite(value):
        return "–"
    return f"{value:.2g}" if value >= 1e-4 else f"{value:.1e}"


TABLE_NUMBERS: dict[str, str] = {"fc": "Table 4", "wesl": "Table 5"}


def markdown(tables: Mapping[str, Any], figure_name: str | None = "robustness.png", heading: str = "#") -> str:
    """The tables and summaries of ``robustness.json`` data as Markdown (Tables 4/5 form).

    ``heading`` is the Markdown level of the title (``"##"`` when embedded in a report);
    ``figure_name`` the heat map's path relative to the document (``None``: no image link).
    """
    config = tables["config"]
    sub = heading + "#"
    lines = [
        f"{heading} Robustness: noise level × noise type",
        "",
        f"{tables['cells']} cells: levels {', '.join(level_text(float(v)) for v in config['levels'])} × "
        f"{', '.join(config['noise_types'])} × {', '.join(CONDITION_TITLES[c] for c in config['conditions'])} × "
        f"{config['learners']} learners; modality {config['coupling']['modality'] if config['coupling']['stiffness'] is None else config['coupling']['stiffness']}, "
        f"teacher {tables['teacher'].get('kind') or tables['teacher'].get('spec')}, {config['units']} game units of "
        f"{config['steps_per_unit']} steps on {config['train_task']}, seed {config['seed']}.",
        "",
        "Score = a learner's mean similarity (0–1, 1 = perfect) over the task's evaluation episodes; the columns are "
        "means over the learners. **Improvement** = connected − not connected in similarity points (the paper's "
        "\"difference\", printed in %: 0.258 = 25.8 %); relative = improvement / not connected. p: Welch's t-test "
        "of the per-learner scores.",
        "",
    ]
    if figure_name:
        lines += [f"![improvement heat map]({figure_name})", ""]
    paper = tables.get("paper", {}).get("tasks", {})
    for task, summary in tables["summary"].items():
        rows = [row for row in tables["rows"] if row["task"] == task]
        title = f"{task.upper()}" + (f" (the paper's {TABLE_NUMBERS[task]})" if task in TABLE_NUMBERS else "")
        lines += [
            f"{sub} {title}",
            "",
            "| noise level | noise type | game unit | not connected | connected | improvement | relative | p | n (not conn. / conn.) |",
            "|---:|---|---:|---:|---:|---:|---:|---:|---:|",
        ]
        for row in rows:
            values = {key: _number(row[key]) for key in row if key not in ("task", "noise_type")}
            lines.append(
                f"| {level_text(values['noise_level'])} | {row['noise_type']} | {row['unit']} | {_fmt(values['mean_alone'])} | "
                f"{_fmt(values['mean_connected'])} | {_fmt(values['improvement'], '+.3f')} | "
                f"{_fmt(values['relative_improvement_pct'], '+.1f')} % | {_p_text(values['p_value'])} | "
                f"{row['n_alone']} / {row['n_connected']} |"
            )
        lines.append("")
        lines += summary_lines(summary, paper.get(task))
        lines.append("")
    if paper:
        lines += [f"_{tables['paper']['note']}_", ""]
    return "\n".join(lines)


def summary_lines(summary: Mapping[str, Any], paper: Mapping[str, Any] | None = None) -> list[str]:
    """The summary of one task as a small Markdown table (this run, and the paper beside it)."""
    num = _number
    imp, rel = summary["improvement"], summary["relative_improvement_pct"]
    lines = [
        f"Improvement over {summary['rows']} rows (settings × units): connected better in "
        f"{summary['connected_better']}, p < 0.05 in {summary['significant_at_0.05']}.",
        "",
        "| | mean | SD | min | max |",
        "|---|---:|---:|---:|---:|",
        f"| improvement (similarity points) | {_fmt(num(imp['mean']), '+.3f')} | {_fmt(num(imp['sd']))} | "
        f"{_fmt(num(imp['min']), '+.3f')} | {_fmt(num(imp['max']), '+.3f')} |",
        f"| relative improvement | {_fmt(num(rel['mean']), '+.1f')} % | {_fmt(num(rel['sd']), '.1f')} % | "
        f"{_fmt(num(rel['min']), '+.1f')} % | {_fmt(num(rel['max']), '+.1f')} % |",
    ]
    if paper:
        printed, again = paper["printed_summary"], paper["recomputed_summary"]["improvement"]
        lines += [
            f"| paper, as printed | {printed['mean_improvement_pct'] / 100:+.3f} | {printed['sd']:.3f} | "
            f"{printed['min_improvement_pct'] / 100:+.3f} | {printed['max_improvement_pct'] / 100:+.3f} |",
            f"| paper, recomputed from its table | {num(again['mean']):+.3f} | {num(again['sd']):.3f} | "
            f"{num(again['min']):+.3f} | {num(again['max']):+.3f} |",
        ]
    return lines


def heatmap_figure(tables: Mapping[str, Any]) -> Any:
    """A matplotlib figure: per task, the improvement (mean over the reported units) over noise
    type (rows) × noise level (columns), annotated; green = connected better, pink = worse."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    config = tables["config"]
    levels = sorted(float(v) for v in config["levels"])
    types = list(config["noise_types"])
    task_names = list(tables["summary"])
    grids = {}
    for task in task_names:
        grid = np.full((len(types), len(levels)), np.nan)
        for i, noise_type in enumerate(types):
            for j, level in enumerate(levels):
                values = [
                    float(row["improvement"])
                    for row in tables["rows"]
                    if row["task"] == task and row["noise_type"] == noise_type and float(row["noise_level"]) == level
                ]
                finite = [value for value in values if math.isfinite(value)]
                if finite:
                    grid[i, j] = float(np.mean(finite))
        grids[task] = grid
    finite_all = np.concatenate([grid[np.isfinite(grid)] for grid in grids.values()]) if grids else np.array([])
    limit = float(np.max(np.abs(finite_all))) if finite_all.size else 1.0
    limit = limit or 1.0
    fig = Figure(figsize=(1.4 + 1.5 * len(levels) * len(task_names), 1.6 + 0.7 * len(types)), dpi=110, layout="constrained")
    axes = fig.subplots(1, len(task_names), squeeze=False)[0]
    image = None
    units = ", ".join(str(unit) for unit in config["report_units"])
    for ax, task in zip(axes, task_names):
        grid = grids[task]
        image = ax.imshow(grid, cmap="PiYG", vmin=-limit, vmax=limit, aspect="auto")
        ax.set_xticks(range(len(levels)), [level_text(level) for level in levels])
        ax.set_yticks(range(len(types)), types)
        ax.set_xlabel("noise level (σ or radius)")
        ax.set_ylabel("noise type")
        ax.set_title(f"{task.upper()}: improvement at units {units}")
        for i in range(len(types)):
            for j in range(len(levels)):
                value = grid[i, j]
                text = "–" if not math.isfinite(value) else f"{value:+.2f}"
                dark = math.isfinite(value) and abs(value) > 0.6 * limit
                ax.text(j, i, text, ha="center", va="center", fontsize=9, color="white" if dark else "black")
    if image is not None:
        fig.colorbar(image, ax=list(axes), label="connected − not connected\n(similarity points)")
    return fig


def write_scores(layout: SweepLayout, config: RobustnessConfig, results: Mapping[Cell, Mapping[str, Any]]) -> list[Path]:
    """The tidy per-episode table ``scores.parquet`` / ``scores.csv`` in the schema of ``conbots
    evaluate`` (:data:`conbots_cli.evaluation.evaluate.SCORE_COLUMNS`: ``noise`` and ``noise_level`` name the
    setting, ``learner`` counts within it, ``seed`` is the learner's init seed), one row per (cell,
    task, reported unit, episode) in the canonical cell order. It is the input of
    ``conbots report --robustness`` (:func:`conbots_cli.reporting.report.robustness_section`)."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv
    import pyarrow.parquet as pq

    from conbots_cli.evaluation.evaluate import SCORE_COLUMNS

    columns: dict[str, list[Any]] = {name: [] for name in SCORE_COLUMNS}
    for cell in config.cells():
        data = results.get(cell)
        if data is None:
            continue
        for task in config.tasks:
            for unit in config.report_units:
                entry = data["scores"][task][str(unit)]
                for episode, (similarity, distance) in enumerate(zip(entry["similarity"], entry["distance"])):
                    columns["learner"].append(cell.learner)
                    columns["seed"].append(int(data["seeds"]["init"]))
                    columns["condition"].append(cell.condition)
                    columns["modality"].append(config.modality_label)
                    columns["unit"].append(unit)
                    columns["steps"].append(int(data["steps_at"][str(unit)]))
                    columns["task"].append(task)
                    columns["episode"].append(episode)
                    columns["similarity"].append(float(similarity))
                    columns["distance"].append(float(distance))
                    columns["coupling"].append(config.eval_coupling)
                    columns["noise"].append(cell.noise_type)
                    columns["noise_level"].append(float(cell.level))
    types = {
        "learner": pa.int32(), "seed": pa.int64(), "condition": pa.string(), "modality": pa.string(),
        "unit": pa.int32(), "steps": pa.int64(), "task": pa.string(), "episode": pa.int32(),
        "similarity": pa.float64(), "distance": pa.float64(), "coupling": pa.string(),
        "noise": pa.string(), "noise_level": pa.float64(),
    }
    table = pa.table({name: pa.array(columns[name], type=types.get(name)) for name in SCORE_COLUMNS})
    parquet, csv = layout.root / SCORES_FILES[0], layout.root / SCORES_FILES[1]
    with atomic_path(parquet, suffix=".parquet") as temporary:
        pq.write_table(table, str(temporary))
    with atomic_path(csv, suffix=".csv") as temporary:
        pa_csv.write_csv(table, str(temporary))
    return [parquet, csv]


def write_tables(layout: SweepLayout, tables: Mapping[str, Any], rows: Sequence[Row]) -> list[Path]:
    """Write ``robustness.json``, ``.csv``, ``.md`` and the heat map ``.png``; returns the paths."""
    json_path, csv_path, md_path, png_path = (layout.output(suffix) for suffix in ("json", "csv", "md", "png"))
    write_text_atomic(json_path, json.dumps(tables, indent=2, allow_nan=False) + "\n")
    write_text_atomic(csv_path, rows_csv(rows))
    write_text_atomic(md_path, markdown(tables, png_path.name))
    fig = heatmap_figure(tables)
    with atomic_path(png_path, suffix=".png") as temporary:
        fig.savefig(temporary, format="png", metadata={"Software": None})
    return [json_path, csv_path, md_path, png_path]


# --------------------------------------------------------------------------------------------
# The sweep


@dataclass
class SweepSummary:
    """What :func:`run_sweep` did."""

    out: Path
    cells_total: int
    cells_skipped: int
    cells_run: int
    outputs: list[Path]
    cell_seconds: list[float] = field(default_factory=list)
    """Train + evaluate seconds of every cell run by this invocation."""
    wall_seconds: float = 0.0
    summary: dict[str, Any] = field(default_factory=dict)


OnPlan = Callable[[int, int], None]
OnCell = Callable[[Cell, Mapping[str, Any]], None]


def teacher_identity(spec: str) -> dict[str, Any]:
    """The teacher's entry of the manifest (:func:`conbots_cli.learners.training.teacher_identity`)."""
    from conbots_cli.learners.training import teacher_identity as identity_of

    return identity_of(spec)


def run_sweep(
    out: str | Path,
    config: RobustnessConfig,
    executor: Executor,
    *,
    force: bool = False,
    on_plan: OnPlan | None = None,
    on_cell: OnCell | None = None,
) -> SweepSummary:
    """Run (or resume) every cell of ``config`` on ``executor`` into ``out``, then write the tables.

    Validates the tasks and the teacher first, then writes the manifest (refusing a folder of
    another config unless ``force``). ``on_plan(total, already_done)`` is called before any cell
    runs; ``on_cell(cell, data)`` after each cell's file is written (an exception from it stops the
    sweep like a kill would: finished cells are kept).
    """
    started = time.perf_counter()
    for name in dict.fromkeys([config.train_task, *config.tasks]):
        get_task(name)
    if not get_task(config.train_task).info.trainable:
        raise ConbotsError(f"train_task {config.train_task!r}: the task's plugin says learners cannot be trained on it")
    teacher = teacher_identity(config.teacher)
    config = config.resolved().model_copy(update={"teacher": teacher["spec"]})
    layout = SweepLayout(Path(out))
    manifest = prepare_folder(layout, build_manifest(config, teacher), force)
    digest = manifest["digest"]
    cells = config.cells()
    results: dict[Cell, dict[str, Any]] = {}
    for cell in cells:
        data = read_cell(layout.cell_path(cell, digest), cell, digest)
        if data is not None:
            results[cell] = data
    pending = [cell for cell in cells if cell not in results]
    if on_plan is not None:
        on_plan(len(cells), len(results))
    data_config = config.to_data()
    jobs = [CellJob(data_config, teacher["spec"], teacher["checksum"], digest, cell) for cell in pending]
    seconds: list[float] = []
    execution = {"started": now_iso(), **executor.describe(), "cells_pending": len(jobs)}
    try:
        with closing(executor.map_unordered(run_cell, jobs)) as finished:
            for index, data in finished:
                cell = jobs[index].cell
                write_json_atomic(layout.cell_path(cell, digest), data)
                results[cell] = data
                timings = data.get("timings", {})
                seconds.append(float(timings.get("train_seconds", 0.0)) + float(timings.get("evaluate_seconds", 0.0)))
                if on_cell is not None:
                    on_cell(cell, data)
    finally:
        execution.update({"finished": now_iso(), "cells_run": len(seconds), "cell_seconds": seconds})
        manifest["executions"] = [*manifest.get("executions", []), execution]
        sweep_folder(layout).write_manifest(manifest)
    rows = build_rows(config, results)
    tables = tables_data(config, manifest, rows)
    outputs = write_tables(layout, tables, rows) + write_scores(layout, config, results)
    return SweepSummary(
        layout.root, len(cells), len(cells) - len(pending), len(seconds), outputs, seconds,
        time.perf_counter() - started, tables["summary"],
    )


# --------------------------------------------------------------------------------------------
# For conbots report


def load_tables(folder: str | Path) -> dict[str, Any]:
    """The ``robustness.json`` of a robustness folder (or the file itself); one-line errors."""
    path = Path(folder)
    if path.is_dir():
        path = path / f"{OUTPUT_STEM}.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConbotsError(f"{path}: not found (run conbots robustness to completion first)") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ConbotsError(f"{path}: unreadable ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != TABLES_FORMAT:
        raise ConbotsError(f"{path}: not a conbots robustness table (field 'format' is not {TABLES_FORMAT!r})")
    return data


def report_section(folder: str | Path, image_dir: str | Path | None = None, heading: str = "##") -> str:
    """The robustness section of a report, as Markdown: the tables, the summaries beside the
    paper's, and the heat map (copied into ``image_dir`` when given, else linked where it is)."""
    path = Path(folder)
    tables = load_tables(path)
    png = (path if path.is_dir() else path.parent) / f"{OUTPUT_STEM}.png"
    figure: str | None = None
    if png.is_file():
        if image_dir is not None:
            target = Path(image_dir) / png.name
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(png, target)
            figure = png.name
        else:
            figure = str(png)
    return markdown(tables, figure, heading)


__all__ = [
    "CELL_FORMAT",
    "FORMAT",
    "Cell",
    "CellJob",
    "DEFINITIONS",
    "GRID_NOISE_TYPES",
    "RobustnessConfig",
    "Row",
    "SweepLayout",
    "SweepSummary",
    "build_rows",
    "cell_seeds",
    "config_digest",
    "heatmap_figure",
    "identity",
    "load_tables",
    "markdown",
    "paper_reference",
    "report_section",
    "rows_csv",
    "run_cell",
    "run_sweep",
    "score_policies",
    "setting_seed",
    "summarize",
    "tables_data",
    "write_scores",
    "write_tables",
]
