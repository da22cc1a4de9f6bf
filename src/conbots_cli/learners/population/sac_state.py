"""Batched SAC's weights in and out: initial weights as SB3 draws them, and one learner's
:class:`~conbots_cli.learners.protocol.LearnerState` in the tensors and card of
:class:`~conbots_cli.learners.off_policy.OffPolicyLearner` (module docstring of
:mod:`conbots_cli.learners.off_policy`).

Stacked layouts (N learners first; weights kept transposed, ``(in, out)``, and turned back into
torch's ``(out, in)`` in states):

* actor, in SB3's ``actor.parameters()`` order: ``latent_pi.<2i>`` (hidden layers),
  ``mu``, ``log_std`` — weight ``(N, in, out)`` then bias ``(N, out)``;
* critic and target critic: per layer ``qf<q>.<2k>`` weight ``(N, 2, in, out)`` and bias
  ``(N, 2, out)`` (q = 0, 1 the twin critics). SB3's ``critic.parameters()`` order is qf0's
  layers then qf1's, so optimizer index i of the critic is ``q · 2L + j`` for stacked tensor j
  (L layers).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from conbots_cli.errors import ConbotsError
from conbots_cli.learners.off_policy import EXTRA_PREFIX, OPTIMIZER_PREFIX, POLICY_PREFIX
from conbots_cli.learners.protocol import LearnerState
from conbots_cli.learners.sac import SACConfig
from conbots_cli.learners.seeds import seeded_generators
from conbots_cli.runtime.jsonsafe import json_ready

if TYPE_CHECKING:
    from conbots_cli.learners.population.sac import BatchedSAC
    from conbots_cli.learners.population.stacked import StackedAdam

SB3_DEFAULT_NET_ARCH = (256, 256)
ADAM_KEYS = ("step", "exp_avg", "exp_avg_sq")


@dataclass(frozen=True)
class SACLayout:
    """Layer names of one SAC learner's networks (module docstring)."""

    net_arch: tuple[int, ...]

    @classmethod
    def of(cls, params: SACConfig) -> SACLayout:
        return cls(tuple(params.net_arch) if params.net_arch else SB3_DEFAULT_NET_ARCH)

    @property
    def actor_layers(self) -> list[str]:
        return [f"latent_pi.{2 * i}" for i in range(len(self.net_arch))] + ["mu", "log_std"]

    @property
    def critic_layers(self) -> list[int]:
        """Sequential indices of a critic's linear layers (0, 2, 4, … for L = len(net_arch) + 1)."""
        return [2 * k for k in range(len(self.net_arch) + 1)]

    def actor_names(self) -> list[str]:
        """``actor.<layer>.<weight|bias>`` in SB3's parameter order."""
        return [f"{layer}.{kind}" for layer in self.actor_layers for kind in ("weight", "bias")]

    def critic_names(self, q: int) -> list[str]:
        """``qf<q>.<index>.<weight|bias>`` of one twin critic, in SB3's parameter order."""
        return [f"qf{q}.{index}.{kind}" for index in self.critic_layers for kind in ("weight", "bias")]


def _sb3_policy(params: SACConfig, seed: int) -> Any:
    """SB3's ``SACPolicy`` exactly as ``SAC(...)`` builds it for ``SACAlgorithm.build(env, params, seed)``."""
    from gymnasium import spaces
    from stable_baselines3.common.utils import FloatSchedule
    from stable_baselines3.sac.policies import SACPolicy

    from conbots_cli.board import physics

    observation_space = spaces.Box(0.0, 1.0, shape=(6,), dtype=np.float32)
    action_space = spaces.Box(-physics.ACTION_LIMIT, physics.ACTION_LIMIT, shape=(2,), dtype=np.float32)
    kwargs: dict[str, Any] = {"use_sde": False}
    if params.net_arch is not None:
        kwargs["net_arch"] = list(params.net_arch)
    with seeded_generators(seed):
        return SACPolicy(observation_space, action_space, FloatSchedule(params.learning_rate), **kwargs)


