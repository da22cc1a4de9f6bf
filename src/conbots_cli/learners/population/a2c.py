"""Batched SB3-default A2C: N learners with stacked weights, one ``torch.baddbmm`` per layer.

The math is stable-baselines3's ``A2C("MlpPolicy", env)`` (:mod:`conbots_cli.learners.a2c`) with
n_envs = 1 per learner, written over a leading learner axis:

* **Networks.** Per learner, separate 6 → 64 → 64 tanh MLPs for the policy and the value
  (``mlp_extractor.policy_net`` / ``value_net``), heads ``action_net`` (64 → 2) and ``value_net``
  (64 → 1), a state-independent ``log_std`` (2,). Parameter ``name`` of SB3's policy is the
  stacked tensor ``(N, *shape)``; a layer is ``baddbmm(b (N, 1, out), x (N, B, in), Wᵀ (N, in, out))``.
* **Initial weights.** Built by SB3 itself: an ``ActorCriticPolicy`` constructed exactly as
  ``A2C`` constructs it, under the learner's ``init`` seed (orthogonal init, gains √2 / 0.01 / 1),
  then stacked. Unit 0 is byte-identical to the SB3 engine's (tested).
* **Rollouts.** ``n_steps`` steps; actions ``noise · std + mean`` (SB3's ``torch.normal``), clipped
  to [−2, 2] for the board, stored unclipped; at a truncation the reward gets
  ``γ · V(final observation)`` (SB3's timeout bootstrap); returns and advantages by SB3's
  ``compute_returns_and_advantage`` in numpy float32 (γ 0.99, λ 1).
* **Update** (one per rollout): SB3's ``A2C.train`` loss per learner, ``policy_loss + ent_coef ·
  entropy_loss + vf_coef · value_loss`` (:meth:`BatchedA2C.losses`), its gradients written out by
  hand (:meth:`BatchedA2C.raw_gradients`: autograd's math without its per-node cost, tested
  against autograd), the gradient norm clipped to ``max_grad_norm`` per learner (the norm of that
  learner's per-parameter norms, as ``clip_grad_norm_``), RMSprop (α 0.99, ε ``rms_prop_eps``) as
  torch's single-tensor implementation, element by element (``_foreach`` ops).

Random streams: learner n draws everything from its own unit seed ``torch_seeds[n]``: the unit's
action noise ``(steps, 2)`` from a ``torch.Generator`` seeded with it, drawn through torch's serial
normal kernel (a strided buffer), which gives the very numbers SB3's per-step ``torch.normal``
draws from the reseeded global generator; the rollout buffer's shuffle from
``numpy.random.RandomState(seed).permutation`` (SB3's ``np.random.permutation`` after
``np.random.seed``). Nothing is drawn from a shared stream, so a learner's numbers do not depend on
the other learners (and CPU ``baddbmm`` computes each learner's matrix product independently of
the batch: tested bitwise, 1 learner vs 5).

Differences from SB3, float-level only: the matrix products go through ``baddbmm`` instead of
``addmm`` (torch picks another kernel for tiny products, which can differ in the last bit), the
value loss and the norms reduce over a learner's row, and the gradients are summed in another
order. One update agrees with SB3's ``train()`` to 1e−6 relative; over a unit the difference stays
at float level until the board's 2-decimal rounding lands a position on the other side of a
rounding boundary, after which the two rollouts differ (tested: the first such step is a 0.01
difference of one coordinate). The tests bound each of these.
"""

from __future__ import annotations

import math
import re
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
from conbots_cli.learners.protocol import LearnerState
from conbots_cli.learners.seeds import seeded_generators
from conbots_cli.runtime.jsonsafe import json_ready

