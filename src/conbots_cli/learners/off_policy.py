"""The resumable state and the training unit shared by SB3's off-policy learners (SAC, TD3).

An off-policy learner carries more than its networks from one game unit to the next: its replay
buffer, several optimizers, target networks and counters. :class:`OffPolicyLearner` keeps all of it
in a :class:`~conbots_cli.learners.protocol.LearnerState` (tensors + card fields), no pickle:

* ``policy.<name>`` — every entry of the SB3 policy's ``state_dict()``: the actor, the critic and
  the target networks (SAC: ``actor.*``, ``critic.*``, ``critic_target.*``; TD3 adds
  ``actor_target.*``), float32;
* ``optimizer.<part>.<i>.<key>`` — each optimizer's per-parameter state (Adam: ``step`` (0-d),
  ``exp_avg``, ``exp_avg_sq`` shaped like parameter ``i``; empty before the first gradient step),
  ``part`` is ``actor``, ``critic`` and, for SAC with a learned entropy coefficient, ``ent_coef``;
  the card's ``optimizers`` holds each one's class and ``param_groups``;
* ``extra.<name>`` — the algorithm's own tensors (SAC: ``extra.log_ent_coef`` ``(1,)``);
* ``replay.<field>`` — the *filled* part of the replay buffer only, N = min(steps, buffer_size)
  rows: ``observations`` and ``next_observations`` ``(N, 6)``, ``actions`` ``(N, 2)`` (scaled to
  [−1, 1], SB3's storage), ``rewards``, ``dones`` and ``timeouts`` ``(N,)``, float32; the card's
  ``replay`` holds ``pos``, ``full`` and ``buffer_size``;
* card fields ``steps`` (``num_timesteps``), ``updates`` (``_n_updates``: TD3's delayed policy
  update counts on it) and ``episodes`` (``_episode_num``).

Every generator is reseeded at the start of each unit (:func:`train_offpolicy_unit`), including
the action space's own generator, which SB3 draws the random warm-up actions from (the first
``learning_starts`` steps), so the state needs no generator state. SB3 private attributes used
(no public way exists to do this while keeping the counters): ``_last_obs`` (reset the env at the
unit's start), ``_n_updates`` and ``_episode_num`` (restored on resume).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from conbots_cli.errors import ConbotsError
from conbots_cli.learners.protocol import LearnerState, Progress
from conbots_cli.learners.sb3_common import RowSink, training_callback
from conbots_cli.learners.seeds import seeded_generators
from conbots_cli.runtime.jsonsafe import json_ready

POLICY_PREFIX = "policy."
OPTIMIZER_PREFIX = "optimizer."
EXTRA_PREFIX = "extra."
REPLAY_PREFIX = "replay."
REPLAY_FIELDS: tuple[str, ...] = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
"""The replay buffer's arrays kept in the state (SB3 ``ReplayBuffer`` with ``optimize_memory_usage=False``)."""

Optimizers = Callable[[Any], dict[str, Any]]
"""Maps an SB3 model to its optimizers by part name (``{"actor": …, "critic": …}``)."""


def train_offpolicy_unit(
    model: Any, steps: int, torch_seed: int, env_seed: int, progress: Progress | None = None, log: RowSink | None = None
) -> int:
    """Train the off-policy SB3 ``model`` for ``steps`` environment steps (one game unit).

    Seeds python, numpy and torch with ``torch_seed`` for the unit (restored afterwards), the action
    space's generator with it too (the warm-up actions), and resets the environment with
    ``env_seed``. ``log`` receives one training-log row per 5 steps
    (:func:`~conbots_cli.learners.sb3_common.training_callback`). Returns the steps trained
    (``train_freq`` 1 step: exactly ``steps``).
    """
    before = model.num_timesteps
    callback = training_callback(progress, log) if progress is not None or log is not None else None
    with seeded_generators(torch_seed):
        model.action_space.seed(int(torch_seed))
        model.env.seed(int(env_seed))
        model._last_obs = None  # makes learn() reset the environment (with the seed above)
        model.learn(total_timesteps=steps, reset_num_timesteps=False, callback=callback, log_interval=None, progress_bar=False)
    return int(model.num_timesteps - before)


def _copy(tensor: Any) -> Any:
    return tensor.detach().cpu().clone().contiguous()