def initial_weights(params: SACConfig, seeds: Sequence[int]) -> dict[str, Any]:
    """Stacked ``actor``, ``critic``, ``critic_target`` tensors of the learners of ``seeds``, and
    the optimizers' ``param_groups`` (``groups``: part → list, as ``torch`` Adam writes them)."""
    layout = SACLayout.of(params)
    states = []
    groups: dict[str, Any] = {}
    for seed in seeds:
        policy = _sb3_policy(params, seed)
        states.append({k: v.detach().clone() for k, v in policy.state_dict().items()})
        if not groups:
            groups["actor"] = policy.actor.optimizer.state_dict()["param_groups"]
            groups["critic"] = policy.critic.optimizer.state_dict()["param_groups"]
            groups["ent_coef"] = torch.optim.Adam([torch.zeros(1, requires_grad=True)], lr=params.learning_rate).state_dict()["param_groups"]
    actor = [_stacked(torch.stack([s[f"actor.{name}"] for s in states]), name) for name in layout.actor_names()]

    def critic(prefix: str) -> list[Any]:
        return [
            _stacked(torch.stack([torch.stack([s[f"{prefix}.{q_name}"] for q_name in (a, b)]) for s in states]), a)
            for a, b in zip(layout.critic_names(0), layout.critic_names(1))
        ]

    return {"actor": actor, "critic": critic("critic"), "critic_target": critic("critic_target"), "groups": groups}


def _stacked(tensor: Any, name: str) -> Any:
    """A stacked SB3 tensor in the batched layout: weights ``(…, out, in)`` → ``(…, in, out)``."""
    return (tensor.transpose(-1, -2) if name.endswith("weight") else tensor).contiguous()


def _copy(tensor: Any, name: str) -> Any:
    """One learner's tensor back in SB3's layout (weights ``(out, in)``), a contiguous copy."""
    return (tensor.detach().transpose(-1, -2) if name.endswith("weight") else tensor.detach()).clone().contiguous()


def _put(stacked: Any, pick: tuple[int, ...], value: Any, name: str) -> None:
    """Write one learner's SB3-layout tensor into the batched layout."""
    stacked[pick] = value.transpose(-1, -2) if name.endswith("weight") else value


def _sb3_shape(stacked: Any, pick: tuple[int, ...], name: str) -> tuple[int, ...]:
    shape = tuple(stacked[pick].shape)
    return shape[:-2] + (shape[-1], shape[-2]) if name.endswith("weight") else shape


def _adam_tensors(part: str, adam: StackedAdam, index: int, slices: Sequence[Slice]) -> dict[str, Any]:
    """``optimizer.<part>.<i>.<key>`` of learner ``index``: ``slices[i]`` = (stacked tensor, twin
    critic or None, SB3 name) of SB3 parameter i; nothing before the learner's first step (as torch)."""
    steps = int(adam.steps[index])
    if steps == 0:
        return {}
    tensors = {}
    for i, (k, q, name) in enumerate(slices):
        pick = (index,) if q is None else (index, q)
        tensors[f"{OPTIMIZER_PREFIX}{part}.{i}.step"] = torch.tensor(float(steps), dtype=torch.float32)
        tensors[f"{OPTIMIZER_PREFIX}{part}.{i}.exp_avg"] = _copy(adam.exp_avg[k][pick], name)
        tensors[f"{OPTIMIZER_PREFIX}{part}.{i}.exp_avg_sq"] = _copy(adam.exp_avg_sq[k][pick], name)
    return tensors


Slice = tuple[int, "int | None", str]
"""(stacked tensor index, twin critic or None, SB3 parameter name) of one optimizer parameter."""


def _slices(sac: BatchedSAC) -> dict[str, list[Slice]]:
    """SB3 parameter i of each optimizer → its :data:`Slice`."""
    layout = sac.layout
    return {
        "actor": [(k, None, name) for k, name in enumerate(layout.actor_names())],
        "critic": [(k, q, name) for q in (0, 1) for k, name in enumerate(layout.critic_names(q))],
        "ent_coef": [(0, None, "log_ent_coef")],
    }


def _adams(sac: BatchedSAC) -> dict[str, StackedAdam]:
    adams = {"actor": sac.actor_adam, "critic": sac.critic_adam}
    if sac.ent_adam is not None:
        adams["ent_coef"] = sac.ent_adam
    return adams


def _policy_entries(sac: BatchedSAC) -> list[tuple[str, list[Any], int, int | None]]:
    """(policy tensor name, stacked list, tensor index, twin critic or None) of every network tensor."""
    layout = sac.layout
    entries: list[tuple[str, list[Any], int, int | None]] = [
        (f"actor.{name}", sac.actor, k, None) for k, name in enumerate(layout.actor_names())
    ]
    for prefix, stacked in (("critic", sac.critic), ("critic_target", sac.critic_target)):
        for q in (0, 1):
            entries += [(f"{prefix}.{name}", stacked, k, q) for k, name in enumerate(layout.critic_names(q))]
    return entries


