"""How the S steps of a game unit split into the algorithm's rollouts and the task's episodes.

An algorithm may train a unit in blocks it never stops inside (SB3 A2C: rollouts of ``n_steps``
steps; :meth:`~conbots_cli.learners.protocol.LearnerAlgorithm.unit_granularity`), so a unit trains
``ceil(S / block) · block`` steps (the card records the actual count). The environment is reset at
the start of every unit. With the paper's S = 1500 an A2C unit is exactly 300 rollouts and 6 FC
episodes of 250 steps, so units end on episode boundaries. When S is not a multiple of the episode
length the unit's last episode is cut: SB3 bootstraps its value at the end of the last rollout (as
at any rollout boundary), and the next unit starts a fresh episode.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from conbots_cli.tasks import get_task


@dataclass(frozen=True)
class UnitPlan:
    """How S steps per unit split into rollouts and episodes."""

    steps: int
    """Steps asked for per unit (S)."""
    rollouts: int
    """Rollouts (training blocks) per unit: ceil(S / n_steps)."""
    trained_steps: int
    """Steps actually trained per unit: rollouts · n_steps."""
    episode_length: int
    episodes: float
    """Episodes per unit: trained_steps / episode_length."""

    @property
    def whole_rollouts(self) -> bool:
        return self.trained_steps == self.steps

    @property
    def whole_episodes(self) -> bool:
        return self.trained_steps % self.episode_length == 0

    def notes(self) -> list[str]:
        """Plain-language warnings for a unit that does not end on a rollout or episode boundary."""
        notes = []
        if not self.whole_rollouts:
            notes.append(
                f"{self.steps} steps per unit is not a multiple of the learner's rollout length "
                f"({self.trained_steps // self.rollouts} steps, e.g. A2C's or PPO's n_steps): each unit trains "
                f"{self.trained_steps} steps ({self.rollouts} whole rollouts)"
            )
        if not self.whole_episodes:
            notes.append(
                f"{self.trained_steps} steps per unit is not a multiple of the episode length {self.episode_length}: "
                "each unit's last episode is cut short and the next unit starts a fresh one"
            )
        return notes


def unit_plan(steps: int, n_steps: int, episode_length: int) -> UnitPlan:
    """The :class:`UnitPlan` of S = ``steps`` with rollouts of ``n_steps`` and episodes of
    ``episode_length`` steps (1500, 5, 250 → 300 rollouts, 6 episodes)."""
    rollouts = math.ceil(steps / n_steps)
    trained = rollouts * n_steps
    return UnitPlan(steps, rollouts, trained, episode_length, trained / episode_length)


def training_episode_length(task: str, offset: str | float, options: Mapping[str, Any] | None = None) -> int:
    """Length T of one training episode of ``task`` with the task's ``options`` (default: the FC
    ``offset`` option alone), drawn with seed 0."""
    chosen = dict(options) if options is not None else {"offset": offset}
    return int(get_task(task).episodes("train", 1, 0, chosen)[0].shape[0])


__all__ = ["UnitPlan", "training_episode_length", "unit_plan"]
