"""The deterministic actor of SB3 ``MlpPolicy`` learners, batched over P learners, in numpy.

Deterministic actions are the policy's mean action clipped to [−2, 2], as SB3's
``predict(deterministic=True)``. :class:`MeanPolicy` computes it from snapshot actor weights in
numpy float64 and rounds the mean to float32 (SB3's action dtype) before clipping. This makes the
action of one observation independent of the batch it is computed in — torch's float32 matrix
products are not: a row computed alone or among 50 may differ in the last bit, and a last-bit
difference occasionally flips the board's rounding to 2 decimals. The result differs from SB3's
float32 forward pass by at most a few float32 ulps (< 1e-5 board units; tested).

Shared by the SB3 actor-critic algorithms (A2C and PPO) as their
:class:`~conbots_cli.learners.protocol.BatchPolicy`.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from conbots_cli.board import physics
from conbots_cli.board.observation import OBSERVATION_SIZE

FloatArray = NDArray[np.float64]
_POLICY_LAYER = re.compile(r"^mlp_extractor\.policy_net\.(\d+)\.weight$")
ArrayLikeObs = Any
"""Observations: an array-like of shape ``(P, n, 6)``, ``(n, 6)`` or ``(6,)``."""


def stack_layers(
    states: Sequence[Mapping[str, np.ndarray]], layer_names: Callable[[Mapping[str, np.ndarray]], list[str]], what: str
) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """The layers named by ``layer_names(state)`` (the same for every state) stacked over the
    states: weights ``(P, out, in)`` and biases ``(P, out)`` per layer; ``ValueError`` naming a
    missing tensor or differing networks (``what`` names the policy in the message)."""
    if not states:
        raise ValueError(f"{what}: no policies given")
    names = layer_names(states[0])
    weights: list[list[np.ndarray]] = [[] for _ in names]
    biases: list[list[np.ndarray]] = [[] for _ in names]
    for state in states:
        if layer_names(state) != names:
            raise ValueError(f"{what}: the snapshots have different policy networks")
        for index, name in enumerate(names):
            for kind, store in (("weight", weights), ("bias", biases)):
                key = f"{name}.{kind}"
                if key not in state:
                    raise ValueError(f"policy tensor {key!r} is missing")
                store[index].append(np.asarray(state[key]))
    return [np.stack(layer) for layer in weights], [np.stack(layer) for layer in biases]


class StackedActor:
    """P stacked deterministic MLP actors in numpy float64: layers ``weights[i]`` ``(P, out, in)``
    and ``biases[i]`` ``(P, out)`` (torch's orientation). :meth:`act` maps observations
    ``(P, n, 6)`` to actions ``(P, n, 2)`` in board units per step; a subclass names its hidden
    activation (:meth:`_hidden`) and how the last layer's output becomes an action
    (:meth:`_action`)."""

    label = "StackedActor"

    def __init__(self, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray]) -> None:
        if not weights or len(weights) != len(biases):
            raise ValueError(f"{self.label}: expected as many bias vectors as weight matrices (at least one)")
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float64) for b in biases]
        count, width = self.weights[0].shape[0], OBSERVATION_SIZE
        for index, (w, b) in enumerate(zip(self.weights, self.biases)):
            if w.ndim != 3 or w.shape[0] != count or w.shape[2] != width or b.shape != (count, w.shape[1]):
                raise ValueError(f"{self.label} layer {index}: weight {w.shape}, bias {b.shape} do not chain")
            width = w.shape[1]
        if width != 2:
            raise ValueError(f"{self.label}: the last layer gives {width} numbers, expected 2 (an action)")
        # (P, in, out) copies so that the forward pass is x @ W + b
        self._w = [np.ascontiguousarray(w.transpose(0, 2, 1)) for w in self.weights]
        self._b = [b[:, None, :] for b in self.biases]

    @property
    def count(self) -> int:
        """P, the number of stacked policies."""
        return self.weights[0].shape[0]

    def _hidden(self, x: FloatArray) -> FloatArray:
        raise NotImplementedError

    def _action(self, x: FloatArray) -> FloatArray:
        raise NotImplementedError

    def act(self, observations: ArrayLikeObs) -> FloatArray:
        """Deterministic actions for observations ``(P, n, 6)`` → ``(P, n, 2)`` (float64 holding
        float32 values, within [−2, 2]). With P = 1, ``(n, 6)`` → ``(n, 2)`` and ``(6,)`` → ``(2,)``
        are accepted too."""
        x = np.asarray(observations, dtype=np.float64)
        shape = x.shape
        x = x.reshape((1, 1, -1) if x.ndim == 1 else (1, *x.shape) if x.ndim == 2 else x.shape)
        if x.ndim != 3 or x.shape[0] != self.count or x.shape[2] != OBSERVATION_SIZE:
            raise ValueError(f"observations of shape {shape}: expected ({self.count}, n, {OBSERVATION_SIZE})")
        last = len(self._w) - 1
        for index, (w, b) in enumerate(zip(self._w, self._b)):
            x = np.matmul(x, w) + b
            if index < last:
                x = self._hidden(x)
        actions = self._action(x)
        if len(shape) == 1:
            return actions[0, 0]
        if len(shape) == 2:
            return actions[0]
        return actions

    def __call__(self, observation: ArrayLikeObs) -> FloatArray:
        return self.act(observation)


def _actor_critic_layers(state: Mapping[str, np.ndarray]) -> list[str]:
    hidden = sorted((int(m.group(1)), key[: -len(".weight")]) for key in state if (m := _POLICY_LAYER.match(key)))
    return [name for _, name in hidden] + ["action_net"]


class MeanPolicy(StackedActor):
    """P stacked deterministic actors of SB3 ``MlpPolicy`` snapshots (module docstring): tanh
    between layers, no activation after the last (the action mean), rounded to float32 and
    clipped to [−2, 2]."""

    label = "MeanPolicy"

    @classmethod
    def from_state_dicts(cls, states: Sequence[Mapping[str, np.ndarray]]) -> MeanPolicy:
        """Stack the actors of SB3 ``ActorCriticPolicy`` state dicts (``mlp_extractor.policy_net.
        <i>.weight/bias`` in order, then ``action_net.weight/bias``); ``ValueError`` naming a
        missing tensor."""
        return cls(*stack_layers(states, _actor_critic_layers, cls.label))

    def _hidden(self, x: FloatArray) -> FloatArray:
        return np.tanh(x)

    def _action(self, x: FloatArray) -> FloatArray:
        return physics.clip_actions(x.astype(np.float32).astype(np.float64))


__all__ = ["MeanPolicy", "StackedActor", "stack_layers"]
