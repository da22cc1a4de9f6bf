"""The rollouts of the batched A2C: buffers, SB3's ``collect_rollouts`` for N learners, the shuffles.

:class:`Rollout` is SB3's ``RolloutBuffer`` with one column per learner, reused from rollout to
rollout, plus what the fused network computed at each step (its activations and outputs, which
the update reuses: :mod:`conbots_cli.learners.population.a2c`). :func:`collect` runs one rollout:
per step one forward pass for all learners (:meth:`StackedActorCritic.step_forward`), the actions
and their clipping (one compiled call), one board step, the bookkeeping (one compiled call).
:func:`unit_shuffles` draws a whole unit's shuffles of the rollout rows, as SB3's per-update
``np.random.permutation`` calls would from the learner's seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
from numpy.typing import NDArray

from conbots_cli.board import physics
from conbots_cli.learners.population import Board, PopulationProgress
from conbots_cli.learners.population.a2c_net import StackedActorCritic
from conbots_cli.learners.population.kernels import legacy_permutations, record_step, sample_actions

ACTION_LIMIT = np.float32(physics.ACTION_LIMIT)


@dataclass
class Rollout:
    """The buffers of one rollout of N learners, ``n_steps`` long; ``observations``, ``actions``
    and the per-step views are numpy views of the tensors the forward pass writes into."""

    observation_tensor: torch.Tensor
    """``(n_steps, N, 6)`` float32: what each learner saw at each step."""
    action_tensor: torch.Tensor
    """``(n_steps, N, 2)``: the sampled actions, unclipped (SB3 stores them so)."""
    hidden_tensor: torch.Tensor
    """``(L, n_steps, 2N, H)``: every hidden layer's tanh output (fused rows)."""
    heads: torch.Tensor
    """``(n_steps, 2N, 2)``: the heads' outputs (row 2n: learner n's action means; 2n + 1, column 0: its value)."""
    clipped: NDArray[np.float32]
    """``(n_steps, N, 2)``: the actions clipped to the action box, as the board got them."""
    rewards: NDArray[np.float32]
    """``(n_steps, N)``: the rewards learned from (with SB3's timeout bootstrap)."""
    env_rewards: NDArray[np.float32]
    """``(n_steps, N)``: the board's rewards (for the log)."""
    episode_starts: NDArray[np.float32]
    dones: NDArray[np.bool_]
    observations: NDArray[np.float32] = field(init=False)
    actions: NDArray[np.float32] = field(init=False)

    @classmethod
    def empty(cls, n_steps: int, count: int, net: StackedActorCritic) -> Rollout:
        zeros = np.zeros((n_steps, count), dtype=np.float32)
        return cls(
            torch.zeros(n_steps, count, net.inputs), torch.zeros(n_steps, count, net.actions),
            torch.zeros(net.depth, n_steps, 2 * count, net.width), torch.zeros(n_steps, 2 * count, net.actions),
            np.zeros((n_steps, count, net.actions), dtype=np.float32), zeros.copy(), zeros.copy(), zeros.copy(),
            np.zeros((n_steps, count), dtype=bool),
        )

    def __post_init__(self) -> None:
        self.observations = self.observation_tensor.numpy()
        self.actions = self.action_tensor.numpy()
        self.hidden: list[torch.Tensor] = list(self.hidden_tensor)
        """One ``(n_steps, 2N, H)`` view of :attr:`hidden_tensor` per hidden layer."""
        steps = self.observation_tensor.shape[0]
        # per step: the forward pass's input and output views, made once
        self.step_inputs = [self.observation_tensor[t].unsqueeze(1) for t in range(steps)]
        self.step_hidden = [[h[t] for h in self.hidden] for t in range(steps)]
        self.step_heads = [self.heads[t] for t in range(steps)]
        self._heads_numpy = self.heads.numpy()

    @property
    def n_steps(self) -> int:
        return int(self.observation_tensor.shape[0])

    @property
    def values(self) -> NDArray[np.float32]:
        """``(n_steps, N)``: V of each observation (a strided view of :attr:`heads`)."""
        steps, rows, actions = self._heads_numpy.shape
        return self._heads_numpy.reshape(steps, rows // 2, 2, actions)[:, :, 1, 0]


def collect(
    net: StackedActorCritic, board: Board, rollout: Rollout, observations: NDArray[np.float32], starts: NDArray[np.bool_],
    noise: torch.Tensor, gamma: float, values: Callable[[NDArray[np.float32]], torch.Tensor], done: int,
    progress: PopulationProgress | None,
) -> tuple[NDArray[np.float32], NDArray[np.bool_], NDArray[np.bool_]]:
    """One rollout of ``len(noise)`` steps (SB3's ``collect_rollouts``) into ``rollout``
    (overwritten), from ``observations`` ``(N, 6)`` and episode ``starts`` ``(N,)``; ``noise``
    ``(n_steps, N, 2)`` the standard-normal action noise, ``values`` V of observations (for SB3's
    timeout bootstrap), ``done`` the unit's steps before this rollout (for ``progress``). Returns
    the next observations, episode starts and last dones."""
    with torch.no_grad():
        # SB3's noise · (ones_like(mean) · exp(log_std)) + mean: the same numbers, the product taken once per rollout
        scaled_noise = (noise * net.params["log_std"].exp()).numpy()
    heads = rollout._heads_numpy
    dones = rollout.dones[0]
    for t in range(noise.shape[0]):
        rollout.observations[t] = observations
        net.step_forward(rollout.step_inputs[t], rollout.step_hidden[t], rollout.step_heads[t])
        clipped = rollout.clipped[t]
        sample_actions(scaled_noise[t], heads[t], ACTION_LIMIT, rollout.actions[t], clipped)
        observations, reward, terminated, truncated, final = board.step(clipped)
        dones = rollout.dones[t]
        if record_step(reward, terminated, truncated, starts, rollout.env_rewards[t], rollout.rewards[t], rollout.episode_starts[t], dones):
            with torch.no_grad():  # SB3's timeout bootstrap: reward += gamma * V(terminal observation)
                boosted = torch.from_numpy(rollout.rewards[t].copy()) + gamma * values(final)
            rollout.rewards[t] = np.where(truncated & ~terminated, boosted.numpy(), rollout.rewards[t])
        observations = np.asarray(observations, dtype=np.float32)
        starts = dones
        if progress is not None:
            progress(done + t + 1)
    return observations, starts.copy(), dones.copy()


def unit_shuffles(seed: int, rollouts: int, n_steps: int) -> NDArray[np.int64]:
    """The orders ``(rollouts, n_steps)`` in which SB3's A2C takes each rollout's rows in a unit
    whose shuffle generator is seeded with ``seed``: the ``rollouts`` successive
    ``numpy.random.RandomState(seed).permutation(n_steps)`` (tested equal), computed from one
    draw of the generator's 32-bit outputs (:func:`~conbots_cli.learners.population.kernels.legacy_permutations`)."""
    generator = np.random.RandomState(int(seed))
    out = np.empty((rollouts, n_steps), dtype=np.int64)
    raw = np.empty(0, dtype=np.uint32)
    while True:  # a draw of 2 outputs per element is nearly always enough; draw more if not
        more = generator.randint(0, 2**32, size=max(64, 2 * rollouts * n_steps), dtype=np.uint32)
        raw = np.concatenate([raw, more])
        if legacy_permutations(raw, n_steps, out) >= 0:
            return out


__all__ = ["ACTION_LIMIT", "Rollout", "collect", "unit_shuffles"]
