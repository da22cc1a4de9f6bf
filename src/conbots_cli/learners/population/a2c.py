"""Batched SB3-default A2C: N learners in one population, one batched call per layer.

The math is stable-baselines3's ``A2C("MlpPolicy", env)`` (:mod:`conbots_cli.learners.a2c`) with
n_envs = 1 per learner, written over a leading learner axis:

* **Networks.** Per learner, SB3's separate 6 → 64 → 64 tanh MLPs for the policy and the value
  (``mlp_extractor.policy_net`` / ``value_net``), heads ``action_net`` (64 → 2) and ``value_net``
  (64 → 1), a state-independent ``log_std`` (2,), held fused and flat by
  :class:`~conbots_cli.learners.population.a2c_net.StackedActorCritic`: one ``baddbmm`` per layer
  evaluates both MLPs of all N learners; the snapshots keep SB3's names and layout.
* **Initial weights.** Built by SB3 itself: an ``ActorCriticPolicy`` constructed exactly as
  ``A2C`` constructs it, under the learner's ``init`` seed (orthogonal init, gains √2 / 0.01 / 1),
  then copied in. Unit 0 is byte-identical to the SB3 engine's (tested).
* **Rollouts.** ``n_steps`` steps; actions ``noise · std + mean`` (SB3's ``torch.normal``), clipped
  to [−2, 2] for the board, stored unclipped; at a truncation the reward gets
  ``γ · V(final observation)`` (SB3's timeout bootstrap); returns and advantages by SB3's
  ``compute_returns_and_advantage`` in float32, bit for bit (γ 0.99, λ 1). The rollout keeps
  every layer's activations (:class:`Rollout`).
* **Update** (one per rollout): SB3's ``A2C.train`` loss per learner, ``policy_loss + ent_coef ·
  entropy_loss + vf_coef · value_loss`` (:meth:`BatchedA2C.losses`, the reference), its
  gradients written out by hand (:meth:`BatchedA2C.raw_gradients`: autograd's math without its
  per-node cost, tested against autograd). SB3's ``train()`` recomputes the forward pass of the
  rollout's observations; the parameters have not changed since the rollout, so the update uses
  the rollout's activations instead (the same numbers up to the rounding of a one-row against a
  five-row matrix product). The gradient norm is clipped to ``max_grad_norm`` per learner (as
  ``clip_grad_norm_``), then RMSprop (α 0.99, ε ``rms_prop_eps``) as torch's single-tensor
  implementation, element by element. The small per-row parts (the loss's gradient at the
  network's outputs, SB3's shuffle) and the optimizer run as compiled kernels
  (:mod:`conbots_cli.learners.population.kernels`, which says why).

Random streams: learner n draws everything from its own unit seed ``torch_seeds[n]``: the unit's
action noise ``(steps, 2)`` from a ``torch.Generator`` seeded with it, drawn through torch's serial
normal kernel (a strided buffer), which gives the very numbers SB3's per-step ``torch.normal``
draws from the reseeded global generator; the rollout buffer's shuffle from
``numpy.random.RandomState(seed).permutation`` (SB3's ``np.random.permutation`` after
``np.random.seed``). Nothing is drawn from a shared stream, so a learner's numbers do not depend on
the other learners (and CPU ``baddbmm`` computes each learner's matrix product independently of
the batch: tested bitwise, 1 learner vs 5).

Differences from SB3, float-level only: the matrix products go through ``baddbmm`` on fused
weights instead of ``addmm`` (another kernel, which can differ in the last bit), the update reuses
the rollout's activations, the clipping norm is summed in float64 over all of a learner's numbers,
RMSprop's square root is correctly rounded (torch's vectorised one is not always), and sums run
in another order. One update agrees with SB3's ``train()`` to 1e−6 relative; over a unit the
difference stays at float level until the board's 2-decimal rounding lands a position on the
other side of a rounding boundary, after which the two rollouts differ (tested: the first such
step is a 0.01 difference of one coordinate). The tests bound each of these.
"""


