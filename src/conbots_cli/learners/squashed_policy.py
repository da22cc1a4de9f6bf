"""The deterministic actor of SB3's SAC and TD3 learners, batched over P learners, in numpy.

SAC's and TD3's actors are ReLU MLPs whose output is squashed by tanh into [−1, 1] and rescaled to
the action box [−2, 2] (SB3's ``unscale_action``): SAC's deterministic action is tanh of its
Gaussian's mean (``actor.latent_pi.*`` then ``actor.mu``), TD3's actor ends in tanh
(``actor.mu.0``, ``actor.mu.2``, ``actor.mu.4``). :class:`SquashedPolicy` computes the layers in
float64, rounds the tanh output to float32 (SB3's dtype) and rescales it in float32 exactly as SB3
does, so the action of one observation does not depend on the batch it is computed in (as
:class:`~conbots_cli.learners.mlp_policy.MeanPolicy`). It equals ``model.predict(obs,
deterministic=True)`` to a few float32 ulps (tested).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from conbots_cli.board import physics
from conbots_cli.board.observation import OBSERVATION_SIZE
from conbots_cli.learners.mlp_policy import StackedActor, stack_layers

FloatArray = NDArray[np.float64]
ACTION_LOW = np.float32(-physics.ACTION_LIMIT)
ACTION_HIGH = np.float32(physics.ACTION_LIMIT)


def _layer_names(state: Mapping[str, np.ndarray], hidden_pattern: str, last: str | None) -> list[str]:
    pattern = re.compile(hidden_pattern)
    hidden = sorted((int(m.group(1)), key[: -len(".weight")]) for key in state if (m := pattern.match(key)))
    return [name for _, name in hidden] + ([last] if last else [])


class SquashedPolicy(StackedActor):
    """P stacked tanh-squashed actors (module docstring): ReLU between layers, tanh after the
    last, rescaled to [−2, 2]."""

    label = "SquashedPolicy"

    @classmethod
    def from_state_dicts(cls, states: Sequence[Mapping[str, np.ndarray]], hidden_pattern: str, last: str | None) -> SquashedPolicy:
        """Stack the actors of SB3 policy state dicts: hidden layers are the keys matching
        ``hidden_pattern`` (one group: the layer's index) in index order, then ``last`` (a layer
        name, or ``None`` when the matched layers include the output). ``ValueError`` naming a
        missing tensor or differing networks."""
        return cls(*stack_layers(states, lambda state: _layer_names(state, hidden_pattern, last), cls.label))

    def _hidden(self, x: FloatArray) -> FloatArray:
        return np.maximum(x, 0.0)

    def _action(self, x: FloatArray) -> FloatArray:
        squashed = np.tanh(x).astype(np.float32)
        # SB3's unscale_action, in float32: low + 0.5 · (a + 1) · (high − low)
        actions = (ACTION_LOW + np.float32(0.5) * (squashed + np.float32(1.0)) * (ACTION_HIGH - ACTION_LOW)).astype(np.float64)
        return physics.clip_actions(actions)


__all__ = ["SquashedPolicy"]
