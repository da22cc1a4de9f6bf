"""The ``conbots evaluate`` flags that repeat a run's recorded evaluations.

Every evaluation folder records its settings (``RUN/evaluations/<task>-<key>/settings.json``:
task, view, episodes, evaluation seed, noise, task options). A command that adds what a report
lacks (the snapshots of units not scored yet) must ask for the same settings, or ``evaluate``
refuses it (``… was created with different settings``). :func:`repeat_flags` rebuilds those flags,
leaving out what is already the default (the run's training task, all three views, each task's
own episode count, seed 0, the run's noise, the run's task options).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from conbots_cli.errors import ConbotsError
from conbots_cli.evaluation.episodes import EvaluationSettings
from conbots_cli.evaluation.scores import SETTINGS_FILE
from conbots_cli.evaluation.views import VIEWS


def recorded_settings(run_dir: str | Path) -> list[EvaluationSettings]:
    """The settings of every evaluation of the run at ``run_dir`` (unreadable or invalid ones left
    out), in folder order."""
    folder = Path(run_dir) / "evaluations"
    found = []
    for path in sorted(folder.glob(f"*/{SETTINGS_FILE}")) if folder.is_dir() else []:
        try:
            found.append(EvaluationSettings.model_validate(json.loads(path.read_text(encoding="utf-8"))["settings"]))
        except (OSError, ValueError, KeyError, TypeError):  # pydantic's ValidationError is a ValueError
            continue
    return found


def _evaluation_size(task: str) -> int | None:
    """The task's own episode count (``None`` for a task whose plugin is not installed)."""
    from conbots_cli.tasks import get_task

    try:
        return get_task(task).info.evaluation_size
    except ConbotsError:
        return None


def repeat_flags(run_dir: str | Path, manifest: Mapping[str, Any]) -> list[str]:
    """The ``conbots evaluate`` flags (a list of words) whose evaluations are the run's recorded ones
    (module docstring); ``[]`` when the defaults give them or nothing is recorded."""
    recorded = recorded_settings(run_dir)
    if not recorded:
        return []
    config = manifest.get("config") if isinstance(manifest.get("config"), Mapping) else {}
    env = config.get("env", {}) if isinstance(config, Mapping) else {}
    first = {settings.task: settings for settings in reversed(recorded)}  # each task's first evaluation
    tasks = list(dict.fromkeys(settings.task for settings in recorded))
    views = [view.name for view in VIEWS if view.key in {settings.key for settings in recorded}]
    flags: list[str] = []
    if tasks != [str(env.get("task", "fc"))]:
        flags += ["--task", ",".join(tasks)]
    if len(views) < len(VIEWS):
        flags += ["--view", ",".join(views)]
    if any(first[task].episodes != _evaluation_size(task) for task in tasks):
        flags += ["--episodes", ",".join(f"{task}={first[task].episodes}" for task in tasks)]
    if recorded[0].seed:
        flags += ["--eval-seed", str(recorded[0].seed)]
    noise, run_noise = recorded[0].noise.model_dump(mode="json"), env.get("noise")
    if run_noise is not None and noise != dict(run_noise):
        flags += ["--noise", str(noise["kind"])]
        if noise["kind"] != "none" and noise.get("level") is not None:
            flags += ["--noise-level", f"{float(noise['level']):g}"]
    run_options = env.get("task_options") or {}
    for task in tasks:
        for name, value in first[task].options.items():
            if (run_options.get(task) or {}).get(name) != value:
                flags += ["--task-option", f"{task}.{name}={value}"]
    return flags


__all__ = ["recorded_settings", "repeat_flags"]
