"""Fixtures shared by the reporting tests."""

from __future__ import annotations

import json
from collections.abc import Collection, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pytest


def hand_made_run(
    tmp_path: Path,
    *,
    paths: bool = False,
    tasks: tuple[str, ...] = ("fc", "wesl"),
    wiggle: tuple[float, float, float] = (0.0, 0.0, 0.0),
    drop: Collection[tuple[str, int, int]] = (),
    extra: Mapping[str, Any] | None = None,
) -> Path:
    """A small run folder (``tasks``, default fc and wesl; 4 learners per condition, units 0–3, 3 episodes) whose
    per-learner means are known: base(c) + 0.05·u + 0.01·i (connected base 0.4, alone 0.2).

    Episode e adds ``wiggle[e]`` (a sum of 0 keeps the means); ``drop`` leaves out the (condition,
    learner, unit) triples it lists; ``extra`` adds constant columns (e.g. the evaluation noise).
    With ``paths``, ``RUN/paths/<task>-teacher.npz`` holds a straight path per stored episode
    (targets of 8 points), as ``conbots evaluate`` stores them.
    """
    rows = []
    for condition, base in (("connected", 0.4), ("alone", 0.2)):
        for learner in range(4):
            for unit in range(0, 4):
                if (condition, learner, unit) in drop:
                    continue
                for task in tasks:
                    for episode, shift in enumerate(wiggle):
                        rows.append({"learner": learner, "seed": 100 + learner, "condition": condition,
                                     "modality": "LH", "unit": unit, "steps": 1500 * unit, "task": task,
                                     "episode": episode, "similarity": base + 0.05 * unit + 0.01 * learner + shift,
                                     "distance": 10.0 - unit, "coupling": "teacher", **(extra or {})})
    root = tmp_path / "hand"
    root.mkdir()
    pa_csv.write_csv(pa.Table.from_pylist(rows), root / "scores.csv")
    (root / "manifest.json").write_text(json.dumps({"format": "conbots-learner-run", "config": {
        "env": {"coupling": {"modality": "LH"}}, "learners": 4, "units": 3, "steps_per_unit": 1500},
        "teacher": {"spec": "oracle", "kind": "oracle"}, "versions": {"numpy": np.__version__}}))
    if paths:
        (root / "paths").mkdir()
        target = np.column_stack([np.linspace(40.0, 60.0, 8), np.full(8, 50.0)])
        entries = [(learner, condition, unit, episode) for condition in ("connected", "alone")
                   for learner in range(4) for unit in range(4) for episode in range(3)]
        for task in tasks:
            np.savez(root / "paths" / f"{task}-teacher.npz",
                     targets=np.stack([target] * 3), target_lengths=np.full(3, 8),
                     paths=np.stack([target + 0.5] * len(entries)), lengths=np.full(len(entries), 8),
                     learner=np.array([e[0] for e in entries]), condition=np.array([e[1] for e in entries]),
                     unit=np.array([e[2] for e in entries]), episode=np.array([e[3] for e in entries]))
    return root


@pytest.fixture
def hand_run(tmp_path: Path) -> Path:
    """:func:`hand_made_run` without stored paths."""
    return hand_made_run(tmp_path)


@pytest.fixture
def hand_run_with_paths(tmp_path: Path) -> Path:
    """:func:`hand_made_run` with stored paths."""
    return hand_made_run(tmp_path, paths=True)


@pytest.fixture
def make_hand_run(tmp_path: Path):
    """:func:`hand_made_run` as a factory: ``make_hand_run(paths=True, tasks=("dots",))``."""
    return lambda **options: hand_made_run(tmp_path, **options)
