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

from conbots_cli.evaluation.scores import SETTINGS_FILE
from conbots_cli.evaluation.views import VIEWS


def recorded_settings(run_dir: str | Path) -> list[dict[str, Any]]:
    """The settings of every evaluation of the run at ``run_dir`` (unreadable ones left out), in folder order."""
    folder = Path(run_dir) / "evaluations"
    found = []
    for path in sorted(folder.glob(f"*/{SETTINGS_FILE}")) if folder.is_dir() else []:
        try:
            settings = json.loads(path.read_text(encoding="utf-8")).get("settings")
        except (OSError, ValueError, AttributeError):
            continue
        if isinstance(settings, dict):
            found.append(settings)
    return found


def _key(settings: Mapping[str, Any]) -> str:
    coupling = str(settings.get("coupling", "teacher"))
    return f"{coupling}-hidden" if settings.get("teacher_view") == "hidden" else coupling


def repeat_flags(run_dir: str | Path, manifest: Mapping[str, Any]) -> list[str]:
    """The ``conbots evaluate`` flags (a list of words) whose evaluations are the run's recorded ones
    (module docstring); ``[]`` when the defaults give them or nothing is recorded."""
    from conbots_cli.tasks import get_task

    recorded = recorded_settings(run_dir)
    if not recorded:
        return []
    config = manifest.get("config") if isinstance(manifest.get("config"), Mapping) else {}
    env = config.get("env", {}) if isinstance(config, Mapping) else {}
    tasks = list(dict.fromkeys(str(s["task"]) for s in recorded))
    views = [view.name for view in VIEWS if view.key in {_key(s) for s in recorded}]
    flags: list[str] = []
    if tasks != [str(env.get("task", "fc"))]:
        flags += ["--task", ",".join(tasks)]
    if len(views) < len(VIEWS):
        flags += ["--view", ",".join(views)]
    episodes = {task: next(int(s["episodes"]) for s in recorded if s["task"] == task) for task in tasks}
    sizes = {}
    for task in tasks:
        try:
            sizes[task] = get_task(task).info.evaluation_size
        except Exception:  # an uninstalled task: say its count
            sizes[task] = None
    if any(episodes[task] != sizes[task] for task in tasks):
        flags += ["--episodes", ",".join(f"{task}={count}" for task, count in episodes.items())]
    seed = int(recorded[0].get("seed", 0))
    if seed:
        flags += ["--eval-seed", str(seed)]
    noise = recorded[0].get("noise") or {}
    if isinstance(noise, Mapping) and dict(noise) != dict(env.get("noise") or noise):
        flags += ["--noise", str(noise.get("kind"))]
        if noise.get("kind") != "none" and noise.get("level") is not None:
            flags += ["--noise-level", f"{float(noise['level']):g}"]
    run_options = env.get("task_options") or {}
    for task in tasks:
        options = next(s.get("options") or {} for s in recorded if s["task"] == task)
        for name, value in options.items():
            if (run_options.get(task) or {}).get(name) != value:
                flags += ["--task-option", f"{task}.{name}={value}"]
    return flags


__all__ = ["recorded_settings", "repeat_flags"]
