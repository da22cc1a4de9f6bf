"""What the board needs of a teacher: a batched policy ``(n, 6) observations → (n, 2) actions``.

A teacher observes 6 numbers in [0, 1] (:mod:`conbots_cli.board.observation`: Υ, Λ and the *true*
target Ψ, / 60) and answers with a displacement of 2 numbers in board units per step, clipped to
[−2, 2]. Everything is batched in numpy: :meth:`BatchTeacher.act` takes ``(n, 6)`` observations and
returns ``(n, 2)`` actions, so one code path serves a gymnasium environment (``n = 1``) and a batch
of evaluation episodes.

Here: the protocol (:class:`BatchTeacher`), the adapter of any per-observation callable
(:class:`CallableTeacher`, :func:`as_batch_teacher`) and the :class:`OracleTeacher`, which is pure
board geometry (walk straight at the target). Trained teachers, their files and the resolution of a
command-line spec (``oracle``, an archive ``.zip``, a teacher directory) are in
:mod:`conbots_cli.teachers`, a stage above the board.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from conbots_cli.board import kernels, physics
from conbots_cli.board.observation import OBSERVATION_SIZE

FloatArray = NDArray[np.float64]

ACTION_SIZE = 2
"""Numbers in one action (x, y displacement in board units per step)."""


class BatchTeacher(ABC):
    """A teacher: ``(n, 6)`` observations in [0, 1] → ``(n, 2)`` actions in board units per step.

    Subclasses implement :meth:`act`, returning actions already clipped to [−2, 2]. Calling the
    teacher accepts one observation ``(6,)`` (returns ``(2,)``) or a batch ``(n, 6)`` (returns
    ``(n, 2)``), so a teacher can be attached wherever a per-observation callable is expected.
    """

    card: dict[str, Any] = {}
    """Provenance of the teacher (see :mod:`conbots_cli.teachers.files`); empty when there is none."""

    @abstractmethod
    def act(self, observations: NDArray[np.floating]) -> FloatArray:
        """Actions ``(n, 2)`` (board units per step, within [−2, 2]) for observations ``(n, 6)``."""

    def __call__(self, observation: ArrayLike) -> FloatArray:
        """Action ``(2,)`` for one observation ``(6,)``, or ``(n, 2)`` for a batch ``(n, 6)``."""
        array = np.asarray(observation, dtype=np.float64)
        if array.shape == (OBSERVATION_SIZE,):
            return self.act(check_observations(array[None, :]))[0]
        return self.act(check_observations(array))


def check_observations(observations: ArrayLike) -> FloatArray:
    """``observations`` as a float64 ``(n, 6)`` array; ``ValueError`` naming the shape otherwise."""
    array = np.asarray(observations, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != OBSERVATION_SIZE:
        raise ValueError(
            f"teacher observations of shape {array.shape}: expected ({OBSERVATION_SIZE},) or (n, {OBSERVATION_SIZE})"
        )
    return array


class CallableTeacher(BatchTeacher):
    """A per-observation callable ``(6,) → 2 numbers`` seen as a :class:`BatchTeacher`.

    The callable is applied row by row; its answers are reshaped to ``(2,)``, checked to be finite
    and clipped to [−2, 2].
    """

    def __init__(self, function: Callable[[NDArray[np.float64]], ArrayLike]) -> None:
        if not callable(function):
            raise ValueError(f"teacher {function!r}: expected a callable mapping a (6,) observation to 2 numbers")
        self.function = function
        self.card = {"kind": "callable", "source": repr(function)}

    def act(self, observations: NDArray[np.floating]) -> FloatArray:
        batch = check_observations(observations)
        actions = np.empty((batch.shape[0], ACTION_SIZE))
        for row, observation in enumerate(batch):
            answer = np.asarray(self.function(observation), dtype=np.float64)
            if answer.size != ACTION_SIZE:
                raise ValueError(f"teacher {self.function!r} returned shape {answer.shape}: expected 2 numbers")
            actions[row] = answer.reshape(ACTION_SIZE)
        if not np.isfinite(actions).all():
            raise ValueError(f"teacher {self.function!r} returned NaN or infinite actions")
        return physics.clip_actions(actions)


def as_batch_teacher(teacher: BatchTeacher | Callable[[NDArray[np.float64]], ArrayLike]) -> BatchTeacher:
    """``teacher`` itself when it is a :class:`BatchTeacher`, else a :class:`CallableTeacher` around it."""
    if isinstance(teacher, BatchTeacher):
        return teacher
    return CallableTeacher(teacher)


class OracleTeacher(BatchTeacher):
    """Moves straight toward the true target: action = clip(Ψ − Υ, −2, 2) in board units.

    A reference teacher that needs no training. Positions are recovered exactly from the float32
    observation (:func:`conbots_cli.board.observation.decode_exact`), which makes the oracle's
    actions exact.
    """

    def __init__(self) -> None:
        self.card = {"kind": "oracle", "source": "oracle"}

    def act(self, observations: NDArray[np.floating]) -> FloatArray:
        # one compiled loop (board/kernels.py), the numbers of
        # clip_actions(decode_exact(observations).target − decode_exact(observations).teacher)
        return kernels.oracle_observed(check_observations(observations))  # type: ignore[no-any-return]

    def __repr__(self) -> str:
        return "OracleTeacher()"


__all__ = ["ACTION_SIZE", "BatchTeacher", "CallableTeacher", "OracleTeacher", "as_batch_teacher", "check_observations"]
