"""Population training: N learners of one algorithm trained together, one batched step for all.

An algorithm opts in with an optional method on its entry (the
:class:`~conbots_cli.learners.protocol.LearnerAlgorithm` of the registry)::

    def population(self, params, init_seeds: Sequence[int]) -> PopulationLearners: ...
    def population_supports(self, params) -> bool: ...   # optional; True when absent

``population`` returns :class:`PopulationLearners` for ``len(init_seeds)`` learners whose initial
weights are exactly those ``build(env, params, seed)`` gives for each seed. The engine
(:mod:`conbots_cli.learners.population.engine`) builds the batched board, calls
:meth:`PopulationLearners.train_unit` once per game unit for all learners, and saves and loads
each learner's :class:`~conbots_cli.learners.protocol.LearnerState` in the algorithm's usual
snapshot tensors, so evaluation and resume read them unchanged.

The rule every implementation keeps: learner n's numbers depend only on its own state, its own
seeds and its own board rows — never on N, on its position or on the other learners.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from conbots_cli.learners.protocol import LearnerState

PopulationProgress = Callable[[int], None]
"""Called after every population step with the steps done so far in the unit (all learners)."""
LogSink = Callable[[int, dict[str, Any]], None]
"""``log(n, row)``: a training-log row of learner n (:data:`conbots_cli.runtime.training_log.LEARNER_COLUMNS`)."""


class Board(Protocol):
    """N learner environments stepped together (:class:`conbots_cli.board.population.PopulationBoard`
    or :class:`conbots_cli.learners.population.loop_board.LoopBoard`)."""

    def reset(self, env_seeds: Sequence[int]) -> NDArray[np.float32]:
        """Reset learner n with ``env_seeds[n]``; observations ``(N, 6)``."""

    def step(self, actions: NDArray[Any]) -> tuple[Any, Any, Any, Any, Any]:
        """Actions ``(N, 2)`` → ``(obs (N, 6) float32, reward (N,) float64, terminated (N,) bool,
        truncated (N,) bool, final_obs (N, 6) float32)``; a finished episode is reset at once
        (``obs`` is then the new episode's, ``final_obs`` the last of the old one), like SB3's
        ``DummyVecEnv``."""


class PopulationLearners(Protocol):
    """N learners being trained together (module docstring)."""

    @property
    def count(self) -> int:
        """N."""

    def train_unit(
        self,
        board: Board,
        steps: int,
        torch_seeds: Sequence[int],
        env_seeds: Sequence[int],
        progress: PopulationProgress | None = None,
        log: LogSink | None = None,
    ) -> int:
        """Train one game unit of ``steps`` steps (rounded up like the algorithm's
        ``unit_granularity``) for every learner: ``board.reset(env_seeds)``, learner n draws its
        random numbers from ``torch_seeds[n]`` only. ``log`` (optional to implement: the engine
        passes it only when ``train_unit`` takes it) receives training-log rows. Returns the
        steps trained per learner."""

    def state(self, index: int) -> LearnerState:
        """Learner ``index``'s resumable state, in the algorithm's snapshot tensors (a copy)."""

    def load_state(self, index: int, state: LearnerState, where: str) -> None:
        """Restore learner ``index`` from ``state``; :class:`ConbotsError` starting with ``where``
        when it does not fit."""


def has_population(algorithm: Any, params: Any) -> bool:
    """Whether ``algorithm`` has a batched implementation for ``params``."""
    if not callable(getattr(algorithm, "population", None)):
        return False
    supports = getattr(algorithm, "population_supports", None)
    return True if supports is None else bool(supports(params))


__all__ = ["Board", "LogSink", "PopulationLearners", "PopulationProgress", "has_population"]