from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from numpy.typing import NDArray

from conbots_cli.board import physics
from conbots_cli.errors import ConbotsError
from conbots_cli.learners.a2c import OPTIMIZER_PREFIX, POLICY_PREFIX, A2CConfig
from conbots_cli.learners.population import Board, LogSink, PopulationProgress
from conbots_cli.learners.population.a2c_net import ForwardCache, GradientTerm, StackedActorCritic
from conbots_cli.learners.population.a2c_rollout import Rollout, collect, unit_shuffles
from conbots_cli.learners.population.kernels import a2c_batch, gae
from conbots_cli.learners.protocol import LearnerState
from conbots_cli.learners.seeds import seeded_generators
from conbots_cli.runtime.jsonsafe import json_ready

RMSPROP_ALPHA = 0.99
"""SB3 A2C's RMSprop α (fixed by SB3)."""
LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))
OBSERVATION_SPACE = spaces.Box(0.0, 1.0, shape=(6,), dtype=np.float32)
ACTION_SPACE = spaces.Box(-physics.ACTION_LIMIT, physics.ACTION_LIMIT, shape=(2,), dtype=np.float32)


def initial_policy(params: A2CConfig, seed: int) -> Any:
    """SB3's ``ActorCriticPolicy`` as ``A2C("MlpPolicy", env, **params)`` builds it, its weights
    drawn from ``seed`` (the same draws as :func:`conbots_cli.learners.a2c.build_model`)."""
    from stable_baselines3.common.policies import ActorCriticPolicy

    kwargs: dict[str, Any] = {}
    if params.use_rms_prop:
        kwargs = {"optimizer_class": torch.optim.RMSprop, "optimizer_kwargs": {"alpha": RMSPROP_ALPHA, "eps": params.rms_prop_eps, "weight_decay": 0}}
    with seeded_generators(seed):
        return ActorCriticPolicy(OBSERVATION_SPACE, ACTION_SPACE, lambda _: params.learning_rate, use_sde=False, **kwargs)


def unit_noise(seed: int, steps: int) -> torch.Tensor:
    """The standard-normal action noise ``(steps, 2)`` float32 of one learner's unit: what SB3's
    per-step ``torch.normal`` draws after ``torch.manual_seed(seed)`` (module docstring)."""
    generator = torch.Generator().manual_seed(int(seed))
    strided = torch.empty(steps * 2, 2)[:, 0]  # non-contiguous: torch's serial normal kernel, as for 2 numbers
    strided.normal_(generator=generator)
    return strided.reshape(steps, 2).contiguous()


def returns_and_advantages(
    rewards: NDArray[np.float32], values: NDArray[np.float32], episode_starts: NDArray[np.float32],
    last_values: NDArray[np.float32], dones: NDArray[np.bool_], gamma: float, gae_lambda: float,
) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """SB3's ``RolloutBuffer.compute_returns_and_advantage`` over buffers ``(n_steps, N)`` float32
    (one column per learner, as SB3's one column per environment): ``(returns, advantages)``,
    bit for bit (:func:`~conbots_cli.learners.population.kernels.gae`: SB3's numpy float32
    operations in SB3's order, compiled; tested against SB3's buffer)."""
    advantages = np.empty(rewards.shape, dtype=np.float32)
    returns = np.empty(rewards.shape, dtype=np.float32)
    gae(
        np.ascontiguousarray(rewards, dtype=np.float32), np.ascontiguousarray(values, dtype=np.float32),
        np.ascontiguousarray(episode_starts, dtype=np.float32), np.ascontiguousarray(last_values, dtype=np.float32),
        np.ascontiguousarray(dones, dtype=np.bool_), np.float32(gamma), np.float32(gamma * gae_lambda), advantages, returns,
    )
    return returns, advantages


