"""GAIL's discriminator: ``(observation, action) → logit``, ``sigmoid(logit)`` = P(expert), its
input features, its fixed expert-fitted normaliser and its loss (see :mod:`conbots_cli.teachers.gail`)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
import torch as th
from numpy.typing import NDArray
from torch import nn
from torch.nn import functional as F

from conbots_cli.board import physics
from conbots_cli.board.observation import decode_observation
from conbots_cli.data.expert import ExpertDataset

FloatArray = NDArray[np.float64]


FeatureMode = Literal["relative", "observation", "both"]


def discriminator_features(observations: th.Tensor, actions: th.Tensor, mode: FeatureMode) -> th.Tensor:
    """What the discriminator looks at, ``(n, 6)`` or ``(n, 8)``, from observations ``(n, 6)``
    (positions / 60) and actions ``(n, 2)`` (board units per step).

    * ``"observation"``: ``(observation, action)`` as they are (the archives' discriminator);
    * ``"relative"``: ``(Ψ − Υ, Λ − Υ, action)`` in board units: where the target and the learner
      are *seen from the teacher*, and its move. The human teachers differ from a poor generator in
      this relative geometry (a move toward the target, a distance of about 2 units), which the
      absolute observation buries under positions spread over the whole board;
    * ``"both"``: ``(observation, Ψ − Υ, Λ − Υ, action)``, ``(n, 12)``.
    """
    if mode == "observation":
        return th.cat([observations, actions], dim=-1)
    positions = decode_observation(observations)
    teacher = positions.teacher
    relative = th.cat([positions.target - teacher, positions.learner - teacher, actions], dim=-1)
    if mode == "relative":
        return relative
    return th.cat([observations, relative], dim=-1)


class Discriminator(nn.Module):
    """``(observation (n, 6), action (n, 2)) → logit (n,)``; ``sigmoid(logit)`` = P(expert).

    The inputs are turned into :func:`discriminator_features` (``features`` mode), normalised by
    the fixed ``mean`` and ``std`` given at construction (the expert data's, see
    :func:`fit_normaliser`), then pass two tanh layers (default 100 wide).
    """

    def __init__(
        self,
        mean: ArrayLike8,
        std: ArrayLike8,
        hidden: Sequence[int] = (100, 100),
        features: FeatureMode = "observation",
    ) -> None:
        super().__init__()
        self.features = features
        self.register_buffer("input_mean", th.as_tensor(np.asarray(mean, dtype=np.float32)))
        self.register_buffer("input_std", th.as_tensor(np.asarray(std, dtype=np.float32)))
        layers: list[nn.Module] = []
        width = self.input_mean.shape[0]
        for size in hidden:
            layers += [nn.Linear(width, int(size)), nn.Tanh()]
            width = int(size)
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, observations: th.Tensor, actions: th.Tensor) -> th.Tensor:
        inputs = discriminator_features(observations, actions, self.features)
        return self.net((inputs - self.input_mean) / self.input_std).squeeze(-1)

    def reward(self, observations: FloatArray, actions: FloatArray) -> FloatArray:
        """GAIL reward ``−log(1 − D) = softplus(logit)`` ``(n,)`` for numpy inputs ``(n, 6)``, ``(n, 2)``."""
        with th.no_grad():
            logits = self(tensor(observations), tensor(actions))
        return F.softplus(logits).numpy().astype(np.float64)

    def probability(self, observations: FloatArray, actions: FloatArray) -> FloatArray:
        """``D(s, a)`` = P(expert) ``(n,)``."""
        with th.no_grad():
            return th.sigmoid(self(tensor(observations), tensor(actions))).numpy().astype(np.float64)


ArrayLike8 = Sequence[float] | NDArray[np.floating]


def tensor(array: NDArray[np.floating]) -> th.Tensor:
    return th.as_tensor(np.asarray(array, dtype=np.float32))


def fit_normaliser(
    observations: FloatArray, actions: FloatArray, features: FeatureMode = "observation", floor: float = 1e-3
) -> tuple[FloatArray, FloatArray]:
    """Mean and standard deviation of the :func:`discriminator_features` of ``(observation,
    action)`` rows; std floored at ``floor`` so a constant column does not divide by zero."""
    inputs = discriminator_features(tensor(observations), tensor(actions), features).numpy().astype(np.float64)
    return inputs.mean(axis=0), np.maximum(inputs.std(axis=0), floor)


def bernoulli_entropy(logits: th.Tensor) -> th.Tensor:
    """Entropy (nats) of Bernoulli(sigmoid(logit)), elementwise: ``(1 − σ(z))·z − log σ(z)``."""
    return (1.0 - th.sigmoid(logits)) * logits - F.logsigmoid(logits)


def discriminator_loss(
    discriminator: Discriminator,
    expert_observations: th.Tensor,
    expert_actions: th.Tensor,
    generator_observations: th.Tensor,
    generator_actions: th.Tensor,
    entropy_coef: float,
) -> tuple[th.Tensor, dict[str, float]]:
    """BCE (expert → 1, generator → 0) minus ``entropy_coef`` × mean entropy; returns the loss and
    its diagnostics: ``d_loss``, ``d_expert_accuracy`` (share of expert rows with D > ½),
    ``d_generator_accuracy`` (share of generator rows with D < ½), ``d_entropy``."""
    expert_logits = discriminator(expert_observations, expert_actions)
    generator_logits = discriminator(generator_observations, generator_actions)
    expert_loss = F.binary_cross_entropy_with_logits(expert_logits, th.ones_like(expert_logits))
    generator_loss = F.binary_cross_entropy_with_logits(generator_logits, th.zeros_like(generator_logits))
    entropy = bernoulli_entropy(th.cat([expert_logits, generator_logits])).mean()
    loss = expert_loss + generator_loss - entropy_coef * entropy
    stats = {
        "d_loss": float(loss.detach()),
        "d_expert_accuracy": float((expert_logits > 0).float().mean()),
        "d_generator_accuracy": float((generator_logits < 0).float().mean()),
        "d_entropy": float(entropy.detach()),
    }
    return loss, stats


def expert_arrays(expert: ExpertDataset, mode: Literal["clip", "raw"]) -> tuple[FloatArray, FloatArray]:
    """The expert's ``(observations (N, 6), actions (N, 2))`` as the discriminator sees them."""
    actions = physics.clip_actions(expert.actions) if mode == "clip" else np.asarray(expert.actions, dtype=np.float64)
    return np.asarray(expert.observations, dtype=np.float64), actions


__all__ = [
    "Discriminator",
    "FeatureMode",
    "bernoulli_entropy",
    "discriminator_features",
    "discriminator_loss",
    "expert_arrays",
    "fit_normaliser",
    "tensor",
]
