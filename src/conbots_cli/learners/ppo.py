"""SB3-default PPO as a :class:`~conbots_cli.learners.protocol.LearnerAlgorithm`.

stable-baselines3's PPO with its defaults: ``"MlpPolicy"`` (separate 6 → 64 → 64 tanh networks for
the policy and the value, as A2C), Adam learning rate 3e−4, rollouts of ``n_steps`` 2048 steps,
10 epochs of minibatches of 64, γ 0.99, GAE λ 0.95, clip range 0.2, normalised advantages, no
entropy bonus, gradient norm 0.5. SB3 never stops inside a rollout, so with the defaults a game
unit of 1500 steps trains 2048 (one rollout; the run prints a note, the card records the count):
set ``[ppo] n_steps`` to a divisor of the unit to keep units of exactly S steps.

Resumable state and deterministic evaluation are A2C's (:mod:`conbots_cli.learners.a2c`): the
policy's ``state_dict`` (``policy.*``), the Adam state (``optimizer.<i>.<key>``: ``step``,
``exp_avg``, ``exp_avg_sq``), ``steps`` and ``updates``; the mean action clipped to [−2, 2]
(:class:`~conbots_cli.learners.mlp_policy.MeanPolicy`). PPO's rollout buffer is emptied after
every rollout and a rollout never spans two units, so nothing else carries over.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import Field

from conbots_cli.learners.a2c import A2CLearner, policy_arrays
from conbots_cli.learners.mlp_policy import MeanPolicy
from conbots_cli.learners.sb3_common import quiet
from conbots_cli.learners.seeds import seeded_generators
from conbots_cli.runtime.config import StrictModel


class PPOConfig(StrictModel):
    """Hyper-parameters of SB3's PPO; the defaults are SB3's own (checked by the tests)."""

    learning_rate: float = Field(3e-4, gt=0)
    n_steps: int = Field(2048, ge=2)
    batch_size: int = Field(64, ge=2)
    n_epochs: int = Field(10, ge=1)
    gamma: float = Field(0.99, gt=0, le=1)
    gae_lambda: float = Field(0.95, ge=0, le=1)
    clip_range: float = Field(0.2, gt=0)
    clip_range_vf: float | None = Field(None, gt=0)
    normalize_advantage: bool = True
    ent_coef: float = Field(0.0, ge=0)
    vf_coef: float = Field(0.5, ge=0)
    max_grad_norm: float = Field(0.5, gt=0)
    target_kl: float | None = Field(None, gt=0)


class PPOAlgorithm:
    """SB3-default PPO (module docstring)."""

    name = "ppo"
    source = "stable-baselines3 PPO"
    hyperparameters = PPOConfig

    def unit_granularity(self, params: PPOConfig) -> int:
        return int(params.n_steps)

    def build(self, env: Any, params: PPOConfig, seed: int) -> A2CLearner:
        from stable_baselines3 import PPO  # lazily: SB3 and torch take seconds to import

        with seeded_generators(seed):
            model = PPO("MlpPolicy", env, device="cpu", verbose=0, seed=None, **params.model_dump())
        return A2CLearner(quiet(model))

    def batch_policy(self, states: Sequence[Mapping[str, Any]]) -> MeanPolicy:
        return MeanPolicy.from_state_dicts([policy_arrays(state) for state in states])


PPO_ALGORITHM = PPOAlgorithm()

__all__ = ["PPOAlgorithm", "PPOConfig", "PPO_ALGORITHM"]
