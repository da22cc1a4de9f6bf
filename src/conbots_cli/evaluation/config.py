"""The config of ``conbots evaluate``: which tasks, views, episodes, noise and seed score a run.

A config file (``--config``, TOML, YAML or JSON) and ``--set KEY=VALUE`` pairs fill it; the command's
flags win over both (:mod:`conbots_cli.cli.overrides`). Every field is optional and defaults to what
``conbots evaluate RUN`` does without flags: the run's training task, all three views, each task's
evaluation size, the run's own noise and evaluation seed 0. ``examples/configs/evaluate.toml`` is a
commented example.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BeforeValidator, Field, field_validator

from conbots_cli.board.config import NoiseName, TaskOptions
from conbots_cli.errors import ConbotsError
from conbots_cli.evaluation.views import parse_views
from conbots_cli.runtime.config import Seed, StrictModel


def parse_units(value: Any) -> tuple[int, ...] | None:
    """Game units from a comma list (``"4,5"``), one number or a list: sorted, distinct, each a
    whole number ≥ 0; ``None``/empty: every unit. ``ValueError`` names the value that is not one."""
    if value is None:
        return None
    parts = value.split(",") if isinstance(value, str) else value if isinstance(value, (list, tuple)) else [value]
    units = set()
    for part in parts:
        text = str(part).strip()
        if not text:
            continue
        try:
            unit = int(text)
        except ValueError:
            raise ValueError("expected game units: whole numbers >= 0, a comma list") from None
        if isinstance(part, float) and part != unit or unit < 0:
            raise ValueError("expected game units: whole numbers >= 0, a comma list")
        units.add(unit)
    return tuple(sorted(units)) or None


GameUnits = Annotated[tuple[int, ...] | None, BeforeValidator(parse_units)]
"""Game units whose snapshots are scored: ``"4,5"`` (as ``--score-units`` takes), a number or a
list → sorted distinct units ≥ 0; ``None`` (every snapshot)."""


class EvaluationNoise(StrictModel):
    """The learner's visual noise while evaluated; a field left out keeps the run's."""

    kind: NoiseName | None = Field(None, description="normal, uniform, uniform-redraw or none (default: the run's)")
    level: float | None = Field(None, ge=0, description="board units: normal SD, uniform radius (default: the kind's)")


class EvaluateConfig(StrictModel):
    """One ``conbots evaluate`` of a run (every field optional)."""

    tasks: tuple[str, ...] = Field((), description="tasks to evaluate on (default: the run's training task)")
    views: tuple[str, ...] = Field((), description="skill-alone, with-demonstration, under-guidance (default: all three)")
    episodes: int | dict[str, int] | None = Field(
        None, description="episodes per task: one count for every task, or a table per task (default: each task's set)"
    )
    units: GameUnits = Field(None, description="game units whose snapshots are scored (default: every snapshot of the run)")
    noise: EvaluationNoise = Field(default_factory=EvaluationNoise)
    seed: Seed = Field(0, description="evaluation seed: the episode set and its noise")
    teacher: str | None = Field(None, description="the run's teacher file, if it moved (its checksum must match)")
    task_options: TaskOptions = Field(default_factory=dict, description="options per task for its episodes hook")

    @field_validator("tasks", mode="before")
    @classmethod
    def _task_list(cls, value: Any) -> Any:
        """``"fc,wesl"`` (a comma list, as ``--task`` takes) → ``("fc", "wesl")``."""
        if isinstance(value, str):
            return tuple(part.strip().lower() for part in value.split(",") if part.strip())
        return value

    @field_validator("views", mode="before")
    @classmethod
    def _known_views(cls, value: Any) -> Any:
        """Views by name (a comma list or a list), in the project's view order; unknown names refused."""
        names = [value] if isinstance(value, str) else list(value or ())
        try:
            chosen = parse_views([str(name) for name in names]) if names else ()
        except ConbotsError as exc:
            raise ValueError(str(exc)) from None
        return tuple(view.name for view in chosen)

    @field_validator("episodes")
    @classmethod
    def _positive_counts(cls, value: int | dict[str, int] | None) -> int | dict[str, int] | None:
        counts = value.values() if isinstance(value, dict) else ([] if value is None else [value])
        if any(count < 1 for count in counts):
            raise ValueError("expected whole numbers >= 1")
        if isinstance(value, dict):
            return {str(name).strip().lower(): count for name, count in value.items()}
        return value


__all__ = ["EvaluateConfig", "EvaluationNoise", "GameUnits", "parse_units"]