def learner_state(sac: BatchedSAC, index: int) -> LearnerState:
    """Learner ``index``'s state in :class:`~conbots_cli.learners.off_policy.OffPolicyLearner`'s layout."""
    tensors: dict[str, Any] = {}
    for name, stacked, k, q in _policy_entries(sac):
        tensors[POLICY_PREFIX + name] = _copy(stacked[k][index] if q is None else stacked[k][index, q], name)
    slices = _slices(sac)
    optimizer_card = {}
    for part, adam in _adams(sac).items():
        tensors.update(_adam_tensors(part, adam, index, slices[part]))
        optimizer_card[part] = {"class": "Adam", "param_groups": [json_ready(dict(g)) for g in sac.groups[part]]}
    if sac.ent_adam is not None:
        tensors[EXTRA_PREFIX + "log_ent_coef"] = _copy(sac.log_ent_coef[index], "log_ent_coef")
    replay_tensors, replay_card = sac.replay.state(index)
    tensors.update(replay_tensors)
    card = {
        "steps": int(sac.num_timesteps[index]),
        "updates": int(sac.updates[index]),
        "episodes": int(sac.episodes[index]),
        "optimizers": optimizer_card,
        "replay": replay_card,
    }
    return LearnerState(tensors, card)


def _tensor(state: LearnerState, name: str, shape: tuple[int, ...], where: str) -> Any:
    value = state.tensors.get(name)
    if value is None:
        raise ConbotsError(f"{where}: tensor {name} is missing")
    tensor = value if isinstance(value, torch.Tensor) else torch.as_tensor(np.asarray(value))
    if tuple(tensor.shape) != tuple(shape):
        raise ConbotsError(f"{where}: tensor {name} has shape {tuple(tensor.shape)}, the run's networks need {tuple(shape)}")
    return tensor


def _load_adam(part: str, adam: StackedAdam, index: int, slices: Sequence[Slice], state: LearnerState, where: str) -> None:
    prefix = f"{OPTIMIZER_PREFIX}{part}."
    present = [name for name in state.tensors if name.startswith(prefix)]
    with torch.no_grad():
        for k in range(len(adam.exp_avg)):
            adam.exp_avg[k][index] = 0
            adam.exp_avg_sq[k][index] = 0
        adam.steps[index] = 0
        if not present:
            return
        for i, (k, q, name) in enumerate(slices):
            pick = (index,) if q is None else (index, q)
            shape = _sb3_shape(adam.exp_avg[k], pick, name)
            step = _tensor(state, f"{prefix}{i}.step", (), where)
            _put(adam.exp_avg[k], pick, _tensor(state, f"{prefix}{i}.exp_avg", shape, where), name)
            _put(adam.exp_avg_sq[k], pick, _tensor(state, f"{prefix}{i}.exp_avg_sq", shape, where), name)
            adam.steps[index] = int(step.item())
    expected = {f"{prefix}{i}.{key}" for i in range(len(slices)) for key in ADAM_KEYS}
    if set(present) != expected:
        raise ConbotsError(f"{where}: {part} optimizer state does not fit the run's network ({len(present)} tensors, expected {len(expected)})")


def load_learner_state(sac: BatchedSAC, index: int, state: LearnerState, where: str) -> None:
    """Restore learner ``index`` from ``state`` (module docstring); :class:`ConbotsError` on a misfit."""
    entries = _policy_entries(sac)
    names = {POLICY_PREFIX + name for name, *_ in entries}
    given = {name for name in state.tensors if name.startswith(POLICY_PREFIX)}
    if given != names:
        extra = sorted(given - names)[:2] or sorted(names - given)[:2]
        raise ConbotsError(f"{where}: does not fit the run's networks (tensor {', '.join(extra)})")
    with torch.no_grad():
        for name, stacked, k, q in entries:
            pick = (index,) if q is None else (index, q)
            _put(stacked[k], pick, _tensor(state, POLICY_PREFIX + name, _sb3_shape(stacked[k], pick, name), where), name)
    adams = _adams(sac)
    info = state.card.get("optimizers") or {}
    if sorted(info) != sorted(adams):
        raise ConbotsError(f"{where}: optimizers {sorted(info)}, but the run's config builds {sorted(adams)}")
    slices = _slices(sac)
    for part, adam in adams.items():
        if info[part].get("class") != "Adam":
            raise ConbotsError(f"{where}: {part} optimizer {info[part].get('class')!r}, the run's is Adam")
        _load_adam(part, adam, index, slices[part], state, where)
    if sac.ent_adam is not None:
        with torch.no_grad():
            sac.log_ent_coef[index] = _tensor(state, EXTRA_PREFIX + "log_ent_coef", (1,), where)
    sac.replay.load(index, state.tensors, state.card.get("replay") or {}, where)
    sac.num_timesteps[index] = int(state.card.get("steps", 0))
    sac.updates[index] = int(state.card.get("updates", 0))
    sac.episodes[index] = int(state.card.get("episodes", 0))


__all__ = ["SACLayout", "initial_weights", "learner_state", "load_learner_state"]
