"""N :class:`~conbots_cli.board.envs.LearnerEnv` in a Python loop behind the population board's
interface (:class:`conbots_cli.learners.population.Board`).

The reference the batched board is checked against, and the board the engine uses when no
batched board can be built. It follows SB3's ``DummyVecEnv`` exactly: ``reset(env_seeds)`` resets
environment n with ``seed=env_seeds[n]``; after a finished step the environment is reset without
a seed (its generator continues), ``obs`` row n is then the new episode's first observation and
``final_obs`` row n the finished episode's last.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray


class LoopBoard:
    """The population board over ``envs`` (learner environments, one per learner, in order)."""

    def __init__(self, envs: Sequence[Any]) -> None:
        self.envs = list(envs)

    @property
    def count(self) -> int:
        return len(self.envs)

    def reset(self, env_seeds: Sequence[int]) -> NDArray[np.float32]:
        """Observations ``(N, 6)`` float32 after resetting environment n with ``env_seeds[n]``."""
        if len(env_seeds) != len(self.envs):
            raise ValueError(f"{len(env_seeds)} seeds for {len(self.envs)} environments")
        return np.stack([env.reset(seed=int(seed))[0] for env, seed in zip(self.envs, env_seeds)]).astype(np.float32)

    def step(self, actions: NDArray[Any]) -> tuple[NDArray[np.float32], NDArray[np.float64], NDArray[np.bool_], NDArray[np.bool_], NDArray[np.float32]]:
        """One step of every environment with ``actions`` ``(N, 2)`` (module docstring)."""
        count = len(self.envs)
        obs = np.empty((count, 6), dtype=np.float32)
        final = np.empty((count, 6), dtype=np.float32)
        reward = np.empty(count, dtype=np.float64)
        terminated = np.zeros(count, dtype=bool)
        truncated = np.zeros(count, dtype=bool)
        for index, env in enumerate(self.envs):
            observation, value, term, trunc, _ = env.step(actions[index])
            reward[index], terminated[index], truncated[index] = float(value), bool(term), bool(trunc)
            final[index] = observation
            if term or trunc:
                observation, _ = env.reset()
            obs[index] = observation
        return obs, reward, terminated, truncated, final

    def close(self) -> None:
        for env in self.envs:
            env.close()


__all__ = ["LoopBoard"]
