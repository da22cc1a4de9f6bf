"""Batched SAC: N SB3-style SAC learners trained together, one batched forward and update per step.

:class:`BatchedSAC` is N learners of stable-baselines3's SAC (the ``sac`` entry and its named
variants such as ``sac-fast``, any :class:`~conbots_cli.learners.sac.SACConfig`) with stacked
weights (:mod:`conbots_cli.learners.population.stacked`: one ``torch.baddbmm`` per layer for all N)
on a population board (:class:`conbots_cli.board.population.PopulationBoard`). SB3's SAC math, step
by step as ``SAC.train()`` and ``OffPolicyAlgorithm.collect_rollouts`` do it:

* actor: ReLU MLP (``net_arch``, SB3's default 256-256) → mean and log σ (clamped to [−20, 2]),
  tanh-squashed Gaussian with log-probability correction log(1 − tanh² + 1e−6); actions scaled to
  [−1, 1] in the replay buffer and rescaled to [−2, 2] for the board (SB3's float32
  ``scale_action``/``unscale_action`` round trip);
* twin critics on (observation, action) with a target copy updated by Polyak averaging (τ) every
  ``target_update_interval`` gradient steps of a training phase; the target is
  r + (1 − done)·γ·(min Q_target − α·log π) with a time limit not counted as done;
* entropy coefficient α learned (``ent_coef = "auto"`` or ``"auto_<initial>"``, target entropy
  −dim(A) = −2 unless set) or fixed; Adam (lr ``learning_rate``) for actor, critics and log α, one
  per learner (per-learner step counts);
* ``learning_starts`` warm-up steps of uniform random actions, then a training phase of
  ``gradient_steps`` gradient steps (−1: as many as the phase's steps) after every ``train_freq``
  environment steps once a learner's step count exceeds ``learning_starts``; a game unit is rounded
  up to a multiple of ``train_freq``.

Random streams. Learner n draws from its own generators, seeded at the start of every unit with
its ``torch_seed`` exactly as SB3 seeds the global ones (``set_random_seed`` and the action space's
``seed``): warm-up actions from a ``Box(−2, 2, (2,))`` seeded with it, replay indices from
``np.random.RandomState(torch_seed)`` (SB3's ``np.random.randint``), policy noise from a
``torch.Generator`` (SB3's ``normal_`` on the global one), in SB3's order and shapes. Its initial
weights are those SB3 draws for ``SACAlgorithm.build(env, params, seed)`` (the same ``SACPolicy``
built under the same seed: byte-identical, tested). So a batched learner follows SB3's random
numbers exactly and differs from SB3 only in float rounding (stacked vs single matrix products),
and its numbers do not depend on N or on the other learners.

State: :meth:`BatchedSAC.state` writes the tensors and card of
:class:`~conbots_cli.learners.off_policy.OffPolicyLearner` (``policy.actor.*``, ``policy.critic.*``,
``policy.critic_target.*``, ``optimizer.<part>.<i>.<key>``, ``extra.log_ent_coef``, ``replay.*``,
card ``steps``, ``updates``, ``episodes``, ``optimizers``, ``replay``), so snapshots, evaluation
(``SACAlgorithm.batch_policy``) and resume read them unchanged, and an SB3 learner's snapshot loads
into a batched learner and back.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from numpy.typing import NDArray

from conbots_cli.board import physics
from conbots_cli.learners.population.replay import PopulationReplay
from conbots_cli.learners.population.sac_state import SACLayout, initial_weights, learner_state, load_learner_state
from conbots_cli.learners.population.stacked import StackedAdam, linear, polyak, put_rows, take_rows
from conbots_cli.learners.reward_transforms import transform_rewards
from conbots_cli.learners.sac import SACConfig
from conbots_cli.learners.sb3_common import RowSink, _Window
from conbots_cli.runtime.training_log import ROW_STEPS

Tensor = torch.Tensor
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0
SQUASH_EPSILON = 1e-6
LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))
ACTION_LOW = np.full(2, -physics.ACTION_LIMIT, dtype=np.float32)
ACTION_HIGH = np.full(2, physics.ACTION_LIMIT, dtype=np.float32)


def scale_action(action: NDArray[np.float32]) -> NDArray[np.float32]:
    """SB3's ``scale_action``: board units [−2, 2] → [−1, 1], float32."""
    return 2.0 * ((action - ACTION_LOW) / (ACTION_HIGH - ACTION_LOW)) - 1.0


