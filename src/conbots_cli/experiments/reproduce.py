"""``conbots reproduce``: the whole protocol in one command, stage by stage, resumable.

Stages (each a call of another module's stage function) and where they write inside ``OUT``::

    1 recordings  simulated human pairs (conbots_cli.data.simulate)     OUT/recordings/recordings.parquet
                  or the user's file (--recordings), used in place
    2 expert      record-import: expert dataset per modality        OUT/expert/ (manifest.json, expert_<M>.npz)
                  or a published archive's demonstrations (--archive, conbots_cli.data.sax)
    3 teacher     GAIL (conbots_cli.teachers.gail.train_teacher) + its card  OUT/teacher/ (teacher/, snapshots/, teacher-card.json)
    4 learners    A2C learners connected / alone (conbots_cli.learners.training) OUT/run/ (manifest.json, learners/)
    5 evaluate    every snapshot on FC and WESL (conbots_cli.evaluation.evaluate) OUT/run/scores.parquet, paths/
    6 report      H1–H4, tables, figures (conbots_cli.reporting.report)       OUT/report/

Resuming and reuse
------------------
Every stage writes a stamp ``OUT/stages/<stage>.json`` holding its *key*: the SHA-256 of the
stage's part of the config and of its inputs' checksums (the previous stage's outputs). A stage is
skipped when its stamp is complete, its key matches and its outputs are still there; so changing a
setting redoes that stage and — through the checksums — everything after it, and nothing before.
A stage that was interrupted resumes where its own module allows it (GAIL from its last snapshot,
learners from their last finished game unit, evaluation from its finished parts). ``force`` redoes
every stage from scratch.

Presets
-------
:data:`PRESETS` holds ``quick`` (a ≈ 10 minute end-to-end run on a 2-core machine) and ``paper``
(the paper's protocol); ``examples/quick.toml`` and ``examples/paper.toml`` are the same configs
as files (a test checks that they agree). ``--config FILE`` runs a custom one.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, field_validator, model_validator

from conbots_cli.board.config import Modality, NoiseConfig, Offset
from conbots_cli.runtime.config import StrictModel, build_config
from conbots_cli.errors import ConbotsError
from conbots_cli.teachers.gail import GailConfig
from conbots_cli.runtime.io import sha256_file, write_json_atomic
from conbots_cli.runtime.run_folder import FolderMessages, RunFolder, digest
from conbots_cli.learners.training import A2CConfig

STAGES: tuple[str, ...] = ("recordings", "expert", "teacher", "learners", "evaluate", "report")
STAMP_FORMAT = "conbots.reproduce-stage/1"
STAGES_DIR = "stages"
CARD_FILE = "teacher-card.json"

__all__ = [
    "PRESETS",
    "PipelineResult",
    "PipelineUI",
    "ReproduceConfig",
    "STAGES",
    "load_config",
    "preset_config",
    "run_pipeline",
]


# --------------------------------------------------------------------------------------------
# Config


class RecordingsConfig(StrictModel):
    """Where the human teacher–learner recordings come from."""

    source: Literal["simulate", "file", "archive"] = Field(
        "simulate", description="simulate (the embedded synthetic pairs), file (a CSV/Parquet recording) or archive (a published .zip)"
    )
    path: str | None = Field(None, description="the recording file or the archive (source file / archive)")
    pairs: int = Field(4, ge=1, description="simulate: teacher–learner pairs")
    trials_per_modality: int = Field(5, ge=1, description="simulate: trials per pair and modality")
    seed: int = Field(0, ge=0, description="simulate: seed")

    @model_validator(mode="after")
    def _path_given(self) -> RecordingsConfig:
        if self.source != "simulate" and not self.path:
            raise ValueError(f"recordings.source = {self.source!r} needs recordings.path")
        return self


class TeacherStageConfig(StrictModel):
    """The virtual teacher: GAIL on the expert data (``oracle``: the ideal tracker, for tests)."""

    kind: Literal["gail", "oracle"] = "gail"
    timesteps: int = Field(300_000, ge=1, description="GAIL environment steps in total")
    snapshots: int = Field(10, ge=1, description="teacher versions saved (the paper's ten)")
    seed: int = Field(0, ge=0)
    eval_episodes: int = Field(4, ge=1, description="FC episodes of the tracking metric per iteration")
    gail: GailConfig = Field(default_factory=GailConfig)
    card: bool = Field(True, description="write the teacher's quality card (tracking, discriminator AUC)")
    card_episodes: int = Field(10, ge=1)
    card_discriminator_steps: int = Field(2000, ge=1)


class LearnersStageConfig(StrictModel):
    """The A2C learners (``conbots train-learner``), in both conditions."""

    learners: int = Field(10, ge=1, description="learners (seeds) per condition")
    units: int = Field(10, ge=1, description="game units")
    steps_per_unit: int = Field(1500, ge=1)
    seed: int = Field(0, ge=0)
    noise: NoiseConfig = Field(default_factory=NoiseConfig)
    step_scale: float = Field(1.0, gt=0)
    offset: Offset = "constant"
    paired_seeds: bool = True
    a2c: A2CConfig = Field(default_factory=A2CConfig)


class EvaluationStageConfig(StrictModel):
    """``conbots evaluate`` on each task."""

    tasks: tuple[str, ...] = ("fc", "wesl")
    episodes: int | None = Field(None, ge=1, description="episodes per task (default: each task's full set, FC 50, WESL 26)")
    seed: int = Field(0, ge=0)

    @field_validator("tasks")
    @classmethod
    def _some_task(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        if not value:
            raise ValueError("expected at least one task")
        return tuple(dict.fromkeys(name.lower() for name in value))


class ReportStageConfig(StrictModel):
    """``conbots report`` options."""

    equal_var: bool = False
    outliers: Literal["none", "tukey"] = "none"


class ReproduceConfig(StrictModel):
    """One ``conbots reproduce`` pipeline (a config file's top level)."""

    name: str = "custom"
    description: str = ""
    modality: Modality = Field("LH", description="HH, LL, HL or LH (first letter: on the teacher); the paper's main one is LH")
    recordings: RecordingsConfig = Field(default_factory=RecordingsConfig)
    teacher: TeacherStageConfig = Field(default_factory=TeacherStageConfig)
    learners: LearnersStageConfig = Field(default_factory=LearnersStageConfig)
    evaluation: EvaluationStageConfig = Field(default_factory=EvaluationStageConfig)
    report: ReportStageConfig = Field(default_factory=ReportStageConfig)


#: The presets, as config data (``examples/<name>.toml`` hold the same).
PRESETS: dict[str, dict[str, Any]] = {
    "quick": {
        "name": "quick",
        "description": (
            "A small end-to-end run (about 10 minutes on 2 cores): simulated recordings, a short GAIL "
            "teacher (behaviour-cloning warm start), 6 learners per condition, 6 game units of 1500 steps, full FC "
            "and WESL evaluation sets."
        ),
        "modality": "LH",
        "recordings": {"source": "simulate", "pairs": 4, "trials_per_modality": 5, "seed": 0},
        "teacher": {"kind": "gail", "timesteps": 92_160, "snapshots": 5, "seed": 0, "eval_episodes": 2,
                    "card_episodes": 10, "card_discriminator_steps": 1000, "gail": {"bc_epochs": 50}},
        "learners": {"learners": 6, "units": 6, "steps_per_unit": 1500, "seed": 0},
        "evaluation": {"tasks": ["fc", "wesl"], "seed": 0},
        "report": {"equal_var": False, "outliers": "none"},
    },
    "paper": {
        "name": "paper",
        "description": (
            "The paper's protocol: LH, a GAIL teacher with the archives' hyper-parameters (300k steps, 10 "
            "snapshots; behaviour-cloning warm start), 10 learners per condition, 10 game units of 1500 steps "
            "(the paper's H3 means imply 10 units), 50 FC and 26 WESL evaluation episodes per unit."
        ),
        "modality": "LH",
        "recordings": {"source": "simulate", "pairs": 10, "trials_per_modality": 10, "seed": 0},
        "teacher": {"kind": "gail", "timesteps": 300_000, "snapshots": 10, "seed": 0, "eval_episodes": 4,
                    "card_episodes": 10, "card_discriminator_steps": 2000, "gail": {"bc_epochs": 50}},
        "learners": {"learners": 10, "units": 10, "steps_per_unit": 1500, "seed": 0},
        "evaluation": {"tasks": ["fc", "wesl"], "seed": 0},
        "report": {"equal_var": False, "outliers": "none"},
    },
}


def preset_config(name: str) -> ReproduceConfig:
    """The validated preset ``name``."""
    if name not in PRESETS:
        raise ConbotsError(f"--preset {name!r}: expected one of {', '.join(PRESETS)}")
    return ReproduceConfig.model_validate(PRESETS[name])


def load_config(
    preset: str | None = None,
    path: str | Path | None = None,
    *,
    recordings: str | Path | None = None,
    archive: str | Path | None = None,
) -> ReproduceConfig:
    """The pipeline config: a preset or a file (not both), with ``--recordings`` / ``--archive``
    overriding the recordings source."""
    if preset is not None and path is not None:
        raise ConbotsError("give --preset or --config, not both")
    if recordings is not None and archive is not None:
        raise ConbotsError("give --recordings or --archive, not both")
    overrides: dict[str, Any] = {}
    if recordings is not None:
        overrides = {"recordings.source": "file", "recordings.path": str(recordings)}
    if archive is not None:
        overrides = {"recordings.source": "archive", "recordings.path": str(archive)}
    if path is not None:
        return build_config(ReproduceConfig, path, **overrides)
    base = PRESETS[preset or "quick"] if (preset or "quick") in PRESETS else None
    if base is None:
        raise ConbotsError(f"--preset {preset!r}: expected one of {', '.join(PRESETS)}")
    data = json.loads(json.dumps(base))
    for key, value in overrides.items():
        section, leaf = key.split(".")
        data[section][leaf] = value
    try:
        return ReproduceConfig.model_validate(data)
    except Exception as exc:  # pydantic's ValidationError
        from pydantic import ValidationError

        from conbots_cli.runtime.config import describe_validation_error

        if isinstance(exc, ValidationError):
            raise ConbotsError(describe_validation_error(exc, f"preset {preset}")) from None
        raise


# --------------------------------------------------------------------------------------------
# Progress


class PipelineUI:
    """Callbacks of :func:`run_pipeline` (all no-ops here; the CLI draws them with rich)."""

    def stage_start(self, index: int, name: str, description: str) -> None:
        """Stage ``index`` (1-based) of :data:`STAGES` begins."""

    def stage_skip(self, index: int, name: str, reason: str) -> None:
        """The stage's outputs match its config and inputs: nothing to do."""

    def progress(self, total: float | None, description: str) -> None:
        """A measurable part of the current stage starts (``total`` units of work)."""

    def advance(self, amount: float = 1.0, info: str = "") -> None:
        """``amount`` units of the current part are done."""

    def stage_done(self, index: int, name: str, seconds: float, summary: str) -> None:
        """The stage finished in ``seconds``."""

    def note(self, text: str) -> None:
        """Something the user should know (a modality taken from an archive, a skipped figure…)."""


# --------------------------------------------------------------------------------------------
# Stamps


REPRODUCE_FORMAT = "conbots.reproduce/1"
OWNED: tuple[str, ...] = ("recordings", "expert", "teacher", "run", "report", STAGES_DIR)
"""The folders a pipeline writes inside ``OUT`` (besides ``reproduce.json``)."""


def pipeline_folder(out: Path) -> RunFolder:
    """The pipeline's :class:`RunFolder`: ``reproduce.json`` is its manifest, ``stages/`` its stamps."""
    return RunFolder(out, REPRODUCE_FORMAT, OWNED, manifest_file="reproduce.json", messages=FolderMessages(label="--out"))


_digest = digest


def read_stamp(out: Path, stage: str) -> dict[str, Any] | None:
    """The stamp of ``stage`` in ``out``, ``None`` when missing or unreadable."""
    return pipeline_folder(out).read_stamp(stage, STAMP_FORMAT)


def write_stamp(out: Path, stage: str, key: str, config: Any, inputs: Mapping[str, Any], *,
                complete: bool, outputs: Mapping[str, Any] | None = None, seconds: float | None = None) -> None:
    """Write the stamp of ``stage`` (atomically)."""
    pipeline_folder(out).write_stamp(stage, {
        "format": STAMP_FORMAT,
        "stage": stage,
        "key": key,
        "complete": complete,
        "config": config,
        "inputs": dict(inputs),
        "outputs": dict(outputs or {}),
        "seconds": seconds,
        "written": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    })


def _done(out: Path, stage: str, key: str) -> dict[str, Any] | None:
    """The stamp if ``stage`` is complete with ``key`` and its recorded files are intact."""
    return pipeline_folder(out).finished_stamp(stage, STAMP_FORMAT, key)


def _file_entry(out: Path, path: Path) -> dict[str, str]:
    return pipeline_folder(out).file_entry(path)


# --------------------------------------------------------------------------------------------
# The pipeline


@dataclass
class PipelineResult:
    """What :func:`run_pipeline` did: per stage ``"done"`` or ``"skipped"`` and its seconds, and
    the report's files."""

    out: Path
    config: ReproduceConfig
    status: dict[str, str] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    report: Any = None
    notes: list[str] = field(default_factory=list)


class _Stage:
    """Bookkeeping of one stage: timing, stamp and UI calls."""

    def __init__(self, pipeline: _Pipeline, name: str, description: str) -> None:
        self.p, self.name, self.description = pipeline, name, description
        self.index = STAGES.index(name) + 1
        self.start = time.perf_counter()
        pipeline.ui.stage_start(self.index, name, description)

    def skip(self, reason: str) -> None:
        self.p.result.status[self.name] = "skipped"
        self.p.result.seconds[self.name] = time.perf_counter() - self.start
        self.p.ui.stage_skip(self.index, self.name, reason)

    def finish(self, summary: str) -> float:
        seconds = time.perf_counter() - self.start
        self.p.result.status[self.name] = "done"
        self.p.result.seconds[self.name] = seconds
        self.p.ui.stage_done(self.index, self.name, seconds, summary)
        return seconds


class _Pipeline:
    def __init__(self, config: ReproduceConfig, out: Path, workers: int, force: bool, ui: PipelineUI) -> None:
        self.config, self.out, self.workers, self.force, self.ui = config, out, workers, force, ui
        self.result = PipelineResult(out, config)

    def note(self, text: str) -> None:
        self.result.notes.append(text)
        self.ui.note(text)

    # 1 ----------------------------------------------------------------------------------------
    def recordings(self) -> dict[str, Any]:
        """Returns ``{"kind": "recording" | "archive", "path": Path, "sha256": str}``."""
        rc = self.config.recordings
        stage = _Stage(self, "recordings", {"simulate": "simulated human pairs", "file": "the user's recording",
                                           "archive": "a published archive"}[rc.source])
        cfg = rc.model_dump(mode="json")
        if rc.source != "simulate":
            path = Path(str(rc.path)).expanduser()
            if not path.is_file():
                raise ConbotsError(f"recordings {path}: not found")
            kind = "archive" if rc.source == "archive" else "recording"
            sha = sha256_file(path)
            write_stamp(self.out, "recordings", _digest([cfg, sha]), cfg, {"path": str(path), "sha256": sha}, complete=True)
            stage.skip(f"using {path} in place")
            return {"kind": kind, "path": path.resolve(), "sha256": sha}
        key = _digest(cfg)
        target = self.out / "recordings" / "recordings.parquet"
        stamp = None if self.force else _done(self.out, "recordings", key)
        if stamp is not None:
            stage.skip("simulated recordings already there")
        else:
            from conbots_cli.data.simulate import write_simulated_recording

            info = write_simulated_recording(target, rc.pairs, rc.trials_per_modality, rc.seed)
            write_stamp(self.out, "recordings", key, cfg, {}, complete=True,
                        outputs={"recording": _file_entry(self.out, target)}, seconds=time.perf_counter() - stage.start)
            stage.finish(f"{info['trials']} synthetic trials ({rc.pairs} pairs) → {target}")
        return {"kind": "recording", "path": target, "sha256": sha256_file(target)}

    # 2 ----------------------------------------------------------------------------------------
    def expert(self, source: Mapping[str, Any]) -> dict[str, Any]:
        """Returns ``{"path": expert .npz, "sha256": …, "modality": …}``."""
        stage = _Stage(self, "expert", "expert dataset (record-import)")
        directory = self.out / "expert"
        cfg = {"source_kind": source["kind"], "modality": self.config.modality}
        key = _digest([cfg, source["sha256"]])
        stamp = None if self.force else _done(self.out, "expert", key)
        if stamp is not None:
            stage.skip("expert dataset already there")
            entry = stamp["outputs"]["expert"]
            modality = stamp["outputs"]["modality"]
            path = self.out / entry["file"]
        else:
            if source["kind"] == "archive":
                from conbots_cli.data.sax import import_archive

                result = import_archive(source["path"], directory, command={"by": "reproduce"}, with_teacher=False)
            else:
                from conbots_cli.data.recordings import import_recording

                result = import_recording(source["path"], directory, command={"by": "reproduce"})
            available = sorted(result.datasets)
            modality = self.config.modality
            if source["kind"] == "archive" and modality not in result.datasets:
                self.note(f"the archive holds {', '.join(available)} demonstrations: the pipeline uses modality "
                          f"{available[0]} instead of {modality}")
                modality = available[0]
            if modality not in result.datasets:
                raise ConbotsError(f"recordings {source['path']}: no {modality} trials (found {', '.join(available) or 'none'})")
            from conbots_cli.data.recordings import dataset_file_name

            path = directory / dataset_file_name(modality)
            dataset = result.datasets[modality]
            write_stamp(self.out, "expert", key, cfg, {"source_sha256": source["sha256"]}, complete=True,
                        outputs={"expert": _file_entry(self.out, path), "modality": modality},
                        seconds=time.perf_counter() - stage.start)
            stage.finish(f"{modality}: {dataset.n_trajectories} trajectories, {dataset.n_transitions} transitions "
                         f"({', '.join(available)} imported) → {directory}")
        return {"path": path, "sha256": sha256_file(path), "modality": modality}

    # 3 ----------------------------------------------------------------------------------------
    def teacher(self, expert: Mapping[str, Any]) -> dict[str, Any]:
        """Returns ``{"spec": teacher spec, "checksum": …}``."""
        tc = self.config.teacher
        stage = _Stage(self, "teacher", "GAIL teacher" if tc.kind == "gail" else "oracle teacher")
        if tc.kind == "oracle":
            stage.skip("oracle teacher: nothing to train")
            return {"spec": "oracle", "checksum": "oracle"}
        from conbots_cli.teachers.gail import TeacherTrainingConfig, train_teacher
        from conbots_cli.teachers.policies import teacher_checksum

        directory = self.out / "teacher"
        cfg = tc.model_dump(mode="json")
        key = _digest([cfg, expert["modality"], expert["sha256"]])
        stamp = None if self.force else _done(self.out, "teacher", key)
        teacher_dir = directory / "teacher"
        if stamp is not None:
            stage.skip("teacher already trained")
            return {"spec": str(teacher_dir.resolve()), "checksum": stamp["outputs"]["checksum"]}
        previous = read_stamp(self.out, "teacher")
        resume = bool(previous and previous.get("key") == key and not self.force and (directory / "manifest.json").is_file())
        run = TeacherTrainingConfig.model_validate({
            "env": {"coupling": {"modality": expert["modality"]}},
            "gail": tc.gail.model_dump(mode="json"),
            "timesteps": tc.timesteps, "snapshots": tc.snapshots, "seed": tc.seed, "eval_episodes": tc.eval_episodes,
        })
        write_stamp(self.out, "teacher", key, cfg, {"expert_sha256": expert["sha256"]}, complete=False)
        from conbots_cli.data.expert import load_expert_dataset
        from conbots_cli.teachers.quality import tracking_quality

        dataset = load_expert_dataset(expert["path"])
        self.ui.progress(run.iterations, f"GAIL iterations ({run.gail.timesteps_per_iteration} steps each)")

        def on_iteration(metrics: dict[str, Any]) -> None:
            self.ui.advance(1, f"tracking {metrics.get('tracking_similarity', float('nan')):.3f}")

        import torch

        threads = torch.get_num_threads()
        torch.set_num_threads(1)
        try:
            result = train_teacher(
                run, dataset, directory, data_checksum=expert["sha256"], data_source=dataset.source,
                resume=resume, force=not resume,
                metric_fn=lambda teacher: tracking_quality(teacher, run.eval_episodes, run.env),
                on_iteration=on_iteration,
            )
            summary = f"{len(result.metrics)} iterations"
            if result.metrics:
                summary += f", last tracking similarity {result.metrics[-1].get('tracking_similarity', float('nan')):.3f}"
            if tc.card:
                from conbots_cli.teachers.quality import teacher_summary
                from conbots_cli.teachers.policies import load_teacher

                self.ui.progress(None, "teacher card (tracking, discriminator AUC)")
                card = teacher_summary(load_teacher(teacher_dir), expert=dataset, env=run.env,
                                       episodes=tc.card_episodes, discriminator_steps=tc.card_discriminator_steps)
                write_json_atomic(directory / CARD_FILE, card)
        finally:
            torch.set_num_threads(threads)
        checksum = teacher_checksum(str(teacher_dir))
        write_stamp(self.out, "teacher", key, cfg, {"expert_sha256": expert["sha256"]}, complete=True,
                    outputs={"checksum": checksum, "card": _file_entry(self.out, teacher_dir / "teacher.json")},
                    seconds=time.perf_counter() - stage.start)
        stage.finish(summary + f" → {teacher_dir}")
        return {"spec": str(teacher_dir.resolve()), "checksum": checksum}

    # 4 ----------------------------------------------------------------------------------------
    def learner_config(self, teacher: Mapping[str, Any], modality: str) -> Any:
        from conbots_cli.learners.training import LearnerRunConfig

        lc = self.config.learners
        return LearnerRunConfig.model_validate({
            "env": {"task": "fc", "coupling": {"modality": modality}, "noise": lc.noise.model_dump(mode="json"),
                    "step_scale": lc.step_scale, "offset": lc.offset},
            "teacher": teacher["spec"], "learners": lc.learners, "units": lc.units,
            "steps_per_unit": lc.steps_per_unit, "seed": lc.seed, "paired_seeds": lc.paired_seeds,
            "a2c": lc.a2c.model_dump(mode="json"),
        })

    def learners(self, teacher: Mapping[str, Any], modality: str) -> str:
        """Returns the stage key (an input of the evaluation)."""
        from conbots_cli.runtime import runs
        from conbots_cli.learners.training import train_run

        stage = _Stage(self, "learners", "A2C learners, connected and alone")
        config = self.learner_config(teacher, modality)
        data = config.to_data()
        identity = runs.identity(data)
        key = _digest([data, teacher["checksum"]])
        run_dir = self.out / "run"
        if not self.force and _done(self.out, "learners", key) is not None and (run_dir / "manifest.json").is_file():
            stage.skip("every learner snapshot already there")
            return key
        previous = read_stamp(self.out, "learners")
        same_experiment = bool(previous and _digest([previous.get("config", {}).get("identity"), previous.get("inputs", {}).get("teacher_checksum")])
                               == _digest([identity, teacher["checksum"]]))
        force = self.force or (run_dir.exists() and not same_experiment)
        stamp_config = {"run": data, "identity": identity}
        write_stamp(self.out, "learners", key, stamp_config, {"teacher_checksum": teacher["checksum"]}, complete=False)

        def on_plan(work: list[Any]) -> None:
            self.ui.progress(sum(w.pending_units for w in work), "game units (learner × condition × unit)")

        def on_event(event: Any) -> None:
            if event.kind == "unit_done":
                self.ui.advance(1, f"learner {event.learner} {event.condition} unit {event.unit}")

        summary = train_run(run_dir, config, workers=self.workers, force=force, on_event=on_event, on_plan=on_plan)
        for text in summary.notes:
            self.note(text)
        write_stamp(self.out, "learners", key, stamp_config, {"teacher_checksum": teacher["checksum"]}, complete=True,
                    outputs={"manifest": {"file": "run/manifest.json"}}, seconds=time.perf_counter() - stage.start)
        stage.finish(f"{summary.units_trained} game units trained, {summary.units_skipped} already there → {run_dir}")
        return key

    # 5 ----------------------------------------------------------------------------------------
    def evaluate(self, learners_key: str) -> str:
        from conbots_cli.evaluation.evaluate import evaluate_run

        ec = self.config.evaluation
        stage = _Stage(self, "evaluate", f"evaluation on {', '.join(t.upper() for t in ec.tasks)}")
        cfg = ec.model_dump(mode="json")
        key = _digest([cfg, learners_key])
        run_dir = self.out / "run"
        stamp = None if self.force else _done(self.out, "evaluate", key)
        if stamp is not None:
            stage.skip("scores table already there")
            return stamp["outputs"]["scores"]["sha256"]
        previous = read_stamp(self.out, "evaluate")
        same_settings = bool(previous and previous.get("config") == cfg)
        force = self.force or ((run_dir / "evaluations").exists() and not same_settings)
        write_stamp(self.out, "evaluate", key, cfg, {"learners_key": learners_key}, complete=False)

        def on_plan(total: int) -> None:
            self.ui.progress(total, "snapshot × task evaluations")

        def on_event(event: Any) -> None:
            if event.kind == "eval_done":
                self.ui.advance(event.value, f"learner {event.learner} {event.condition} {event.text}")

        summary = evaluate_run(run_dir, list(ec.tasks), episodes=ec.episodes, seed=ec.seed, workers=self.workers,
                               force=force, on_event=on_event, on_plan=on_plan)
        scores = _file_entry(self.out, run_dir / "scores.parquet")
        write_stamp(self.out, "evaluate", key, cfg, {"learners_key": learners_key}, complete=True,
                    outputs={"scores": scores}, seconds=time.perf_counter() - stage.start)
        stage.finish(f"{summary.evaluated} snapshot evaluations, {summary.skipped} already there → {run_dir / 'scores.parquet'}")
        return scores["sha256"]

    # 6 ----------------------------------------------------------------------------------------
    def report(self, scores_sha: str, teacher: Mapping[str, Any]) -> Any:
        from conbots_cli.reporting.report import build_report

        rc = self.config.report
        stage = _Stage(self, "report", "report (H1–H4, tables, figures)")
        cfg = rc.model_dump(mode="json")
        card = self.out / "teacher" / CARD_FILE
        card_sha = sha256_file(card) if card.is_file() else None
        key = _digest([cfg, scores_sha, card_sha, _report_code_version()])
        out_dir = self.out / "report"
        stamp = None if self.force else _done(self.out, "report", key)
        if stamp is not None:
            stage.skip("report already written for these scores")
            return None
        self.ui.progress(None, "statistics and figures")
        result = build_report(self.out / "run", out_dir, equal_var=rc.equal_var, outliers=rc.outliers,
                              teacher_card=card if card.is_file() else None,
                              title=f"conbots reproduce: {self.config.name} ({self.out.name})",
                              notes=self.result.notes,
                              progress=lambda text: self.ui.advance(0, text))
        outputs = {name: _file_entry(self.out, path) for name, path in
                   (("markdown", result.markdown), ("html", result.html), ("json", result.json))}
        write_stamp(self.out, "report", key, cfg, {"scores_sha256": scores_sha}, complete=True, outputs=outputs,
                    seconds=time.perf_counter() - stage.start)
        stage.finish(f"{result.markdown}, {result.html}, {len(result.figures)} figures")
        return result


def _report_code_version() -> str:
    """The conbots version: a new release re-renders a report even for the same scores."""
    from conbots_cli import __version__

    return str(__version__)


def run_pipeline(
    config: ReproduceConfig,
    out: str | Path,
    *,
    workers: int = 1,
    force: bool = False,
    ui: PipelineUI | None = None,
    on_stage: Callable[[str], None] | None = None,
) -> PipelineResult:
    """Run (or resume) every stage of ``config`` into ``out``; see the module docstring.

    ``workers`` processes train and evaluate the learners (results do not depend on it);
    ``force`` redoes every stage. ``on_stage(name)`` is called after each stage (for tests).
    Writes ``OUT/reproduce.json`` (the validated config) first.
    """
    if workers < 1:
        raise ConbotsError(f"--workers {workers}: expected a whole number >= 1")
    out = Path(out)
    folder = pipeline_folder(out)
    if out.exists() and not out.is_dir():
        raise ConbotsError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    from conbots_cli.tasks import get_task

    for task in config.evaluation.tasks:
        get_task(task)  # an unknown task fails before any work
    folder.write_manifest({"format": REPRODUCE_FORMAT, "config": config.model_dump(mode="json")})
    pipeline = _Pipeline(config, out, workers, force, ui or PipelineUI())
    tick = on_stage or (lambda name: None)
    source = pipeline.recordings()
    tick("recordings")
    expert = pipeline.expert(source)
    tick("expert")
    teacher = pipeline.teacher(expert)
    tick("teacher")
    learners_key = pipeline.learners(teacher, expert["modality"])
    tick("learners")
    scores_sha = pipeline.evaluate(learners_key)
    tick("evaluate")
    pipeline.result.report = pipeline.report(scores_sha, teacher)
    tick("report")
    return pipeline.result