class BatchedA2C:
    """N SB3-default A2C learners trained together (module docstring): a
    :class:`~conbots_cli.learners.population.PopulationLearners`."""

    def __init__(self, params: A2CConfig, init_seeds: Sequence[int]) -> None:
        if not params.use_rms_prop:
            raise ConbotsError("the batched A2C engine implements RMSprop only (use_rms_prop = true); use --engine sb3")
        if not init_seeds:
            raise ValueError("a population needs at least one learner")
        self.params = params
        policies = [initial_policy(params, seed) for seed in init_seeds]
        self.names = [name for name, _ in policies[0].named_parameters()]
        """SB3's parameter names in its parameter (= optimizer) order."""
        self.param_groups = [json_ready(dict(group)) for group in policies[0].optimizer.state_dict()["param_groups"]]
        self.shapes = {name: tuple(p.shape) for name, p in policies[0].named_parameters()}
        self.net = StackedActorCritic(policies)
        self.square_avg = torch.zeros_like(self.net.flat)
        """RMSprop's running average of squared gradients, laid out as ``net.flat``."""
        self._value_scratch = Rollout.empty(1, len(init_seeds), self.net)
        self.optimizer_steps = np.zeros(len(init_seeds), dtype=np.int64)
        self.steps = np.zeros(len(init_seeds), dtype=np.int64)
        self.updates = np.zeros(len(init_seeds), dtype=np.int64)

    @property
    def count(self) -> int:
        return int(self.steps.shape[0])

    @property
    def weights(self) -> dict[str, torch.Tensor]:
        """The parameters by SB3 name, each a view ``(N, *SB3 shape)`` of ``net.flat`` (no gradients)."""
        return {name: self.net.sb3_view(self.net.flat, name) for name in self.names}

    # -- the reference: SB3's loss on SB3-shaped weights, by autograd ---------------------------

    def _sb3_leaves(self) -> list[torch.Tensor]:
        """Copies of the parameters by SB3 name ``(N, *shape)``, in :attr:`names` order, requiring grad."""
        return [self.net.sb3_view(self.net.flat, name).detach().clone().requires_grad_(True) for name in self.names]

    @staticmethod
    def _reference_mlp(weights: dict[str, torch.Tensor], x: torch.Tensor, part: str) -> torch.Tensor:
        """SB3's policy (``part`` "policy": action means) or value network on ``x`` ``(N, B, 6)``
        with SB3-shaped ``weights`` ``(N, out, in)``: tanh after each hidden layer."""
        prefix = f"mlp_extractor.{part}_net."
        hidden = sorted(int(name[len(prefix):].split(".")[0]) for name in weights if name.startswith(prefix) and name.endswith(".weight"))
        for layer in [f"{prefix}{k}" for k in hidden] + ["action_net" if part == "policy" else "value_net"]:
            x = torch.baddbmm(weights[layer + ".bias"].unsqueeze(1), x, weights[layer + ".weight"].transpose(1, 2))
            if layer.startswith(prefix):
                x = torch.tanh(x)
        return x

    def losses(
        self, observations: torch.Tensor, actions: torch.Tensor, advantages: torch.Tensor, returns: torch.Tensor,
        leaves: Sequence[torch.Tensor] | None = None,
    ) -> dict[str, torch.Tensor]:
        """SB3's ``A2C.train`` losses per learner ``(N,)`` (``loss``, ``policy_loss``,
        ``value_loss``, ``entropy_loss``) on a batch: observations ``(N, B, 6)``, actions
        ``(N, B, 2)``, advantages and returns ``(N, B)``; computed the plain way on SB3-shaped
        weights (``leaves``, default copies of the current ones), with gradients: the reference
        that the fused hand-written gradients are tested against."""
        params = self.params
        weights = dict(zip(self.names, self._sb3_leaves() if leaves is None else leaves))
        mean = self._reference_mlp(weights, observations, "policy")
        values = self._reference_mlp(weights, observations, "value")[..., 0]
        std = torch.ones_like(mean) * weights["log_std"].exp().unsqueeze(1)
        var = std**2
        log_prob = (-((actions - mean) ** 2) / (2 * var) - std.log() - LOG_SQRT_2PI).sum(dim=-1)
        if params.normalize_advantage:
            advantages = (advantages - advantages.mean(dim=1, keepdim=True)) / (advantages.std(dim=1, keepdim=True) + 1e-8)
        policy_loss = -(advantages * log_prob).mean(dim=1)
        value_loss = ((returns - values) ** 2).mean(dim=1)
        entropy = (0.5 + 0.5 * math.log(2 * math.pi) + torch.log(std)).sum(dim=-1)
        entropy_loss = -entropy.mean(dim=1)
        loss = policy_loss + params.vf_coef * value_loss
        if params.ent_coef:
            loss = loss + params.ent_coef * entropy_loss
        return {"loss": loss, "policy_loss": policy_loss, "value_loss": value_loss, "entropy_loss": entropy_loss}

    def autograd_gradients(self, *batch: torch.Tensor) -> list[torch.Tensor]:
        """The unclipped gradients of :meth:`losses` by autograd, in :attr:`names` order, each
        ``(N, *shape)`` (the reference of :meth:`raw_gradients`)."""
        leaves = self._sb3_leaves()
        return list(torch.autograd.grad(self.losses(*batch, leaves=leaves)["loss"].sum(), leaves))

    # -- the fused gradients -------------------------------------------------------------------

    def _sb3_gradients(self) -> list[torch.Tensor]:
        """``net.grad_flat`` by SB3 name, copies ``(N, *shape)`` in :attr:`names` order."""
        return [self.net.sb3_view(self.net.grad_flat, name).clone() for name in self.names]

    def raw_gradients(
        self, observations: torch.Tensor, actions: torch.Tensor, advantages: torch.Tensor, returns: torch.Tensor
    ) -> list[torch.Tensor]:
        """The unclipped gradients of :meth:`losses` written out by hand on the fused network
        (:meth:`StackedActorCritic.backward`; equal to :meth:`autograd_gradients` to float
        rounding, tested), in :attr:`names` order, each ``(N, *shape)``."""
        self.net.write_gradients(self._fill_gradients(observations, actions, advantages, returns, with_stats=False)[0])
        return self._sb3_gradients()

    def gradients(self, batch: Sequence[torch.Tensor]) -> list[torch.Tensor]:
        """The gradients of every learner's loss on ``batch`` (as :meth:`losses`), clipped to
        ``max_grad_norm`` per learner as ``clip_grad_norm_`` clips a policy's; in :attr:`names`
        order, each ``(N, *shape)``."""
        self.net.write_gradients(self._fill_gradients(*batch, with_stats=False)[0])
        self.net.clip_gradients(self.params.max_grad_norm)
        return self._sb3_gradients()

    def _fill_gradients(
        self, observations: torch.Tensor, actions: torch.Tensor, advantages: torch.Tensor, returns: torch.Tensor,
        with_stats: bool,
    ) -> tuple[list[GradientTerm], dict[str, NDArray[Any]]]:
        """The unclipped gradient of :meth:`losses` on a batch (as :meth:`losses`), its forward
        pass computed here, and with ``with_stats`` the logged values (:meth:`_batch_gradients`)."""
        count, rows = advantages.shape
        mean, values, cache = self.net.forward(observations)
        heads = torch.zeros(rows, count, 2, self.net.actions)
        heads[:, :, 0] = mean.transpose(0, 1)
        heads[:, :, 1, 0] = values.transpose(0, 1)
        hidden = torch.stack(cache.hidden).transpose(1, 2).contiguous()  # (L, B, 2N, H)
        in_order = np.tile(np.arange(rows), (count, 1))
        return self._batch_gradients(
            in_order, observations.transpose(0, 1).contiguous().numpy(), actions.transpose(0, 1).contiguous().numpy(),
            heads.view(rows, 2 * count, -1).numpy(), hidden.numpy(), advantages.t().contiguous().numpy(), returns.t().contiguous().numpy(), with_stats,
        )

    def _batch_gradients(
        self, order: NDArray[np.int64], observations: NDArray[np.float32], actions: NDArray[np.float32], heads: NDArray[np.float32],
        hidden: NDArray[np.float32], advantages: NDArray[np.float32], returns: NDArray[np.float32], with_stats: bool,
    ) -> tuple[list[GradientTerm], dict[str, NDArray[Any]]]:
        """The unclipped gradient of :meth:`losses` (as :class:`GradientTerm`'s, nothing written)
        of the rows of a rollout, each learner's in its ``order`` ``(N, B)``: the loss's part by
        :func:`~conbots_cli.learners.population.kernels.a2c_batch` (arrays as it takes them,
        float32), the network's by :meth:`StackedActorCritic.backward`. With ``with_stats``, also
        the logged values per learner ``(N,)``: ``policy_loss``, ``value_loss`` and ``entropy``."""
        params, net = self.params, self.net
        count, rows = order.shape
        if params.normalize_advantage:  # over each learner's rows, as SB3 over its one minibatch
            advantages = (advantages - advantages.mean(axis=0)) / (advantages.std(axis=0, ddof=1) + np.float32(1e-8))
        layers = hidden.shape[0]
        x = torch.empty(count, rows, net.inputs)
        activations = torch.empty(layers, 2 * count, rows, net.width)
        slopes = torch.empty(layers, 2 * count, rows, net.width)
        grad_out = torch.empty(count, 2, rows, net.actions)
        grad_log_std = torch.empty(count, net.actions)
        stats = np.empty((count, 3), dtype=np.float32)
        with torch.no_grad():
            log_std = net.params["log_std"]
            std = log_std.exp()  # torch's exp, as SB3's
        a2c_batch(
            order, observations, actions, heads, np.ascontiguousarray(hidden), np.ascontiguousarray(advantages, dtype=np.float32),
            np.ascontiguousarray(returns, dtype=np.float32), log_std.numpy(), std.numpy(), np.float32(params.vf_coef),
            np.float32(params.ent_coef), x.numpy(), activations.numpy(), slopes.numpy(), grad_out.numpy(), grad_log_std.numpy(), stats,
        )
        terms = net.backward(ForwardCache(x, list(activations), list(slopes)), grad_out, grad_log_std)
        if not with_stats:
            return terms, {}
        return terms, {"policy_loss": stats[:, 0], "value_loss": stats[:, 1], "entropy": stats[:, 2]}

    def update(
        self, observations: NDArray[np.float32], actions: NDArray[np.float32], advantages: NDArray[np.float32],
        returns: NDArray[np.float32], with_stats: bool = True,
    ) -> dict[str, NDArray[Any]]:
        """One A2C update of every learner on its (shuffled) rollout: arrays ``(N, B, …)``, the
        forward pass computed here (:meth:`_step_optimizer` for the rest). Returns per learner
        ``(N,)`` the training-log values of the update (losses, entropy, gradient norm before
        clipping; nothing without ``with_stats``)."""
        batch = [torch.from_numpy(np.ascontiguousarray(a)) for a in (observations, actions, advantages, returns)]
        return self._step_optimizer(*self._fill_gradients(*batch, with_stats=with_stats), with_stats)

    def _step_optimizer(self, terms: Sequence[GradientTerm], stats: dict[str, NDArray[Any]], with_stats: bool) -> dict[str, NDArray[Any]]:
        """Clip each learner's gradient (``terms``) and take RMSprop's step, element by element
        as torch's single-tensor implementation (:meth:`StackedActorCritic.clipped_rmsprop_step`);
        ``stats`` plus the gradient norm before clipping."""
        params = self.params
        total = self.net.clipped_rmsprop_step(terms, self.square_avg, params.max_grad_norm, RMSPROP_ALPHA, float(params.rms_prop_eps), float(params.learning_rate))
        self.optimizer_steps += 1
        self.updates += 1
        if with_stats:
            stats["grad_norm"] = total.numpy()
        return stats

    def _update_from_rollout(self, rollout: Rollout, order: NDArray[np.int64], advantages: NDArray[np.float32], returns: NDArray[np.float32], with_stats: bool) -> dict[str, NDArray[Any]]:
        """:meth:`update` on the rollout just collected, each learner's rows in its ``order``
        ``(N, n_steps)``, without a second forward pass: the parameters have not changed since the
        rollout, so its activations are the ones SB3's ``train()`` recomputes (up to the float
        rounding of a one-row against a five-row matrix product)."""
        terms, stats = self._batch_gradients(
            order, rollout.observations, rollout.actions, rollout.heads.numpy(), rollout.hidden_tensor.numpy(), advantages, returns, with_stats,
        )
        return self._step_optimizer(terms, stats, with_stats)

    def values(self, observations: NDArray[np.float32]) -> torch.Tensor:
        """V of observations ``(N, 6)`` → ``(N,)`` float32 (a view of a scratch buffer, valid
        until the next call), without gradients."""
        scratch = self._value_scratch
        scratch.observations[0] = observations
        self.net.step_forward(scratch.step_inputs[0], scratch.step_hidden[0], scratch.step_heads[0])
        return scratch.heads.view(self.count, 2, self.net.actions)[:, 1, 0]

    # -- one unit ------------------------------------------------------------------------------

    def train_unit(
        self, board: Board, steps: int, torch_seeds: Sequence[int], env_seeds: Sequence[int],
        progress: PopulationProgress | None = None, log: LogSink | None = None,
    ) -> int:
        """One game unit for every learner (:meth:`PopulationLearners.train_unit`): ``ceil(steps /
        n_steps)`` rollouts of ``n_steps`` steps, one update after each. With ``log``,
        ``log(n, row)`` after every update of learner n: its training-log row
        (:data:`conbots_cli.runtime.training_log.LEARNER_COLUMNS`, as the sb3 engine's A2C rows).
        Returns the steps trained."""
        count, n_steps = self.count, self.params.n_steps
        if len(torch_seeds) != count or len(env_seeds) != count:
            raise ValueError(f"{len(torch_seeds)} torch and {len(env_seeds)} env seeds for {count} learners")
        rollouts = -(-int(steps) // n_steps)
        total = rollouts * n_steps
        noise = torch.stack([unit_noise(seed, total) for seed in torch_seeds], dim=1)  # (total, N, 2)
        shuffles = np.stack([unit_shuffles(seed, rollouts, n_steps) for seed in torch_seeds], axis=1)  # (rollouts, N, n_steps)
        observations = board.reset(env_seeds)
        starts = np.ones(count, dtype=bool)
        episode = np.zeros(count)  # running training-episode returns (for the log)
        rollout = Rollout.empty(n_steps, count, self.net)
        done = 0
        for index in range(rollouts):
            observations, starts, dones = collect(
                self.net, board, rollout, observations, starts, noise[done : done + n_steps], self.params.gamma, self.values, done, progress,
            )
            done += n_steps
            last_values = self.values(observations).numpy()
            returns, advantages = returns_and_advantages(
                rollout.rewards, rollout.values, rollout.episode_starts, last_values, dones, self.params.gamma, self.params.gae_lambda,
            )
            stats = self._update_from_rollout(rollout, shuffles[index], advantages, returns, with_stats=log is not None)
            if log is not None:
                self._log_rows(log, rollout, returns, stats, episode, int(done))
        self.steps += total
        return total

    def _log_rows(
        self, log: LogSink, rollout: Rollout, returns: NDArray[np.float32], stats: dict[str, NDArray[Any]],
        episode: NDArray[np.float64], done: int,
    ) -> None:
        """One training-log row per learner for the rollout just used (the sb3 engine's columns):
        ``episode`` ``(N,)`` carries the running episode returns over rollouts (updated in place)."""
        rewards, clipped, ended = rollout.env_rewards.astype(np.float64), rollout.clipped.astype(np.float64), rollout.dones
        values = rollout.values
        var_y = np.var(returns, axis=0)
        explained = np.where(var_y == 0, np.nan, 1 - np.var(returns - values, axis=0) / np.where(var_y == 0, 1, var_y))
        reward_means, action_means = rewards.mean(axis=0), clipped.mean(axis=(0, 2))
        action_stds = clipped.transpose(1, 0, 2).reshape(self.count, -1).std(axis=1)
        finished: list[list[float]] = [[] for _ in range(self.count)]
        for t in range(rewards.shape[0]):  # the few steps of a rollout; episode ends are rare
            episode += rewards[t]
            for n in np.flatnonzero(ended[t]):
                finished[n].append(float(episode[n]))
                episode[n] = 0.0
        columns = {
            "steps": (self.steps + done).tolist(),
            "updates": self.updates.tolist(),
            "reward": reward_means.tolist(),
            "episode_return": [float(np.mean(f)) if f else None for f in finished],
            "action_mean": action_means.tolist(),
            "action_std": action_stds.tolist(),
            "explained_variance": [None if math.isnan(e) else e for e in explained.tolist()],
            **{key: value.astype(np.float64).tolist() for key, value in stats.items()},
        }
        names = list(columns)
        for n, values_ in enumerate(zip(*columns.values())):
            log(n, dict(zip(names, values_)))

    # -- state ---------------------------------------------------------------------------------

    def state(self, index: int) -> LearnerState:
        """Learner ``index``'s state in the SB3 A2C snapshot tensors (:mod:`conbots_cli.learners.a2c`)."""
        net = self.net
        tensors: dict[str, Any] = {POLICY_PREFIX + name: net.sb3_view(net.flat, name)[index].clone().contiguous() for name in self.names}
        steps = int(self.optimizer_steps[index])
        if steps:
            for position, name in enumerate(self.names):
                tensors[f"{OPTIMIZER_PREFIX}{position}.step"] = torch.tensor(float(steps), dtype=torch.float32)
                tensors[f"{OPTIMIZER_PREFIX}{position}.square_avg"] = net.sb3_view(self.square_avg, name)[index].clone().contiguous()
        card = {
            "steps": int(self.steps[index]),
            "updates": int(self.updates[index]),
            "optimizer": {"class": "RMSprop", "param_groups": [dict(group) for group in self.param_groups]},
        }
        return LearnerState(tensors, card)

    def load_state(self, index: int, state: LearnerState, where: str) -> None:
        """Restore learner ``index`` from an A2C snapshot's state (either engine's)."""
        policy = {name[len(POLICY_PREFIX):]: value for name, value in state.tensors.items() if name.startswith(POLICY_PREFIX)}
        if sorted(policy) != sorted(self.names):
            raise ConbotsError(f"{where}: does not fit the run's policy network (tensors {', '.join(sorted(policy)[:3])}…)")
        info = state.card.get("optimizer") or {}
        if info.get("class") != "RMSprop":
            raise ConbotsError(f"{where}: optimizer {info.get('class')!r}, but the run's config builds RMSprop")
        net = self.net
        with torch.no_grad():
            for position, name in enumerate(self.names):
                value = torch.as_tensor(policy[name])
                if tuple(value.shape) != self.shapes[name]:
                    raise ConbotsError(f"{where}: tensor {name} has shape {tuple(value.shape)}, expected {self.shapes[name]}")
                net.sb3_view(net.flat, name)[index] = value
                square = state.tensors.get(f"{OPTIMIZER_PREFIX}{position}.square_avg")
                net.sb3_view(self.square_avg, name)[index] = 0.0 if square is None else torch.as_tensor(square)
        step = state.tensors.get(f"{OPTIMIZER_PREFIX}0.step")
        self.optimizer_steps[index] = 0 if step is None else int(float(step))
        self.steps[index] = int(state.card.get("steps", 0))
        self.updates[index] = int(state.card.get("updates", 0))


__all__ = ["BatchedA2C", "initial_policy", "returns_and_advantages", "unit_noise"]
