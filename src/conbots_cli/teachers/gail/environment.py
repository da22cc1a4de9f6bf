"""The GAIL generator's environment: :class:`~conbots_cli.board.envs.TeacherEnv` with its reward
zeroed (GAIL supplies the reward) and, optionally, the expert trajectories' target paths replayed."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from conbots_cli.board import physics
from conbots_cli.board.observation import decode_observation
from conbots_cli.tasks.environments import teacher_env
from conbots_cli.data.expert import ExpertDataset
from conbots_cli.errors import ConbotsError

if TYPE_CHECKING:  # training_config imports the gail package: a type only, to avoid the cycle
    from conbots_cli.teachers.training_config import TeacherTrainingConfig

FloatArray = NDArray[np.float64]


class ZeroReward(gym.Wrapper):
    """Replace the environment's reward by 0 (GAIL supplies the reward); the original goes to
    ``info["env_reward"]``."""

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        info["env_reward"] = float(reward)
        return observation, 0.0, terminated, truncated, info


class ExpertTargetEpisodes(gym.Wrapper):
    """Every reset replays the target path ``(T, 2)`` (board units) of one expert trajectory,
    chosen uniformly by the wrapper's generator (seeded by ``reset(seed=…)``)."""

    def __init__(self, env: gym.Env, targets: Sequence[FloatArray]) -> None:
        super().__init__(env)
        if not targets:
            raise ValueError("ExpertTargetEpisodes: no target paths")
        self.targets = [np.asarray(target, dtype=np.float64) for target in targets]
        self._rng = np.random.default_rng()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if seed is not None:
            self._rng = np.random.default_rng([seed, 1])
        target = self.targets[int(self._rng.integers(len(self.targets)))]
        return self.env.reset(seed=seed, options={**(options or {}), "target": target})


def expert_target_paths(expert: ExpertDataset) -> list[FloatArray]:
    """The target path ``(T, 2)`` in board units of every expert trajectory (rows of observation
    columns 4–5 × 60, clipped to the target range); trajectories shorter than 2 rows are skipped."""
    paths = []
    for observations, _ in expert.trajectories():
        if observations.shape[0] >= 2:
            paths.append(physics.clip_round_targets(decode_observation(observations).target))
    return paths


def make_teacher_env(config: TeacherTrainingConfig, expert: ExpertDataset) -> gym.Env:
    """The generator's environment: :class:`~conbots_cli.board.envs.TeacherEnv` from ``config.env``, optionally replaying
    expert target paths, with its reward zeroed."""
    env_config = config.env
    try:
        env: gym.Env = teacher_env(
            task=env_config.task,
            modality=env_config.coupling.modality,
            stiffness=env_config.coupling.stiffness,
            connected=env_config.connected,
            noise=env_config.noise.kind,
            noise_level=env_config.noise.level,
            step_scale=env_config.step_scale,
            offset=env_config.offset,
        )
    except ValueError as exc:
        raise ConbotsError(f"teacher environment: {exc}") from None
    if config.gail.episodes == "expert":
        env = ExpertTargetEpisodes(env, expert_target_paths(expert))
    return ZeroReward(env)


__all__ = ["ExpertTargetEpisodes", "ZeroReward", "expert_target_paths", "make_teacher_env"]
