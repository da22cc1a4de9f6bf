"""SB3-default SAC as a :class:`~conbots_cli.learners.protocol.LearnerAlgorithm`.

stable-baselines3's SAC with its defaults: ``"MlpPolicy"`` (actor and twin critics 6 → 256 → 256
ReLU, ``net_arch = None`` keeps SB3's), Adam learning rate 3e−4, replay buffer of 1 000 000
transitions, 100 random warm-up steps (``learning_starts``), batches of 256, τ 0.005, γ 0.99, one
gradient step per environment step, a learned entropy coefficient (``ent_coef = "auto"``, target
entropy −2). Units train exactly the steps asked for when ``train_freq`` is 1 (the default); a
larger ``train_freq`` rounds a unit up to a multiple of it.

Resumable state: :mod:`conbots_cli.learners.off_policy` (networks with the target critic, the
actor, critic and entropy-coefficient optimizers, ``extra.log_ent_coef``, the filled part of the
replay buffer, counters). Deterministic evaluation: tanh of the actor's mean, rescaled to [−2, 2]
(:class:`~conbots_cli.learners.squashed_policy.SquashedPolicy`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from pydantic import Field, field_validator

from conbots_cli.learners.a2c import policy_arrays
from conbots_cli.learners.off_policy import OffPolicyLearner
from conbots_cli.learners.reward_transforms import RewardTransform, wrap_env
from conbots_cli.learners.sb3_common import quiet
from conbots_cli.learners.seeds import seeded_generators
from conbots_cli.learners.squashed_policy import SquashedPolicy
from conbots_cli.runtime.config import StrictModel

SAC_ACTOR_HIDDEN = r"^actor\.latent_pi\.(\d+)\.weight$"


def check_auto(value: str | float, name: str) -> str | float:
    """``"auto"``, ``"auto_<initial value>"`` (> 0) or a number, as SB3's ``ent_coef`` and
    ``target_entropy`` accept (``name`` for the message)."""
    if isinstance(value, str):
        text = value.strip().lower()
        if text == "auto":
            return text
        if name == "ent_coef" and text.startswith("auto_"):
            try:
                if float(text[5:]) > 0:
                    return text
            except ValueError:
                pass
        raise ValueError(f"{name} {value!r}: expected 'auto'{', auto_<initial value>' if name == 'ent_coef' else ''} or a number")
    return float(value)


class OffPolicyConfig(StrictModel):
    """Hyper-parameters SAC and TD3 share; the defaults are SB3's (checked by the tests)."""

    learning_rate: float = Field(3e-4, gt=0)
    buffer_size: int = Field(1_000_000, ge=1)
    learning_starts: int = Field(100, ge=0)
    batch_size: int = Field(256, ge=1)
    tau: float = Field(0.005, gt=0, le=1)
    gamma: float = Field(0.99, ge=0, le=1, description="discount factor (0: the learner maximises the immediate reward)")
    train_freq: int = Field(1, ge=1, description="environment steps between two training phases")
    gradient_steps: int = Field(1, ge=-1, description="gradient steps per training phase (-1: as many as steps)")
    net_arch: list[int] | None = Field(None, description="hidden layer sizes of actor and critics (None: SB3's default)")
    reward_transform: RewardTransform = Field(
        "none", description="what the learner learns from: 'none' (the paper's reward) or 'negative-distance' (-1/(60 r), docs/learners.md)"
    )

    @field_validator("net_arch")
    @classmethod
    def _positive_layers(cls, value: list[int] | None) -> list[int] | None:
        if value is not None and (not value or min(value) < 1):
            raise ValueError("expected a non-empty list of layer sizes >= 1")
        return value

    def sb3_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of the SB3 constructor (``net_arch`` as ``policy_kwargs``)."""
        kwargs = self.model_dump(exclude={"net_arch", "reward_transform"})
        if self.net_arch is not None:
            kwargs["policy_kwargs"] = {"net_arch": list(self.net_arch)}
        return kwargs


class SACConfig(OffPolicyConfig):
    """Hyper-parameters of SB3's SAC; the defaults are SB3's own."""

    ent_coef: str | float = Field("auto", description="'auto', 'auto_<initial>' or a fixed coefficient")
    target_update_interval: int = Field(1, ge=1)
    target_entropy: str | float = "auto"

    @field_validator("ent_coef", "target_entropy")
    @classmethod
    def _auto(cls, value: str | float, info: Any) -> str | float:
        return check_auto(value, info.field_name)


def sac_optimizers(model: Any) -> dict[str, Any]:
    """SAC's optimizers by part: actor, critic and (learned coefficient) ent_coef."""
    found = {"actor": model.policy.actor.optimizer, "critic": model.policy.critic.optimizer}
    if model.ent_coef_optimizer is not None:
        found["ent_coef"] = model.ent_coef_optimizer
    return found


def sac_extra(model: Any) -> dict[str, Any]:
    """SAC's own tensor: the learned log entropy coefficient ``(1,)`` (none when fixed)."""
    return {} if model.log_ent_coef is None else {"log_ent_coef": model.log_ent_coef}


class SACAlgorithm:
    """SB3-default SAC (module docstring)."""

    name = "sac"
    source = "stable-baselines3 SAC"
    hyperparameters = SACConfig

    def unit_granularity(self, params: SACConfig) -> int:
        return int(params.train_freq)

    def build(self, env: Any, params: SACConfig, seed: int) -> OffPolicyLearner:
        from stable_baselines3 import SAC  # lazily: SB3 and torch take seconds to import

        with seeded_generators(seed):
            model = SAC("MlpPolicy", wrap_env(env, params.reward_transform), device="cpu", verbose=0, seed=None, **params.sb3_kwargs())
        return OffPolicyLearner(quiet(model), sac_optimizers, sac_extra)

    def batch_policy(self, states: Sequence[Mapping[str, Any]]) -> SquashedPolicy:
        return SquashedPolicy.from_state_dicts([policy_arrays(state) for state in states], SAC_ACTOR_HIDDEN, "actor.mu")

    def population_supports(self, params: SACConfig) -> bool:
        """The batched engine implements every SAC setting of :class:`SACConfig`."""
        return True

    def population(self, params: SACConfig, init_seeds: Sequence[int]) -> Any:
        """The batched learners (:class:`conbots_cli.learners.population.sac.BatchedSAC`), the same
        initial weights as :meth:`build` for each seed."""
        # imported here: that module imports this one, and torch (the CLI starts without it)
        from conbots_cli.learners.population.sac import BatchedSAC

        return BatchedSAC(params, init_seeds)


SAC_ALGORITHM = SACAlgorithm()

__all__ = ["OffPolicyConfig", "SACAlgorithm", "SACConfig", "SAC_ALGORITHM", "check_auto", "sac_extra", "sac_optimizers"]