def unscale_action(scaled: NDArray[np.float32]) -> NDArray[np.float32]:
    """SB3's ``unscale_action``: [−1, 1] → board units [−2, 2], float32."""
    return ACTION_LOW + (0.5 * (scaled + 1.0) * (ACTION_HIGH - ACTION_LOW))


def squashed_sample(mean: Tensor, log_std: Tensor, eps: Tensor) -> tuple[Tensor, Tensor]:
    """SB3's ``SquashedDiagGaussianDistribution.log_prob_from_params`` with the noise ``eps`` given:
    actions tanh(μ + ε·σ) ``(M, B, 2)`` and their log-probability ``(M, B)``."""
    std = torch.ones_like(mean) * log_std.exp()
    gaussian = mean + eps * std
    actions = torch.tanh(gaussian)
    log_prob = -((gaussian - mean) ** 2) / (2 * std**2) - std.log() - LOG_SQRT_2PI
    log_prob = log_prob.sum(dim=-1)
    log_prob = log_prob - torch.sum(torch.log(1 - actions**2 + SQUASH_EPSILON), dim=-1)
    return actions, log_prob


class BatchedSAC:
    """N SAC learners trained together (module docstring); learner n starts from the initial
    weights of ``init_seeds[n]``. Implements the engine's
    :class:`~conbots_cli.learners.population.PopulationLearners`."""

    def __init__(self, params: SACConfig, init_seeds: Sequence[int]) -> None:
        self.params = params
        seeds = [int(seed) for seed in init_seeds]
        if not seeds:
            raise ValueError("BatchedSAC: no learners (init_seeds is empty)")
        self.layout = SACLayout.of(params)
        weights = initial_weights(params, seeds)
        self.actor: list[Tensor] = weights["actor"]
        self.critic: list[Tensor] = weights["critic"]
        self.critic_target: list[Tensor] = weights["critic_target"]
        self.groups: dict[str, Any] = weights["groups"]
        lr = float(params.learning_rate)
        self.actor_adam = StackedAdam(self.actor, lr)
        self.critic_adam = StackedAdam(self.critic, lr)
        count = len(seeds)
        self.auto_entropy = isinstance(params.ent_coef, str)
        initial = float(params.ent_coef.split("_")[1]) if self.auto_entropy and "_" in params.ent_coef else 1.0
        if self.auto_entropy:
            self.log_ent_coef = torch.log(torch.ones(count, 1) * initial)
            self.ent_adam: StackedAdam | None = StackedAdam([self.log_ent_coef], lr)
        else:
            self.log_ent_coef = torch.zeros(count, 1)
            self.ent_adam = None
        self.fixed_ent_coef = torch.tensor(float(params.ent_coef) if not self.auto_entropy else 0.0)
        self.target_entropy = -2.0 if params.target_entropy == "auto" else float(params.target_entropy)
        self.replay = PopulationReplay(count, params.buffer_size)
        self.num_timesteps = np.zeros(count, dtype=np.int64)
        self.updates = np.zeros(count, dtype=np.int64)
        self.episodes = np.zeros(count, dtype=np.int64)
        self._noise: list[torch.Generator] = []
        self._indices: list[np.random.RandomState] = []
        self._spaces: list[spaces.Box] = []
        self._logging = False

    @property
    def count(self) -> int:
        """N, the number of learners."""
        return int(self.num_timesteps.shape[0])

    # -- networks ------------------------------------------------------------------------------

    def _actor(self, params: Sequence[Tensor], obs: Tensor) -> tuple[Tensor, Tensor]:
        """Mean and clamped log σ ``(M, B, 2)`` of observations ``(M, B, 6)``."""
        x = obs
        hidden = len(params) // 2 - 2
        for i in range(hidden):
            x = torch.relu(linear(x, params[2 * i], params[2 * i + 1]))
        mean = linear(x, params[-4], params[-3])
        log_std = torch.clamp(linear(x, params[-2], params[-1]), LOG_STD_MIN, LOG_STD_MAX)
        return mean, log_std

    def _critic(self, params: Sequence[Tensor], obs: Tensor, actions: Tensor) -> Tensor:
        """Both critics' Q ``(M, 2, B, 1)`` of observations ``(M, B, 6)`` and actions ``(M, B, 2)``
        in [−1, 1]; critic layers are stacked ``(M, 2, in, out)``."""
        x = torch.cat([obs, actions], dim=-1)
        m, b, width = x.shape
        x = x.unsqueeze(1).expand(m, 2, b, width).reshape(2 * m, b, width)
        layers = len(params) // 2
        for i in range(layers):
            weight, bias = params[2 * i], params[2 * i + 1]
            x = linear(x, weight.reshape(2 * m, *weight.shape[2:]), bias.reshape(2 * m, bias.shape[-1]))
            if i < layers - 1:
                x = torch.relu(x)
        return x.view(m, 2, b, 1)

    def _noise_for(self, rows: NDArray[np.int64], shape: tuple[int, ...]) -> Tensor:
        """Standard normal noise ``(M, *shape)`` from each learner's own generator (SB3's
        ``torch.empty(shape).normal_()``)."""
        return torch.stack([torch.empty(shape).normal_(generator=self._noise[int(n)]) for n in rows])

    # -- acting --------------------------------------------------------------------------------

    def _actions(self, obs: NDArray[np.float32], warm: NDArray[np.bool_]) -> NDArray[np.float32]:
        """SB3's ``_sample_action`` for every learner: scaled actions ``(N, 2)`` in [−1, 1]
        (uniform warm-up actions where ``warm``, else the stochastic policy's)."""
        unscaled = np.empty((self.count, 2), dtype=np.float32)
        for n in np.flatnonzero(warm):
            unscaled[n] = self._spaces[n].sample()
        acting = np.flatnonzero(~warm)
        if acting.size:
            rows = torch.from_numpy(acting)
            with torch.no_grad():
                params = self.actor if acting.size == self.count else [p.detach()[rows] for p in self.actor]
                mean, log_std = self._actor(params, torch.from_numpy(obs[acting]).unsqueeze(1))
                actions, _ = squashed_sample(mean, log_std, self._noise_for(acting, (1, 2)))
            unscaled[acting] = unscale_action(actions[:, 0].numpy())
        return scale_action(unscaled)

    # -- training ------------------------------------------------------------------------------

    def _sample(self, rows: NDArray[np.int64]) -> dict[str, Tensor]:
        """A replay batch per learner of ``rows``, indices from each learner's own generator."""
        bounds = self.replay.upper_bounds()
        size = self.params.batch_size
        indices = np.stack([self._indices[int(n)].randint(0, bounds[n], size=size) for n in rows])
        batch = self.replay.sample(indices, rows)
        return {name: torch.from_numpy(value) for name, value in batch.items()}

    def _entropy_step(self, rows: Tensor | None, log_prob: Tensor) -> Tensor:
        """Update log α (learned coefficient) and return α ``(M, 1, 1)`` as it was before."""
        m = log_prob.shape[0]
        if self.ent_adam is None:
            return self.fixed_ent_coef.expand(m, 1, 1)
        (log_ent,) = take_rows([self.log_ent_coef], rows, requires_grad=True)
        ent_coef = torch.exp(log_ent.detach()).view(m, 1, 1)
        loss = -(log_ent.view(m, 1, 1) * (log_prob + self.target_entropy).detach()).mean(dim=(1, 2))
        (grad,) = torch.autograd.grad(loss.sum(), [log_ent])
        self.ent_adam.step([log_ent], [grad], rows)
        put_rows([self.log_ent_coef], [log_ent], rows)
        log_ent.requires_grad_(False)
        return ent_coef

    def _gradient_step(self, rows: Tensor | None, batch: dict[str, Tensor], eps: Tensor, next_eps: Tensor, do_polyak: bool) -> dict[str, Tensor]:
        """One SB3 ``SAC.train()`` gradient step of learners ``rows`` (all when None) on ``batch``
        with the policy noise ``eps`` (observations) and ``next_eps`` (next observations), each
        ``(M, B, 2)``. Returns the per-learner losses ``(M,)`` (detached)."""
        actor = take_rows(self.actor, rows, requires_grad=True)
        critic = take_rows(self.critic, rows, requires_grad=True)
        target = take_rows(self.critic_target, rows)
        obs, m = batch["observations"], batch["observations"].shape[0]
        actions_pi, log_prob = squashed_sample(*self._actor(actor, obs), eps)
        log_prob = log_prob.unsqueeze(-1)
        ent_coef = self._entropy_step(rows, log_prob)
        with torch.no_grad():
            next_actions, next_log_prob = squashed_sample(*self._actor(actor, batch["next_observations"]), next_eps)
            next_q = self._critic(target, batch["next_observations"], next_actions)
            next_q = torch.minimum(next_q[:, 0], next_q[:, 1]) - ent_coef * next_log_prob.unsqueeze(-1)
            target_q = batch["rewards"] + (1 - batch["dones"]) * self.params.gamma * next_q
        current = self._critic(critic, obs, batch["actions"])
        critic_loss = 0.5 * (((current[:, 0] - target_q) ** 2).mean(dim=(1, 2)) + ((current[:, 1] - target_q) ** 2).mean(dim=(1, 2)))
        grads = torch.autograd.grad(critic_loss.sum(), critic)
        norms = {"critic_grad_norm": _grad_norms(grads)} if self._logging else {}
        self.critic_adam.step(critic, grads, rows)
        q_pi = self._critic(critic, obs, actions_pi)
        actor_loss = (ent_coef * log_prob - torch.minimum(q_pi[:, 0], q_pi[:, 1])).mean(dim=(1, 2))
        grads = torch.autograd.grad(actor_loss.sum(), actor)
        if self._logging:
            norms["grad_norm"] = _grad_norms(grads)
        self.actor_adam.step(actor, grads, rows)
        if do_polyak:
            polyak(critic, target, self.params.tau)
        put_rows(self.actor, actor, rows)
        put_rows(self.critic, critic, rows)
        put_rows(self.critic_target, target, rows)
        for tensor in self.actor + self.critic:
            tensor.requires_grad_(False)
        return {"actor_loss": actor_loss.detach(), "critic_loss": critic_loss.detach(), "ent_coef": ent_coef.detach().view(m), **norms}

    def _train(self, gradient_steps: int, due: NDArray[np.bool_]) -> list[dict[str, Tensor]]:
        """SB3's ``train(gradient_steps, batch_size)`` for the learners ``due``; returns each
        gradient step's losses and coefficient (``(M,)`` per learner due)."""
        rows = np.flatnonzero(due)
        selected = None if rows.size == self.count else torch.from_numpy(rows)
        size = self.params.batch_size
        losses = []
        for step in range(gradient_steps):
            batch = self._sample(rows)
            eps = self._noise_for(rows, (size, 2))
            next_eps = self._noise_for(rows, (size, 2))
            polyak_now = step % self.params.target_update_interval == 0
            losses.append(self._gradient_step(selected, batch, eps, next_eps, polyak_now))
        self.updates[rows] += gradient_steps
        return losses

    def _seed_unit(self, torch_seeds: Sequence[int]) -> None:
        seeds = [int(seed) for seed in torch_seeds]
        if len(seeds) != self.count:
            raise ValueError(f"torch_seeds: {len(seeds)} seeds for {self.count} learners")
        self._noise = [torch.Generator().manual_seed(seed) for seed in seeds]
        self._indices = [np.random.RandomState(seed) for seed in seeds]
        self._spaces = []
        for seed in seeds:
            space = spaces.Box(-physics.ACTION_LIMIT, physics.ACTION_LIMIT, shape=(2,), dtype=np.float32)
            space.seed(seed)
            self._spaces.append(space)

    def train_unit(
        self,
        board: Any,
        steps: int,
        torch_seeds: Sequence[int],
        env_seeds: Sequence[int],
        progress: Callable[[int], None] | None = None,
        log: Callable[[int, dict[str, Any]], None] | None = None,
    ) -> int:
        """Train one game unit of ``steps`` steps (rounded up to a multiple of ``train_freq``) for
        every learner on ``board`` (a population board of N learners: ``reset(env_seeds)``, then
        ``step``); learner n's random numbers come from ``torch_seeds[n]`` (module docstring).
        ``progress(done)`` is called after every step. ``log(n, row)`` (optional; the engine's
        :data:`~conbots_cli.learners.population.LogSink`) receives learner n's training-log rows as
        the SB3 engine writes them (:class:`UnitLog`); logging changes no number. Returns the steps
        trained per learner."""
        freq = int(self.params.train_freq)
        phases = -(-int(steps) // freq)
        self._seed_unit(torch_seeds)
        obs = np.asarray(board.reset(list(env_seeds)), dtype=np.float32)
        gradient_steps = int(self.params.gradient_steps) if self.params.gradient_steps >= 0 else freq
        rows_log = None if log is None else UnitLog([_sink(log, n) for n in range(self.count)], self.count)
        self._logging = rows_log is not None
        done_steps = 0
        for _ in range(phases):
            if rows_log is not None:
                rows_log.phase_start(self.num_timesteps, self.updates)
            for _ in range(freq):
                scaled = self._actions(obs, self.num_timesteps < self.params.learning_starts)
                actions = unscale_action(scaled)
                new_obs, rewards, terminated, truncated, final = board.step(actions)
                dones = np.asarray(terminated, dtype=bool) | np.asarray(truncated, dtype=bool)
                self.num_timesteps += 1
                learned = transform_rewards(rewards, self.params.reward_transform)  # docs/learners.md
                self.replay.add(obs, final, scaled, learned, dones, np.asarray(truncated, dtype=bool) & ~np.asarray(terminated, dtype=bool))
                self.episodes += dones
                if rows_log is not None:
                    rows_log.step(learned, actions, dones)
                obs = np.asarray(new_obs, dtype=np.float32)
                done_steps += 1
                if progress is not None:
                    progress(done_steps)
            due = self.num_timesteps > self.params.learning_starts
            if gradient_steps > 0 and due.any():
                losses = self._train(gradient_steps, due)
                if rows_log is not None:
                    rows_log.trained(np.flatnonzero(due), losses)
        if rows_log is not None:
            rows_log.finish(self.num_timesteps, self.updates)
        self._logging = False
        return done_steps

    # -- state ---------------------------------------------------------------------------------

    def state(self, index: int) -> Any:
        """Learner ``index``'s :class:`~conbots_cli.learners.protocol.LearnerState` (a copy), in
        :class:`~conbots_cli.learners.off_policy.OffPolicyLearner`'s tensors and card."""
        return learner_state(self, index)

    def load_state(self, index: int, state: Any, where: str) -> None:
        """Restore learner ``index`` from a batched or an SB3 SAC learner's state;
        :class:`~conbots_cli.errors.ConbotsError` starting with ``where`` when it does not fit."""
        load_learner_state(self, index, state, where)


def _sink(log: Callable[[int, dict[str, Any]], None], index: int) -> RowSink:
    """Learner ``index``'s row sink of the engine's ``log(n, row)``."""
    return lambda row: log(index, dict(row))


def _grad_norms(grads: Sequence[Tensor]) -> Tensor:
    """Each learner's gradient norm ``(M,)`` over all tensors of one optimizer (SB3's log: the
    square root of the summed squares of every parameter's gradient)."""
    return torch.sqrt(sum(g.detach().square().flatten(1).sum(dim=1) for g in grads))  # type: ignore[arg-type]


class UnitLog:
    """The training-log rows of one unit, learner by learner, as the SB3 engine's callback
    (:func:`conbots_cli.learners.sb3_common.training_callback`) writes them for SAC: a row when a
    training phase starts after at least :data:`~conbots_cli.runtime.training_log.ROW_STEPS` steps
    and one at the unit's end; rewards (the ones learned from, as SB3's wrapped environment gives
    them: float32), returns of the episodes ending in the row, the board actions' mean and SD, the
    means of each phase's actor loss, critic loss and entropy coefficient, and the gradient norms
    of every gradient step."""

    def __init__(self, sinks: Sequence[RowSink | None], count: int) -> None:
        if len(sinks) != count:
            raise ValueError(f"logs: {len(sinks)} sinks for {count} learners")
        self.sinks = list(sinks)
        self.windows = [_Window() for _ in sinks]
        self.returns = np.zeros(count)
        self.window_steps = 0

    def _emit(self, steps: NDArray[np.int64], updates: NDArray[np.int64]) -> None:
        for n, sink in enumerate(self.sinks):
            if sink is not None:
                sink(self.windows[n].row(int(steps[n]), int(updates[n])))
        self.windows = [_Window() for _ in self.sinks]
        self.window_steps = 0

    def phase_start(self, steps: NDArray[np.int64], updates: NDArray[np.int64]) -> None:
        if self.window_steps >= ROW_STEPS:
            self._emit(steps, updates)

    def step(self, rewards: NDArray[np.float64], actions: NDArray[np.float32], dones: NDArray[np.bool_]) -> None:
        rewards = np.asarray(rewards, dtype=np.float32).astype(np.float64)
        for n, window in enumerate(self.windows):
            window.rewards.append(float(rewards[n]))
            window.actions.append(np.asarray(actions[n], dtype=float).reshape(-1))
            self.returns[n] += float(rewards[n])
            if dones[n]:
                window.returns.append(float(self.returns[n]))
                self.returns[n] = 0.0
        self.window_steps += 1

    def trained(self, rows: NDArray[np.int64], losses: Sequence[dict[str, Tensor]]) -> None:
        for column, key in (("policy_loss", "actor_loss"), ("value_loss", "critic_loss"), ("ent_coef", "ent_coef")):
            means = np.mean([step[key].double().numpy() for step in losses], axis=0)
            for position, n in enumerate(rows):
                self.windows[n].records[column].append(float(means[position]))
        for column in ("grad_norm", "critic_grad_norm"):
            for step in losses:
                for position, n in enumerate(rows):
                    self.windows[n].records[column].append(float(step[column][position]))

    def finish(self, steps: NDArray[np.int64], updates: NDArray[np.int64]) -> None:
        if self.window_steps:
            self._emit(steps, updates)


def population_sac(params: SACConfig, init_seeds: Sequence[int]) -> BatchedSAC:
    """The ``population`` hook of the SAC entries: N batched learners from ``init_seeds``."""
    return BatchedSAC(params, init_seeds)


__all__ = ["BatchedSAC", "UnitLog", "population_sac", "scale_action", "squashed_sample", "unscale_action"]
