"""Non-learning reference learners: ``heuristic`` (the follower of the reference dynamics) and
``motionless`` (always action 0), as :class:`~conbots_cli.learners.protocol.LearnerAlgorithm`
entries, so that a run, its evaluation and its report can put them beside learners that learn.

Neither has weights: the state is the card's ``steps`` (``updates`` 0) and, for the heuristic, its
force as the tensor ``heuristic.force``; a unit "trains" by counting its steps
(:class:`ReferenceLearner`), the environment is not stepped.

The heuristic follower (docs/dynamics.md; :func:`conbots_cli.board.physics.heuristic_learner_action`)
moves towards the target it sees, a_L = (Ψ̃ − Λ)/‖Ψ̃ − Λ‖ · f (0 where Ψ̃ = Λ), with f drawn from
{1, 2} at every step. A :class:`~conbots_cli.learners.protocol.BatchPolicy` is deterministic and
sees no step index, so the evaluated follower uses **the mean force f = 1.5** (``[heuristic]
force``, any value in (0, 2√2]): every learner and unit acts identically, and the reference is
one deterministic number per episode. (docs/scoring.md's "heuristic follower" draws f per step; its
mean distance is the same to within its spread.)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from conbots_cli.board import physics
from conbots_cli.board.observation import OBSERVATION_SIZE, decode_observation
from conbots_cli.errors import ConbotsError
from conbots_cli.learners.protocol import LearnerState, Progress
from conbots_cli.runtime.config import StrictModel

FloatArray = NDArray[np.float64]
MEAN_FORCE = 1.5
"""The mean of f drawn uniformly from {1, 2}: the evaluated heuristic follower's force."""
FORCE_TENSOR = "heuristic.force"
"""The heuristic learner's one tensor: its force f ``(1,)`` float64, from ``[heuristic] force``."""


class HeuristicConfig(StrictModel):
    """The heuristic follower's force f (board units per step) in evaluation."""

    force: float = Field(MEAN_FORCE, gt=0, le=2 * 2**0.5, description="f of a_L = unit vector · f (mean of {1, 2})")


class MotionlessConfig(StrictModel):
    """The motionless learner has no hyper-parameters."""


class ReferenceLearner:
    """A learner that does not learn: :meth:`train_unit` only counts steps; ``tensors`` are its
    fixed settings (the heuristic's ``heuristic.force`` ``(1,)``; none for the motionless one)."""

    def __init__(self, env: Any, tensors: Mapping[str, Any] | None = None) -> None:
        self.env = env
        self.tensors = dict(tensors or {})
        self._steps = 0

    @property
    def steps(self) -> int:
        return self._steps

    def train_unit(self, steps: int, torch_seed: int, env_seed: int, progress: Progress | None = None, log: Any = None) -> int:
        # no updates, so no training-log rows (``log`` is accepted and left unused)
        self._steps += int(steps)
        if progress is not None:
            progress(int(steps))
        return int(steps)

    def state(self) -> LearnerState:
        return LearnerState({name: value.clone() for name, value in self.tensors.items()}, {"steps": self._steps, "updates": 0})

    def load_state(self, state: LearnerState, where: str) -> None:
        if sorted(state.tensors) != sorted(self.tensors):
            raise ConbotsError(f"{where}: tensors {sorted(state.tensors)}, a {type(self).__name__} of this run has {sorted(self.tensors)}")
        self.tensors = {name: state.tensors[name] for name in self.tensors}
        self._steps = int(state.card.get("steps", 0))

    def close(self) -> None:
        self.env.close()


def _batch(observations: Any, count: int) -> tuple[FloatArray, tuple[int, ...]]:
    x = np.asarray(observations, dtype=np.float64)
    shape = x.shape
    x = x.reshape((1, 1, -1) if x.ndim == 1 else (1, *x.shape) if x.ndim == 2 else x.shape)
    if x.ndim != 3 or x.shape[0] != count or x.shape[2] != OBSERVATION_SIZE:
        raise ValueError(f"observations of shape {shape}: expected ({count}, n, {OBSERVATION_SIZE})")
    return x, shape


def _unbatch(actions: FloatArray, shape: tuple[int, ...]) -> FloatArray:
    return actions[0, 0] if len(shape) == 1 else actions[0] if len(shape) == 2 else actions


class HeuristicPolicy:
    """P heuristic followers with forces ``forces`` ``(P,)``: observations ``(P, n, 6)`` → actions ``(P, n, 2)``."""

    def __init__(self, forces: Sequence[float]) -> None:
        self.forces = np.asarray(forces, dtype=np.float64).reshape(-1)

    @property
    def count(self) -> int:
        return len(self.forces)

    def act(self, observations: Any) -> FloatArray:
        x, shape = _batch(observations, self.count)
        positions = decode_observation(x)
        direction = positions.target - positions.learner
        norm = np.linalg.norm(direction, axis=-1, keepdims=True)
        unit = np.divide(direction, norm, out=np.zeros_like(direction), where=norm > 0)
        return _unbatch(physics.clip_actions(unit * self.forces[:, None, None]), shape)


class MotionlessPolicy:
    """P learners that never move: actions 0."""

    def __init__(self, count: int) -> None:
        self._count = int(count)

    @property
    def count(self) -> int:
        return self._count

    def act(self, observations: Any) -> FloatArray:
        x, shape = _batch(observations, self._count)
        return _unbatch(np.zeros(x.shape[:-1] + (2,)), shape)


class HeuristicAlgorithm:
    """The heuristic follower (module docstring)."""

    name = "heuristic"
    source = "conbots reference: heuristic follower (f = force)"
    hyperparameters = HeuristicConfig

    def unit_granularity(self, params: HeuristicConfig) -> int:
        return 1

    def build(self, env: Any, params: HeuristicConfig, seed: int) -> ReferenceLearner:
        import torch  # lazily: the CLI starts without it

        return ReferenceLearner(env, {FORCE_TENSOR: torch.tensor([float(params.force)], dtype=torch.float64)})

    def batch_policy(self, states: Sequence[Mapping[str, Any]]) -> HeuristicPolicy:
        forces = []
        for state in states:
            if FORCE_TENSOR not in state:
                raise ValueError(f"policy tensor {FORCE_TENSOR!r} is missing")
            value = state[FORCE_TENSOR]
            forces.append(float(np.asarray(value.numpy() if hasattr(value, "numpy") else value).reshape(-1)[0]))
        return HeuristicPolicy(forces)


class MotionlessAlgorithm:
    """The motionless learner (module docstring)."""

    name = "motionless"
    source = "conbots reference: motionless"
    hyperparameters = MotionlessConfig

    def unit_granularity(self, params: MotionlessConfig) -> int:
        return 1

    def build(self, env: Any, params: MotionlessConfig, seed: int) -> ReferenceLearner:
        return ReferenceLearner(env)

    def batch_policy(self, states: Sequence[Mapping[str, Any]]) -> MotionlessPolicy:
        return MotionlessPolicy(len(states))


HEURISTIC_ALGORITHM = HeuristicAlgorithm()
MOTIONLESS_ALGORITHM = MotionlessAlgorithm()

__all__ = [
    "FORCE_TENSOR",
    "HEURISTIC_ALGORITHM",
    "HeuristicAlgorithm",
    "HeuristicConfig",
    "HeuristicPolicy",
    "MEAN_FORCE",
    "MOTIONLESS_ALGORITHM",
    "MotionlessAlgorithm",
    "MotionlessConfig",
    "MotionlessPolicy",
    "ReferenceLearner",
]
