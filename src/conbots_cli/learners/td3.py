"""SB3-default TD3 as a :class:`~conbots_cli.learners.protocol.LearnerAlgorithm`.

stable-baselines3's TD3 with its defaults: ``"MlpPolicy"`` (actor and twin critics 6 → 400 → 300
ReLU, the original paper's; ``net_arch = None`` keeps SB3's), Adam learning rate 1e−3, replay
buffer of 1 000 000 transitions, 100 random warm-up steps, batches of 256, τ 0.005, γ 0.99, one
gradient step per environment step, the actor and the targets updated every second gradient step
(``policy_delay`` 2), target smoothing noise 0.2 clipped at 0.5. SB3's default adds **no**
exploration noise after the warm-up (``action_noise=None``); ``action_noise_sigma = σ`` adds
SB3's ``NormalActionNoise(0, σ)`` (in the actor's [−1, 1] scale), a documented option.

Resumable state: :mod:`conbots_cli.learners.off_policy` (networks with both target networks, the
actor and critic optimizers, the filled part of the replay buffer, counters: the delayed update
counts on ``updates``). Deterministic evaluation: the tanh actor rescaled to [−2, 2]
(:class:`~conbots_cli.learners.squashed_policy.SquashedPolicy`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from pydantic import Field

from conbots_cli.learners.a2c import policy_arrays
from conbots_cli.learners.off_policy import OffPolicyLearner
from conbots_cli.learners.reward_transforms import wrap_env
from conbots_cli.learners.sb3_common import quiet
from conbots_cli.learners.sac import OffPolicyConfig
from conbots_cli.learners.seeds import seeded_generators
from conbots_cli.learners.squashed_policy import SquashedPolicy

TD3_ACTOR_LAYERS = r"^actor\.mu\.(\d+)\.weight$"


class TD3Config(OffPolicyConfig):
    """Hyper-parameters of SB3's TD3; the defaults are SB3's own."""

    learning_rate: float = Field(1e-3, gt=0)
    policy_delay: int = Field(2, ge=1)
    target_policy_noise: float = Field(0.2, ge=0)
    target_noise_clip: float = Field(0.5, ge=0)
    action_noise_sigma: float | None = Field(None, gt=0, description="Gaussian exploration noise σ (None: SB3's default, none)")

    def sb3_kwargs(self) -> dict[str, Any]:
        kwargs = super().sb3_kwargs()
        sigma = kwargs.pop("action_noise_sigma")
        if sigma is not None:
            from stable_baselines3.common.noise import NormalActionNoise

            kwargs["action_noise"] = NormalActionNoise(np.zeros(2), np.full(2, float(sigma)))
        return kwargs


def td3_optimizers(model: Any) -> dict[str, Any]:
    """TD3's optimizers by part: actor and critic."""
    return {"actor": model.policy.actor.optimizer, "critic": model.policy.critic.optimizer}


class TD3Algorithm:
    """SB3-default TD3 (module docstring)."""

    name = "td3"
    source = "stable-baselines3 TD3"
    hyperparameters = TD3Config

    def unit_granularity(self, params: TD3Config) -> int:
        return int(params.train_freq)

    def build(self, env: Any, params: TD3Config, seed: int) -> OffPolicyLearner:
        from stable_baselines3 import TD3  # lazily: SB3 and torch take seconds to import

        with seeded_generators(seed):
            model = TD3("MlpPolicy", wrap_env(env, params.reward_transform), device="cpu", verbose=0, seed=None, **params.sb3_kwargs())
        return OffPolicyLearner(quiet(model), td3_optimizers)

    def batch_policy(self, states: Sequence[Mapping[str, Any]]) -> SquashedPolicy:
        return SquashedPolicy.from_state_dicts([policy_arrays(state) for state in states], TD3_ACTOR_LAYERS, None)


TD3_ALGORITHM = TD3Algorithm()

__all__ = ["TD3Algorithm", "TD3Config", "TD3_ALGORITHM", "td3_optimizers"]
