"""The board takes its episodes from the caller: an episode source, never a task name."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import conbots_cli.board
from conbots_cli.board import envs

BOARD = Path(conbots_cli.board.__file__).parent
ABOVE = ("tasks", "data", "teachers", "learners", "evaluation", "analysis", "reporting", "experiments", "cli")
"""The stages above the board (``runtime`` and ``errors`` are shared helpers below every stage)."""


def test_the_board_imports_nothing_above_it():
    upward = []
    for module in sorted(BOARD.glob("*.py")):
        for node in ast.walk(ast.parse(module.read_text())):
            names = [node.module or ""] if isinstance(node, ast.ImportFrom) else (
                [alias.name for alias in node.names] if isinstance(node, ast.Import) else []
            )
            for name in names:
                if name.split(".")[:2] in [["conbots_cli", stage] for stage in ABOVE]:
                    upward.append(f"{module.name}: {name}")
    assert upward == []


def test_an_episode_source_gets_the_seed_drawn_in_the_reset_order():
    seeds = []

    def source(seed: int) -> np.ndarray:
        seeds.append(seed)
        return np.column_stack([np.linspace(20.0, 40.0, 7), np.full(7, 30.0)])

    env = envs.LearnerEnv(episode_source=source, noise="none")
    _, info = env.reset(seed=5)
    assert seeds == [int(np.random.default_rng(5).integers(envs.EPISODE_SEED_BOUND))]
    np.testing.assert_array_equal(info["target"], [20.0, 30.0])
    assert env.episode_length == 7


def test_without_a_source_a_reset_needs_a_target():
    env = envs.TeacherEnv(noise="none")
    with pytest.raises(ValueError, match="episode source"):
        env.reset(seed=0)
    _, info = env.reset(seed=0, options={"target": np.array([[31.0, 30.0], [32.0, 30.0]])})
    np.testing.assert_array_equal(info["target"], [31.0, 30.0])
    with pytest.raises(ValueError, match="episode_source"):
        envs.LearnerEnv(episode_source="fc")
