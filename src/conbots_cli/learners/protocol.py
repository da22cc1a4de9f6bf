"""The learner-algorithm protocol: what the training loop, the snapshots and the evaluation use of
an algorithm (the registry is :mod:`conbots_cli.learners.registry`).

A *learner algorithm* turns a learner environment (:class:`~conbots_cli.board.envs.LearnerEnv`)
and a seed into a trainable :class:`Learner`, and learners' saved tensors into a deterministic
:class:`BatchPolicy` for evaluation.

Resumable state
---------------
:meth:`Learner.state` returns everything that carries over from one game unit to the next as
named tensors plus JSON card fields (:class:`LearnerState`); :meth:`Learner.load_state` restores it
into a learner freshly built from the same config. Nothing is pickled. Tensor names are the
algorithm's (A2C: ``policy.<name>`` and ``optimizer.<i>.<key>``); an off-policy algorithm adds its
replay buffer (e.g. ``replay.observations`` ``(N, 6)``, ``replay.actions`` ``(N, 2)``, … with its
position and fullness as card fields). Every generator is reseeded at the start of each unit, so
the state needs no random-generator states.

Non-learning references (a heuristic follower, a motionless learner) implement the same protocol
with no tensors: ``train_unit`` only counts steps and ``batch_policy`` ignores the tensors (any
object with ``count`` and a batched ``act(observations) -> actions`` is a :class:`BatchPolicy`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel

Progress = Callable[[int], None]
"""Called after every training step with the steps done so far in the unit."""
RowLog = Callable[[Mapping[str, Any]], None]
"""Receives one training-log row (see :meth:`Learner.train_unit`)."""


@runtime_checkable
class BatchPolicy(Protocol):
    """P deterministic policies acting together (for evaluation).

    :meth:`act` maps observations ``(P, n, 6)`` (the layout of
    :func:`conbots_cli.board.observation.encode_observation`) to actions ``(P, n, 2)`` in board units per
    step, within [−2, 2]; row p of the result must not depend on the other rows, nor on n.
    """

    @property
    def count(self) -> int:
        """P, the number of policies."""

    def act(self, observations: NDArray[np.float64]) -> NDArray[np.float64]:
        """Actions ``(P, n, 2)`` for observations ``(P, n, 6)``."""


@dataclass
class LearnerState:
    """A learner's resumable state: ``tensors`` (name → contiguous CPU ``torch.Tensor``, written to
    ``.safetensors``) and ``card`` (JSON-ready fields for the snapshot's card). ``card`` holds at
    least ``steps`` (environment steps trained so far) and ``updates`` (gradient steps so far)."""

    tensors: dict[str, Any]
    card: dict[str, Any] = field(default_factory=dict)


class Learner(Protocol):
    """One learner being trained in one environment (built by :meth:`LearnerAlgorithm.build`)."""

    @property
    def steps(self) -> int:
        """Environment steps trained so far."""

    def train_unit(
        self, steps: int, torch_seed: int, env_seed: int, progress: Progress | None = None, log: RowLog | None = None
    ) -> int:
        """Train one game unit of ``steps`` steps (an algorithm may round up, see
        :meth:`LearnerAlgorithm.unit_granularity`): reseed the global generators with
        ``torch_seed`` for the unit (restoring them afterwards) and reset the environment with
        ``env_seed``. ``log`` (optional) receives training-log rows, dicts of the columns of
        :data:`conbots_cli.runtime.training_log.LEARNER_COLUMNS` but ``unit``; logging must not
        change any number of the training. Returns the steps trained."""

    def state(self) -> LearnerState:
        """The resumable state (a copy, safe to keep)."""

    def load_state(self, state: LearnerState, where: str) -> None:
        """Restore :meth:`state` output; :class:`ConbotsError` starting with ``where`` when it
        does not fit this learner."""

    def close(self) -> None:
        """Release the environment."""


class LearnerAlgorithm(Protocol):
    """A learner algorithm (see the module docstring).

    Attributes:
        name: Lowercase identifier: ``algo = NAME`` in a run config, and the name of its
            hyper-parameter table.
        source: Where it comes from, in one phrase (``"stable-baselines3 A2C"``).
        hyperparameters: A pydantic model of its hyper-parameters; the defaults are the
            algorithm's own.
    """

    name: str
    source: str
    hyperparameters: type[BaseModel]

    def unit_granularity(self, params: BaseModel) -> int:
        """The number of steps a game unit is rounded up to a multiple of (A2C: ``n_steps``; 1 when
        a unit trains exactly the steps asked for)."""

    def build(self, env: Any, params: BaseModel, seed: int) -> Learner:
        """A fresh learner in ``env`` with hyper-parameters ``params``, its initial weights drawn
        from ``seed``."""

    def batch_policy(self, states: Sequence[Mapping[str, Any]]) -> BatchPolicy:
        """The deterministic policies of P learners from their :attr:`LearnerState.tensors`
        (torch tensors or numpy arrays), in order; ``ValueError`` when they do not fit."""


__all__ = ["BatchPolicy", "Learner", "LearnerAlgorithm", "LearnerState", "Progress", "RowLog"]
