"""The pipeline's bookkeeping: progress callbacks, the result, the folder and its stage stamps.

A stage is skipped when its stamp (``OUT/stages/<stage>.json``, :class:`RunFolder` stamps) is
complete, holds the stage's *key* (the SHA-256 of the stage's part of the config and of its inputs'
checksums) and the files it recorded are intact.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from conbots_cli.experiments.reproduce.config import ReproduceConfig
from conbots_cli.runtime.run_folder import FolderMessages, RunFolder

STAGES: tuple[str, ...] = ("recordings", "expert", "teacher", "learners", "evaluate", "report")
STAMP_FORMAT = "conbots.reproduce-stage/1"
REPRODUCE_FORMAT = "conbots.reproduce/1"
STAGES_DIR = "stages"
OWNED: tuple[str, ...] = ("recordings", "expert", "teacher", "run", "report", STAGES_DIR)
"""The folders a pipeline writes inside ``OUT`` (besides ``reproduce.json``)."""


def pipeline_folder(out: Path) -> RunFolder:
    """The pipeline's :class:`RunFolder`: ``reproduce.json`` is its manifest, ``stages/`` its stamps."""
    return RunFolder(out, REPRODUCE_FORMAT, OWNED, manifest_file="reproduce.json", messages=FolderMessages(label="--out"))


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


@dataclass
class Pipeline:
    """What every stage function receives: the config, the folder, the options and the UI."""

    config: ReproduceConfig
    out: Path
    workers: int
    force: bool
    ui: PipelineUI
    result: PipelineResult = field(init=False)

    def __post_init__(self) -> None:
        self.result = PipelineResult(self.out, self.config)
        self.folder = pipeline_folder(self.out)

    def note(self, text: str) -> None:
        self.result.notes.append(text)
        self.ui.note(text)

    def read_stamp(self, stage: str) -> dict[str, Any] | None:
        """The stamp of ``stage``, ``None`` when missing or unreadable."""
        return self.folder.read_stamp(stage, STAMP_FORMAT)

    def finished(self, stage: str, key: str) -> dict[str, Any] | None:
        """The stamp if ``stage`` is complete with ``key`` and its files are intact (never with ``force``)."""
        return None if self.force else self.folder.finished_stamp(stage, STAMP_FORMAT, key)

    def stamp(self, stage: str, key: str, config: Any, inputs: Mapping[str, Any], *, complete: bool,
              outputs: Mapping[str, Any] | None = None, seconds: float | None = None) -> None:
        """Write the stamp of ``stage`` (atomically)."""
        self.folder.write_stamp(stage, {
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

    def file_entry(self, path: Path) -> dict[str, str]:
        """``{"file": relative path, "sha256": …}`` of an output, for a stamp."""
        return self.folder.file_entry(path)


class Stage:
    """Bookkeeping of one stage: timing, status and UI calls."""

    def __init__(self, pipeline: Pipeline, name: str, description: str) -> None:
        self.p, self.name, self.description = pipeline, name, description
        self.index = STAGES.index(name) + 1
        self.start = time.perf_counter()
        pipeline.ui.stage_start(self.index, name, description)

    @property
    def seconds(self) -> float:
        return time.perf_counter() - self.start

    def skip(self, reason: str) -> None:
        self.p.result.status[self.name] = "skipped"
        self.p.result.seconds[self.name] = self.seconds
        self.p.ui.stage_skip(self.index, self.name, reason)

    def finish(self, summary: str) -> float:
        seconds = self.seconds
        self.p.result.status[self.name] = "done"
        self.p.result.seconds[self.name] = seconds
        self.p.ui.stage_done(self.index, self.name, seconds, summary)
        return seconds


__all__ = ["Pipeline", "PipelineResult", "PipelineUI", "STAGES", "Stage", "pipeline_folder"]
