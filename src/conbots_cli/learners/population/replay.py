"""N replay buffers side by side: SB3's ``ReplayBuffer`` (one environment, no memory optimisation)
for every learner of a population, in stacked numpy arrays.

Learner n's buffer behaves exactly as the SB3 buffer of a learner trained alone: a ring of
``buffer_size`` rows written at ``pos[n]`` (``full[n]`` once it wrapped), sampled uniformly over its
filled rows with indices the caller draws from learner n's own generator (SB3 draws them from
numpy's global generator with ``np.random.randint(0, upper_bound, size=batch_size)``;
:meth:`PopulationReplay.upper_bounds` is that bound). Stored, as SB3 stores them, in float32:
``observations`` and ``next_observations`` ``(6,)``, ``actions`` ``(2,)`` scaled to [−1, 1],
``rewards``, ``dones`` (terminated or truncated) and ``timeouts`` (truncated, not terminated); a
sample's ``dones`` are ``dones · (1 − timeouts)``, SB3's rule that a time limit is no terminal state.

Memory: rows are allocated as they are filled (doubling, up to ``buffer_size``), not all at once —
20 learners with SB3's default 1 000 000 rows would otherwise take 1.4 GB before the first step.
The numbers do not depend on it.

The state of one learner (:meth:`PopulationReplay.state`) is what
:func:`conbots_cli.learners.off_policy.replay_state` writes for an SB3 learner: ``replay.<field>``
for the filled rows only and card fields ``pos``, ``full``, ``buffer_size``; so snapshots of
batched and of SB3 learners are interchangeable.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from conbots_cli.errors import ConbotsError
from conbots_cli.learners.off_policy import REPLAY_FIELDS, REPLAY_PREFIX

OBS_SIZE = 6
ACTION_SIZE = 2
_WIDTHS: dict[str, int | None] = {
    "observations": OBS_SIZE,
    "next_observations": OBS_SIZE,
    "actions": ACTION_SIZE,
    "rewards": None,
    "dones": None,
    "timeouts": None,
}
"""Row width of each field (``None``: one number per row)."""
FIRST_CAPACITY = 2048


class PopulationReplay:
    """``count`` SB3 replay buffers of ``buffer_size`` rows each (module docstring)."""

    def __init__(self, count: int, buffer_size: int) -> None:
        self.count = int(count)
        self.buffer_size = int(buffer_size)
        self.pos = np.zeros(self.count, dtype=np.int64)
        self.full = np.zeros(self.count, dtype=bool)
        self.capacity = 0
        self.arrays: dict[str, NDArray[np.float32]] = {}
        self._grow(min(self.buffer_size, FIRST_CAPACITY))

    def _grow(self, rows: int) -> None:
        """Make room for at least ``rows`` rows per learner (at most ``buffer_size``)."""
        rows = min(self.buffer_size, max(rows, 2 * self.capacity))
        if rows <= self.capacity:
            return
        for name, width in _WIDTHS.items():
            shape = (self.count, rows) if width is None else (self.count, rows, width)
            grown = np.zeros(shape, dtype=np.float32)
            if self.capacity:
                grown[:, : self.capacity] = self.arrays[name]
            self.arrays[name] = grown
        self.capacity = rows

    def add(
        self,
        observations: NDArray[np.floating],
        next_observations: NDArray[np.floating],
        actions: NDArray[np.floating],
        rewards: NDArray[np.floating],
        dones: NDArray[np.bool_],
        timeouts: NDArray[np.bool_],
    ) -> None:
        """One transition per learner: observations ``(N, 6)``, actions ``(N, 2)`` in [−1, 1],
        rewards, dones and timeouts ``(N,)`` (all cast to float32 as SB3 does)."""
        needed = int(self.pos.max()) + 1
        if needed > self.capacity:
            self._grow(needed)
        rows = np.arange(self.count)
        values = {
            "observations": observations, "next_observations": next_observations, "actions": actions,
            "rewards": rewards, "dones": dones, "timeouts": timeouts,
        }
        for name, value in values.items():
            self.arrays[name][rows, self.pos] = np.asarray(value, dtype=np.float32)
        self.pos += 1
        wrapped = self.pos == self.buffer_size
        self.full |= wrapped
        self.pos[wrapped] = 0

    def upper_bounds(self) -> NDArray[np.int64]:
        """Rows each learner samples from ``(N,)``: ``buffer_size`` when full, else ``pos``."""
        return np.where(self.full, self.buffer_size, self.pos)

    def sample(self, indices: NDArray[np.int64], rows: NDArray[np.int64] | None = None) -> dict[str, NDArray[np.float32]]:
        """The transitions at ``indices`` ``(M, B)`` of learners ``rows`` ``(M,)`` (default all):
        ``observations``, ``next_observations`` ``(M, B, 6)``, ``actions`` ``(M, B, 2)``,
        ``rewards`` and ``dones`` (``dones · (1 − timeouts)``) ``(M, B, 1)``."""
        learners = (np.arange(self.count) if rows is None else rows)[:, None]
        a = self.arrays
        dones = a["dones"][learners, indices] * (1 - a["timeouts"][learners, indices])
        return {
            "observations": a["observations"][learners, indices],
            "next_observations": a["next_observations"][learners, indices],
            "actions": a["actions"][learners, indices],
            "rewards": a["rewards"][learners, indices][..., None],
            "dones": dones[..., None],
        }

    def state(self, index: int) -> tuple[dict[str, Any], dict[str, Any]]:
        """Learner ``index``'s filled rows as tensors ``replay.<field>`` and its card data
        (the layout of :func:`conbots_cli.learners.off_policy.replay_state`)."""
        import torch  # lazily: the CLI starts without torch

        filled = self.buffer_size if self.full[index] else int(self.pos[index])
        tensors = {
            REPLAY_PREFIX + name: torch.from_numpy(np.ascontiguousarray(self.arrays[name][index, :filled]).copy())
            for name in REPLAY_FIELDS
        }
        card = {"pos": int(self.pos[index]), "full": bool(self.full[index]), "buffer_size": self.buffer_size}
        return tensors, card

    def load(self, index: int, tensors: Mapping[str, Any], card: Mapping[str, Any], where: str) -> None:
        """Restore :meth:`state` output (or an SB3 learner's) into learner ``index``;
        :class:`ConbotsError` starting with ``where`` when it does not fit."""
        info = card or {}
        if info.get("buffer_size") != self.buffer_size:
            raise ConbotsError(f"{where}: replay buffer of {info.get('buffer_size')} rows, the run's config has {self.buffer_size}")
        full = bool(info.get("full", False))
        pos = int(info.get("pos", 0))
        filled = self.buffer_size if full else pos
        arrays = {}
        for name, width in _WIDTHS.items():
            value = tensors.get(REPLAY_PREFIX + name)
            array = None if value is None else np.asarray(value.numpy() if hasattr(value, "numpy") else value)
            expected = (filled,) if width is None else (filled, width)
            if array is None or array.shape != expected:
                raise ConbotsError(f"{where}: replay.{name} has shape {None if array is None else array.shape}, expected {expected}")
            arrays[name] = array
        if filled > self.capacity:
            self._grow(filled)
        for name, array in arrays.items():
            self.arrays[name][index] = 0
            self.arrays[name][index, :filled] = array
        self.pos[index] = pos
        self.full[index] = full


__all__ = ["PopulationReplay"]
