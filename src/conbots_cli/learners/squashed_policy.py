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
from conbots_cli.learners.mlp_policy import ArrayLikeObs

FloatArray = NDArray[np.float64]
ACTION_LOW = np.float32(-physics.ACTION_LIMIT)
ACTION_HIGH = np.float32(physics.ACTION_LIMIT)


def _layer_names(state: Mapping[str, np.ndarray], hidden_pattern: str, last: str | None) -> list[str]:
    pattern = re.compile(hidden_pattern)
    hidden = sorted((int(m.group(1)), key[: -len(".weight")]) for key in state if (m := pattern.match(key)))
    return [name for _, name in hidden] + ([last] if last else [])


class SquashedPolicy:
    """P stacked tanh-squashed actors (module docstring): layers ``weights[i]`` ``(P, out, in)``,
    ``biases[i]`` ``(P, out)``, ReLU between layers, tanh after the last, rescaled to [−2, 2].
    :meth:`act` maps observations ``(P, n, 6)`` to actions ``(P, n, 2)`` in board units per step."""

    def __init__(self, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray]) -> None:
        if not weights or len(weights) != len(biases):
            raise ValueError("SquashedPolicy: expected as many bias vectors as weight matrices (at least one)")
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float64) for b in biases]
        count, width = self.weights[0].shape[0], OBSERVATION_SIZE
        for index, (w, b) in enumerate(zip(self.weights, self.biases)):
            if w.ndim != 3 or w.shape[0] != count or w.shape[2] != width or b.shape != (count, w.shape[1]):
                raise ValueError(f"SquashedPolicy layer {index}: weight {w.shape}, bias {b.shape} do not chain")
            width = w.shape[1]
        if width != 2:
            raise ValueError(f"SquashedPolicy: the last layer gives {width} numbers, expected 2 (an action)")
        self._w = [np.ascontiguousarray(w.transpose(0, 2, 1)) for w in self.weights]
        self._b = [b[:, None, :] for b in self.biases]

    @property
    def count(self) -> int:
        """P, the number of stacked policies."""
        return self.weights[0].shape[0]

    @classmethod
    def from_state_dicts(cls, states: Sequence[Mapping[str, np.ndarray]], hidden_pattern: str, last: str | None) -> SquashedPolicy:
        """Stack the actors of SB3 policy state dicts: hidden layers are the keys matching
        ``hidden_pattern`` (one group: the layer's index) in index order, then ``last`` (a layer
        name, or ``None`` when the matched layers include the output). ``ValueError`` naming a
        missing tensor or differing networks."""
        if not states:
            raise ValueError("SquashedPolicy: no policies given")
        names = _layer_names(states[0], hidden_pattern, last)
        weights: list[list[np.ndarray]] = [[] for _ in names]
        biases: list[list[np.ndarray]] = [[] for _ in names]
        for state in states:
            if _layer_names(state, hidden_pattern, last) != names:
                raise ValueError("SquashedPolicy: the snapshots have different actor networks")
            for index, name in enumerate(names):
                for kind, store in (("weight", weights), ("bias", biases)):
                    key = f"{name}.{kind}"
                    if key not in state:
                        raise ValueError(f"policy tensor {key!r} is missing")
                    store[index].append(np.asarray(state[key]))
        return cls([np.stack(layer) for layer in weights], [np.stack(layer) for layer in biases])

    def act(self, observations: ArrayLikeObs) -> FloatArray:
        """Deterministic actions ``(P, n, 2)`` (float64 holding float32 values in [−2, 2]) for
        observations ``(P, n, 6)``; with P = 1 also ``(n, 6)`` → ``(n, 2)`` and ``(6,)`` → ``(2,)``."""
        x = np.asarray(observations, dtype=np.float64)
        shape = x.shape
        x = x.reshape((1, 1, -1) if x.ndim == 1 else (1, *x.shape) if x.ndim == 2 else x.shape)
        if x.ndim != 3 or x.shape[0] != self.count or x.shape[2] != OBSERVATION_SIZE:
            raise ValueError(f"observations of shape {shape}: expected ({self.count}, n, {OBSERVATION_SIZE})")
        last = len(self._w) - 1
        for index, (w, b) in enumerate(zip(self._w, self._b)):
            x = np.matmul(x, w) + b
            if index < last:
                x = np.maximum(x, 0.0)
        squashed = np.tanh(x).astype(np.float32)
        # SB3's unscale_action, in float32: low + 0.5 · (a + 1) · (high − low)
        actions = (ACTION_LOW + np.float32(0.5) * (squashed + np.float32(1.0)) * (ACTION_HIGH - ACTION_LOW)).astype(np.float64)
        actions = physics.clip_actions(actions)
        if len(shape) == 1:
            return actions[0, 0]
        if len(shape) == 2:
            return actions[0]
        return actions

    def __call__(self, observation: ArrayLikeObs) -> FloatArray:
        return self.act(observation)


__all__ = ["SquashedPolicy"]