def optimizer_state(optimizers: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """Tensors ``optimizer.<part>.<i>.<key>`` and card data ``{part: {class, param_groups}}``."""
    tensors: dict[str, Any] = {}
    card: dict[str, Any] = {}
    for part, optimizer in optimizers.items():
        state = optimizer.state_dict()
        for index, entries in state["state"].items():
            for key, value in entries.items():
                if not hasattr(value, "dim"):
                    raise ValueError(f"optimizer {part} state {index}.{key} is not a tensor ({type(value).__name__})")
                tensors[f"{OPTIMIZER_PREFIX}{part}.{int(index)}.{key}"] = _copy(value)
        card[part] = {"class": type(optimizer).__name__, "param_groups": [json_ready(dict(g)) for g in state["param_groups"]]}
    return tensors, card


def load_optimizers(optimizers: Mapping[str, Any], state: LearnerState, where: str) -> None:
    """Restore :func:`optimizer_state` output into ``optimizers``; :class:`ConbotsError` on a misfit."""
    info = state.card.get("optimizers") or {}
    if sorted(info) != sorted(optimizers):
        raise ConbotsError(f"{where}: optimizers {sorted(info)}, but the run's config builds {sorted(optimizers)}")
    for part, optimizer in optimizers.items():
        if info[part].get("class") != type(optimizer).__name__:
            raise ConbotsError(f"{where}: {part} optimizer {info[part].get('class')!r}, the run's is {type(optimizer).__name__}")
        entries: dict[int, dict[str, Any]] = {}
        prefix = f"{OPTIMIZER_PREFIX}{part}."
        for name, value in state.tensors.items():
            if name.startswith(prefix):
                index, key = name[len(prefix):].split(".", 1)
                entries.setdefault(int(index), {})[key] = value
        try:
            optimizer.load_state_dict({"state": entries, "param_groups": info[part].get("param_groups", [])})
        except (ValueError, KeyError, TypeError) as exc:
            raise ConbotsError(f"{where}: {part} optimizer state does not fit the run's network ({exc})") from None


def replay_state(buffer: Any) -> tuple[dict[str, Any], dict[str, Any]]:
    """The filled rows of an SB3 ``ReplayBuffer`` (one environment) as tensors, and its card data."""
    import torch  # lazily, with SB3

    if buffer.n_envs != 1 or buffer.optimize_memory_usage:
        raise ValueError("replay buffer: expected one environment and optimize_memory_usage=False")
    filled = buffer.buffer_size if buffer.full else buffer.pos
    tensors = {f"{REPLAY_PREFIX}{name}": torch.from_numpy(np.ascontiguousarray(getattr(buffer, name)[:filled, 0])) for name in REPLAY_FIELDS}
    return tensors, {"pos": int(buffer.pos), "full": bool(buffer.full), "buffer_size": int(buffer.buffer_size)}


def load_replay(buffer: Any, state: LearnerState, where: str) -> None:
    """Restore :func:`replay_state` output into the (fresh, empty) ``buffer``."""
    info = state.card.get("replay") or {}
    if info.get("buffer_size") != buffer.buffer_size:
        raise ConbotsError(f"{where}: replay buffer of {info.get('buffer_size')} rows, the run's config has {buffer.buffer_size}")
    filled = buffer.buffer_size if info.get("full") else int(info.get("pos", 0))
    for name in REPLAY_FIELDS:
        value = state.tensors.get(REPLAY_PREFIX + name)
        target = getattr(buffer, name)
        array = np.asarray(value.numpy() if hasattr(value, "numpy") else value) if value is not None else None
        if array is None or array.shape != (filled, *target.shape[2:]):
            shape = None if array is None else array.shape
            raise ConbotsError(f"{where}: replay.{name} has shape {shape}, expected {(filled, *target.shape[2:])}")
        target[:filled, 0] = array
    buffer.pos = int(info.get("pos", 0))
    buffer.full = bool(info.get("full", False))


class OffPolicyLearner:
    """One SB3 off-policy learner (:class:`~conbots_cli.learners.protocol.Learner`, module docstring).

    ``optimizers(model)`` names the model's optimizers; ``extra_tensors(model)`` returns its own
    tensors to keep (``{name: tensor}``, restored in place by ``copy_``).
    """

    def __init__(self, model: Any, optimizers: Optimizers, extra_tensors: Callable[[Any], dict[str, Any]] | None = None) -> None:
        self.model = model
        self._optimizers = optimizers
        self._extra = extra_tensors or (lambda model: {})

    @property
    def steps(self) -> int:
        return int(self.model.num_timesteps)

    def train_unit(
        self, steps: int, torch_seed: int, env_seed: int, progress: Progress | None = None, log: RowSink | None = None
    ) -> int:
        return train_offpolicy_unit(self.model, steps, torch_seed, env_seed, progress, log)

    def state(self) -> LearnerState:
        model = self.model
        tensors = {POLICY_PREFIX + name: _copy(value) for name, value in model.policy.state_dict().items()}
        optimizer_tensors, optimizer_card = optimizer_state(self._optimizers(model))
        tensors.update(optimizer_tensors)
        tensors.update({EXTRA_PREFIX + name: _copy(value) for name, value in self._extra(model).items()})
        replay_tensors, replay_card = replay_state(model.replay_buffer)
        tensors.update(replay_tensors)
        card = {
            "steps": int(model.num_timesteps),
            "updates": int(model._n_updates),
            "episodes": int(model._episode_num),
            "optimizers": optimizer_card,
            "replay": replay_card,
        }
        return LearnerState(tensors, card)

    def load_state(self, state: LearnerState, where: str) -> None:
        import torch  # lazily, with SB3

        model = self.model
        policy_state = {n[len(POLICY_PREFIX):]: v for n, v in state.tensors.items() if n.startswith(POLICY_PREFIX)}
        try:
            model.policy.load_state_dict(policy_state, strict=True)
        except RuntimeError as exc:
            raise ConbotsError(f"{where}: does not fit the run's networks ({str(exc).splitlines()[0]})") from None
        load_optimizers(self._optimizers(model), state, where)
        for name, target in self._extra(model).items():
            value = state.tensors.get(EXTRA_PREFIX + name)
            if value is None or tuple(value.shape) != tuple(target.shape):
                raise ConbotsError(f"{where}: tensor extra.{name} is missing or has another shape")
            with torch.no_grad():
                target.copy_(value)
        load_replay(model.replay_buffer, state, where)
        model.num_timesteps = int(state.card.get("steps", 0))
        model._n_updates = int(state.card.get("updates", 0))
        model._episode_num = int(state.card.get("episodes", 0))

    def close(self) -> None:
        self.model.get_env().close()


__all__ = [
    "OffPolicyLearner",
    "REPLAY_FIELDS",
    "load_optimizers",
    "load_replay",
    "optimizer_state",
    "replay_state",
    "train_offpolicy_unit",
]
