"""``conbots reproduce``: the whole protocol in one command, stage by stage, resumable.

Stages (each a call of another module's stage function; :mod:`.stages`) and where they write
inside ``OUT``::

    1 recordings  simulated human pairs (conbots_cli.data.simulate)     OUT/recordings/recordings.parquet
                  or the user's file (--recordings), used in place
    2 expert      record-import: expert dataset per modality        OUT/expert/ (manifest.json, expert_<M>.npz)
                  or a published archive's demonstrations (--archive, conbots_cli.data.sax)
    3 teacher     a teacher algorithm, GAIL by default (conbots_cli.teachers.training.train_teacher) + its card
                                                                    OUT/teacher/ (teacher/, snapshots/, teacher-card.json)
    4 learners    learners connected / alone (conbots_cli.learners.training) OUT/run/ (manifest.json, learners/)
    5 evaluate    every snapshot on each task (conbots_cli.evaluation.run_evaluation) OUT/run/scores.parquet, paths/
    6 report      H1–H4, tables, figures (conbots_cli.reporting.report)       OUT/report/

Resuming and reuse
------------------
Every stage writes a stamp ``OUT/stages/<stage>.json`` holding its *key*: the SHA-256 of the
stage's part of the config and of its inputs' checksums (the previous stage's outputs). A stage is
skipped when its stamp is complete, its key matches and its outputs are still there; so changing a
setting redoes that stage and — through the checksums — everything after it, and nothing before.
A stage that was interrupted resumes where its own module allows it (GAIL from its last snapshot,
learners from their last finished game unit, evaluation from its finished parts). ``force`` redoes
every stage from scratch. The folder and its stamps are a :class:`~conbots_cli.runtime.run_folder.RunFolder`
(:mod:`.pipeline`).

Config and presets
------------------
:class:`ReproduceConfig` (:mod:`.config`) composes the stages' own configs. The presets ``quick``
(a ≈ 10 minute end-to-end run on a 2-core machine) and ``paper`` (the paper's protocol) are TOML
files shipped in ``conbots_cli/experiments/presets/`` (``examples/quick.toml`` and
``examples/paper.toml`` link to them); ``--config FILE`` runs a custom one.

This ``__init__`` is the package's public API (:func:`run_pipeline`, the config and its loaders,
the stage names and results); the stage configs are imported from :mod:`.config`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from conbots_cli.errors import ConbotsError
from conbots_cli.experiments.reproduce import stages
from conbots_cli.experiments.reproduce.config import ReproduceConfig, load_config, preset_config, preset_names
from conbots_cli.experiments.reproduce.pipeline import (
    REPRODUCE_FORMAT,
    STAGES,
    Pipeline,
    PipelineResult,
    PipelineUI,
    pipeline_folder,
)
from conbots_cli.experiments.reproduce.stages import CARD_FILE
from conbots_cli.tasks import get_task

PRESETS: tuple[str, ...] = preset_names()
"""The names of the shipped presets (``quick``, ``paper``)."""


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
    if out.exists() and not out.is_dir():
        raise ConbotsError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    for task in dict.fromkeys([config.learners.env.task, *config.evaluation.tasks]):
        get_task(task)  # an unknown task fails before any work
    pipeline_folder(out).write_manifest({"format": REPRODUCE_FORMAT, "config": config.model_dump(mode="json")})
    p = Pipeline(config, out, workers, force, ui or PipelineUI())
    tick = on_stage or (lambda name: None)
    source = stages.recordings(p)
    tick("recordings")
    expert = stages.expert(p, source)
    tick("expert")
    teacher = stages.teacher(p, expert)
    tick("teacher")
    learners_key = stages.learners(p, teacher, expert["modality"])
    tick("learners")
    scores_sha = stages.evaluate(p, learners_key)
    tick("evaluate")
    p.result.report = stages.report(p, scores_sha)
    tick("report")
    return p.result


__all__ = [
    "CARD_FILE",
    "PRESETS",
    "PipelineResult",
    "PipelineUI",
    "ReproduceConfig",
    "STAGES",
    "load_config",
    "preset_config",
    "run_pipeline",
]