RMSPROP_ALPHA = 0.99
"""SB3 A2C's RMSprop α (fixed by SB3)."""
LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))
_HIDDEN = {
    "policy": re.compile(r"^mlp_extractor\.policy_net\.(\d+)\.weight$"),
    "value": re.compile(r"^mlp_extractor\.value_net\.(\d+)\.weight$"),
}
OBSERVATION_SPACE = spaces.Box(0.0, 1.0, shape=(6,), dtype=np.float32)
ACTION_LIMIT = np.float32(physics.ACTION_LIMIT)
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
    (one column per learner, as SB3's one column per environment): ``(returns, advantages)``."""
    steps = rewards.shape[0]
    advantages = np.zeros_like(rewards)
    last_gae_lam = 0
    for step in reversed(range(steps)):
        if step == steps - 1:
            next_non_terminal = 1.0 - dones.astype(np.float32)
            next_values = last_values
        else:
            next_non_terminal = 1.0 - episode_starts[step + 1]
            next_values = values[step + 1]
        delta = rewards[step] + gamma * next_values * next_non_terminal - values[step]
        last_gae_lam = delta + gamma * gae_lambda * next_non_terminal * last_gae_lam
        advantages[step] = last_gae_lam
    return advantages + values, advantages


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
        self.param_groups = [json_ready(dict(group)) for group in policies[0].optimizer.state_dict()["param_groups"]]
        self.shapes = {name: tuple(p.shape) for name, p in policies[0].named_parameters()}
        # one leaf tensor (N, *shape) per SB3 parameter, in SB3's parameter (= optimizer) order
        self.leaves = [
            torch.stack([p.detach() for p in params_of]).clone().requires_grad_(True)
            for params_of in zip(*(policy.parameters() for policy in policies))
        ]
        self.square_avg = [torch.zeros_like(leaf) for leaf in self.leaves]
        self.optimizer_steps = np.zeros(len(init_seeds), dtype=np.int64)
        self.steps = np.zeros(len(init_seeds), dtype=np.int64)
        self.updates = np.zeros(len(init_seeds), dtype=np.int64)
        self.layers = {part: self._layer_names(part) for part in ("policy", "value")}
        self._frozen = {name: leaf.detach() for name, leaf in zip(self.names, self.leaves)}  # share the storage
        # rollout layers (bias (N, 1, out), weightᵀ (N, in, out)): views, so they follow the updates
        self._rollout_layers = {
            part: [(self._frozen[f"{name}.bias"].unsqueeze(1), self._frozen[f"{name}.weight"].transpose(1, 2)) for name in names]
            for part, names in self.layers.items()
        }

    def _layer_names(self, part: str) -> list[str]:
        hidden = sorted((int(m.group(1)), name[: -len(".weight")]) for name in self.names if (m := _HIDDEN[part].match(name)))
        return [name for _, name in hidden] + ["action_net" if part == "policy" else "value_net"]

    @property
    def count(self) -> int:
        return int(self.steps.shape[0])

    # -- forward passes ------------------------------------------------------------------------

    def _mlp(self, weights: dict[str, torch.Tensor], x: torch.Tensor, part: str) -> torch.Tensor:
        """The policy's (``part`` "policy": action means) or value's network with ``weights``
        (:meth:`_views`) on ``x`` ``(N, B, 6)`` → ``(N, B, out)``: tanh after every layer but the last."""
        layers = self.layers[part]
        for index, name in enumerate(layers):
            w, b = weights[name + ".weight"], weights[name + ".bias"]
            x = torch.baddbmm(b.unsqueeze(1), x, w.transpose(1, 2))
            if index < len(layers) - 1:
                x = torch.tanh(x)
        return x

    @staticmethod
    def _std(weights: dict[str, torch.Tensor], mean: torch.Tensor) -> torch.Tensor:
        """SB3's ``ones_like(mean) · exp(log_std)`` ``(N, B, 2)``."""
        return torch.ones_like(mean) * weights["log_std"].exp().unsqueeze(1)

    @property
    def weights(self) -> dict[str, torch.Tensor]:
        """The parameters by SB3 name, each ``(N, *shape)`` (sharing the leaves' storage, no gradients)."""
        return self._frozen

    def _rollout_mlp(self, x: torch.Tensor, part: str) -> torch.Tensor:
        """:meth:`_mlp` without gradients on the cached rollout layers (the same operations)."""
        layers = self._rollout_layers[part]
        last = len(layers) - 1
        for index, (bias, weight_t) in enumerate(layers):
            x = torch.baddbmm(bias, x, weight_t)
            if index < last:
                x = torch.tanh(x)
        return x

    def values(self, observations: NDArray[np.float32]) -> torch.Tensor:
        """V of observations ``(N, 6)`` → ``(N,)`` float32, without gradients."""
        with torch.no_grad():
            return self._rollout_mlp(torch.from_numpy(np.ascontiguousarray(observations)).unsqueeze(1), "value")[:, 0, 0]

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
        shufflers = [np.random.RandomState(int(seed)) for seed in torch_seeds]
        observations = board.reset(env_seeds)
        starts = np.ones(count, dtype=bool)
        episode = np.zeros(count)  # running training-episode returns (for the log)
        done = 0
        for _ in range(rollouts):
            buffer, observations, starts, dones = self._collect(board, observations, starts, noise[done : done + n_steps], done, progress)
            done += n_steps
            last_values = self.values(observations).numpy()
            returns, advantages = returns_and_advantages(
                buffer["rewards"], buffer["values"], buffer["episode_starts"], last_values, dones,
                self.params.gamma, self.params.gae_lambda,
            )
            order = np.stack([shuffler.permutation(n_steps) for shuffler in shufflers])  # (N, n_steps)
            stats = self.update(
                _take(buffer["observations"], order), _take(buffer["actions"], order),
                _take(advantages, order), _take(returns, order),
            )
            if log is not None:
                self._log_rows(log, buffer, returns, stats, episode, int(done))
        self.steps += total
        return total

    def _log_rows(
        self, log: LogSink, buffer: dict[str, NDArray[Any]], returns: NDArray[np.float32], stats: dict[str, NDArray[Any]],
        episode: NDArray[np.float64], done: int,
    ) -> None:
        """One training-log row per learner for the rollout just used (the sb3 engine's columns):
        ``episode`` ``(N,)`` carries the running episode returns over rollouts (updated in place)."""
        rewards, clipped, ended = buffer["env_rewards"].astype(np.float64), buffer["clipped"].astype(np.float64), buffer["dones"]
        values = buffer["values"]
        var_y = np.var(returns, axis=0)
        explained = np.where(var_y == 0, np.nan, 1 - np.var(returns - values, axis=0) / np.where(var_y == 0, 1, var_y))
        for n in range(self.count):
            finished = []
            for t in range(rewards.shape[0]):
                episode[n] += rewards[t, n]
                if ended[t, n]:
                    finished.append(float(episode[n]))
                    episode[n] = 0.0
            row: dict[str, Any] = {
                "steps": int(self.steps[n]) + done,
                "updates": int(self.updates[n]),
                "reward": float(rewards[:, n].mean()),
                "episode_return": float(np.mean(finished)) if finished else None,
                "action_mean": float(clipped[:, n].mean()),
                "action_std": float(clipped[:, n].std()),
                "explained_variance": None if np.isnan(explained[n]) else float(explained[n]),
            }
            row.update({key: float(value[n]) for key, value in stats.items()})
            log(n, row)

    def _collect(
        self, board: Board, observations: NDArray[np.float32], starts: NDArray[np.bool_], noise: torch.Tensor,
        done: int, progress: PopulationProgress | None,
    ) -> tuple[dict[str, NDArray[Any]], NDArray[np.float32], NDArray[np.bool_], NDArray[np.bool_]]:
        """One rollout of ``len(noise)`` steps (SB3's ``collect_rollouts``): the buffers
        ``(n_steps, N, …)`` float32, the next observations, episode starts and last dones."""
        n_steps, count = noise.shape[0], self.count
        buffer = {
            "observations": np.zeros((n_steps, count, 6), dtype=np.float32),
            "actions": np.zeros((n_steps, count, 2), dtype=np.float32),
            "rewards": np.zeros((n_steps, count), dtype=np.float32),
            "episode_starts": np.zeros((n_steps, count), dtype=np.float32),
            "values": np.zeros((n_steps, count), dtype=np.float32),
            "env_rewards": np.zeros((n_steps, count), dtype=np.float32),
            "clipped": np.zeros((n_steps, count, 2), dtype=np.float32),
            "dones": np.zeros((n_steps, count), dtype=bool),
        }
        dones = np.zeros(count, dtype=bool)
        weights = self._frozen
        with torch.no_grad():
            std = weights["log_std"].exp()  # (N, 2); SB3's ones_like(mean) * exp(log_std) has these values
        for t in range(n_steps):
            with torch.no_grad():
                x = torch.from_numpy(observations).unsqueeze(1)
                mean = self._rollout_mlp(x, "policy")[:, 0, :]
                values = self._rollout_mlp(x, "value")[:, 0, 0]
                actions = (noise[t] * std + mean).numpy()
            clipped = np.minimum(np.maximum(actions, -ACTION_LIMIT), ACTION_LIMIT)
            new_observations, reward, terminated, truncated, final = board.step(clipped)
            rewards = reward.astype(np.float32)
            buffer["env_rewards"][t] = rewards
            buffer["clipped"][t] = clipped
            bootstrap = truncated & ~terminated
            if bootstrap.any():  # SB3's timeout bootstrap: reward += gamma * V(terminal observation)
                with torch.no_grad():
                    boosted = torch.from_numpy(rewards) + self.params.gamma * self.values(final)
                rewards = np.where(bootstrap, boosted.numpy(), rewards)
            buffer["observations"][t] = observations
            buffer["actions"][t] = actions
            buffer["rewards"][t] = rewards
            buffer["episode_starts"][t] = starts
            buffer["values"][t] = values.numpy()
            observations = np.asarray(new_observations, dtype=np.float32)
            dones = np.asarray(terminated, dtype=bool) | np.asarray(truncated, dtype=bool)
            buffer["dones"][t] = dones
            starts = dones
            if progress is not None:
                progress(done + t + 1)
        return buffer, observations, starts, dones

    # -- the update ----------------------------------------------------------------------------

    def losses(
        self, observations: torch.Tensor, actions: torch.Tensor, advantages: torch.Tensor, returns: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """SB3's ``A2C.train`` losses per learner ``(N,)`` (``loss``, ``policy_loss``,
        ``value_loss``, ``entropy_loss``) on a batch: observations ``(N, B, 6)``, actions
        ``(N, B, 2)``, advantages and returns ``(N, B)``; with gradients."""
        params = self.params
        weights = dict(zip(self.names, self.leaves))
        mean = self._mlp(weights, observations, "policy")
        values = self._mlp(weights, observations, "value")[..., 0]
        std = self._std(weights, mean)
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

    def gradients(self, batch: Sequence[torch.Tensor]) -> list[torch.Tensor]:
        """The gradients of every learner's loss on ``batch`` (as :meth:`losses`), clipped to
        ``max_grad_norm`` per learner as ``clip_grad_norm_`` clips a policy's (the norm of the
        parameters' norms); in :attr:`names` order, each ``(N, *shape)``."""
        return self._clipped_gradients(batch)[0]

    def _clipped_gradients(self, batch: Sequence[torch.Tensor]) -> tuple[list[torch.Tensor], dict[str, NDArray[Any]]]:
        """:meth:`gradients` and the update's log values per learner (SB3's logged losses, the
        entropy, the gradient norm before clipping)."""
        grads, losses = self._gradients_and_losses(*batch)
        coef, total = self._clip_coefficients(grads, with_norm=True)
        stats = {key: value.numpy() for key, value in losses.items()}
        stats["grad_norm"] = total.numpy()
        return [g.mul_(coef.view(self.count, *([1] * (g.dim() - 1)))) for g in grads], stats

    def autograd_gradients(self, *batch: torch.Tensor) -> list[torch.Tensor]:
        """The unclipped gradients of :meth:`losses` by autograd (the reference of :meth:`raw_gradients`)."""
        return list(torch.autograd.grad(self.losses(*batch)["loss"].sum(), self.leaves))

    def raw_gradients(
        self, observations: torch.Tensor, actions: torch.Tensor, advantages: torch.Tensor, returns: torch.Tensor
    ) -> list[torch.Tensor]:
        """The unclipped gradients of :meth:`losses` written out by hand (what autograd computes,
        without its per-node overhead; equal to :meth:`autograd_gradients` to float rounding,
        tested), in :attr:`names` order, each ``(N, *shape)``. Shapes: B rollout rows, σ ``(N, 2)``.

        With δ = a − μ: ∂L/∂μ = −(adv / B) · δ / σ², ∂L/∂log σ = −(1/B) Σ_b adv · (δ²/σ² − 1)
        (− ent_coef with the entropy bonus), ∂L/∂v = −2 · vf_coef · (ret − v) / B, then back through
        each tanh MLP (∂tanh = 1 − h²)."""
        return self._gradients_and_losses(observations, actions, advantages, returns)[0]

    def _gradients_and_losses(
        self, observations: torch.Tensor, actions: torch.Tensor, advantages: torch.Tensor, returns: torch.Tensor
    ) -> tuple[list[torch.Tensor], dict[str, torch.Tensor]]:
        """:meth:`raw_gradients` and, from the same forward pass, the logged values per learner
        ``(N,)``: ``policy_loss``, ``value_loss`` and ``entropy`` (as :meth:`losses`)."""
        params, rows = self.params, observations.shape[1]
        if params.normalize_advantage:
            advantages = (advantages - advantages.mean(dim=1, keepdim=True)) / (advantages.std(dim=1, keepdim=True) + 1e-8)
        with torch.no_grad():
            mean, policy_cache = self._forward_cached(observations, "policy")
            values, value_cache = self._forward_cached(observations, "value")
            std = self._frozen["log_std"].exp().unsqueeze(1)  # (N, 1, 2)
            delta = actions - mean
            var = std * std
            weight = advantages.unsqueeze(-1) / rows  # (N, B, 1)
            grads = {"log_std": -(weight * (delta * delta / var - 1.0)).sum(dim=1)}
            if params.ent_coef:
                grads["log_std"] = grads["log_std"] - params.ent_coef
            grads.update(self._backward("policy", policy_cache, -weight * delta / var))
            error = returns - values[..., 0]
            grads.update(self._backward("value", value_cache, (-2.0 * params.vf_coef / rows) * error.unsqueeze(-1)))
            log_std = std.log()
            log_prob = (-(delta * delta) / (2 * var) - log_std - LOG_SQRT_2PI).sum(dim=-1)
            logged = {
                "policy_loss": -(advantages * log_prob).mean(dim=1),
                "value_loss": (error * error).mean(dim=1),
                "entropy": (0.5 + 0.5 * math.log(2 * math.pi) + log_std).sum(dim=-1)[:, 0],
            }
        return [grads[name] for name in self.names], logged

    def _forward_cached(self, x: torch.Tensor, part: str) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """:meth:`_rollout_mlp` keeping every layer's input (for :meth:`_backward`)."""
        inputs = []
        layers = self._rollout_layers[part]
        for index, (bias, weight_t) in enumerate(layers):
            inputs.append(x)
            x = torch.baddbmm(bias, x, weight_t)
            if index < len(layers) - 1:
                x = torch.tanh(x)
        return x, inputs

    def _backward(self, part: str, inputs: list[torch.Tensor], grad: torch.Tensor) -> dict[str, torch.Tensor]:
        """Weight and bias gradients of ``part``'s layers from ∂L/∂output ``grad`` ``(N, B, out)``."""
        found: dict[str, torch.Tensor] = {}
        names = self.layers[part]
        for index in range(len(names) - 1, -1, -1):
            x = inputs[index]
            found[f"{names[index]}.weight"] = torch.bmm(grad.transpose(1, 2), x)
            found[f"{names[index]}.bias"] = grad.sum(dim=1)
            if index:
                grad = torch.bmm(grad, self._frozen[f"{names[index]}.weight"]) * (1.0 - x * x)  # x = tanh(previous)
        return found

    def _clip_coefficients(self, grads: Sequence[torch.Tensor], with_norm: bool = False) -> Any:
        """``clip_grad_norm_``'s factor per learner ``(N,)``: max_norm / (‖(‖g_i‖)_i‖ + 1e−6), at
        most 1 (with ``with_norm``: and the norm itself)."""
        norms = torch.stack([torch.linalg.vector_norm(g.reshape(self.count, -1), 2, dim=1) for g in grads], dim=1)
        total = torch.linalg.vector_norm(norms, 2, dim=1)
        coef = torch.clamp(self.params.max_grad_norm / (total + 1e-6), max=1.0)
        return (coef, total) if with_norm else coef

    def update(
        self, observations: NDArray[np.float32], actions: NDArray[np.float32], advantages: NDArray[np.float32], returns: NDArray[np.float32]
    ) -> dict[str, NDArray[Any]]:
        """One A2C update of every learner on its (shuffled) rollout: arrays ``(N, B, …)``;
        RMSprop element by element as torch's single-tensor implementation (``_foreach`` ops: on
        the CPU a loop over the same per-tensor kernels). Returns per learner ``(N,)`` the
        training-log values of the update (losses, entropy, gradient norm before clipping)."""
        batch = [torch.from_numpy(np.ascontiguousarray(a)) for a in (observations, actions, advantages, returns)]
        grads, stats = self._clipped_gradients(batch)
        with torch.no_grad():
            torch._foreach_mul_(self.square_avg, RMSPROP_ALPHA)
            torch._foreach_addcmul_(self.square_avg, grads, grads, value=1 - RMSPROP_ALPHA)
            average = torch._foreach_sqrt(self.square_avg)
            torch._foreach_add_(average, float(self.params.rms_prop_eps))
            torch._foreach_addcdiv_(self.leaves, grads, average, value=-float(self.params.learning_rate))
        self.optimizer_steps += 1
        self.updates += 1
        return stats

    # -- state ---------------------------------------------------------------------------------

    def state(self, index: int) -> LearnerState:
        """Learner ``index``'s state in the SB3 A2C snapshot tensors (:mod:`conbots_cli.learners.a2c`)."""
        tensors: dict[str, Any] = {POLICY_PREFIX + name: self.weights[name][index].detach().clone().contiguous() for name in self.names}
        steps = int(self.optimizer_steps[index])
        if steps:
            for position, name in enumerate(self.names):
                tensors[f"{OPTIMIZER_PREFIX}{position}.step"] = torch.tensor(float(steps), dtype=torch.float32)
                tensors[f"{OPTIMIZER_PREFIX}{position}.square_avg"] = self.square_avg[position][index].clone().contiguous()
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
        with torch.no_grad():
            for position, name in enumerate(self.names):
                value = torch.as_tensor(policy[name])
                if tuple(value.shape) != self.shapes[name]:
                    raise ConbotsError(f"{where}: tensor {name} has shape {tuple(value.shape)}, expected {self.shapes[name]}")
                self.leaves[position][index] = value
                square = state.tensors.get(f"{OPTIMIZER_PREFIX}{position}.square_avg")
                self.square_avg[position][index] = 0.0 if square is None else torch.as_tensor(square)
        step = state.tensors.get(f"{OPTIMIZER_PREFIX}0.step")
        self.optimizer_steps[index] = 0 if step is None else int(float(step))
        self.steps[index] = int(state.card.get("steps", 0))
        self.updates[index] = int(state.card.get("updates", 0))


def _take(array: NDArray[Any], order: NDArray[np.int64]) -> NDArray[Any]:
    """Rows of a buffer ``(n_steps, N, …)`` in each learner's order ``(N, n_steps)`` → ``(N, n_steps, …)``."""
    swapped = np.swapaxes(array, 0, 1)
    index = order.reshape(order.shape + (1,) * (swapped.ndim - 2))
    return np.take_along_axis(swapped, index, axis=1)


__all__ = ["BatchedA2C", "initial_policy", "returns_and_advantages", "unit_noise"]
