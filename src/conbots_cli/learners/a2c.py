"""SB3-default A2C, the paper's learner, as a :class:`~conbots_cli.learners.protocol.LearnerAlgorithm`.

stable-baselines3's A2C with its defaults: ``"MlpPolicy"`` (separate 6 → 64 → 64 tanh networks for
the policy and the value), RMSprop α 0.99 ε 1e−5, learning rate 7e−4, n_steps 5, γ 0.99, no entropy
bonus, gradient norm 0.5. SB3 collects rollouts of ``n_steps`` steps and never stops inside one, so
a unit trains ``ceil(S / n_steps) · n_steps`` steps (:meth:`A2CAlgorithm.unit_granularity`).

Resumable state (:meth:`A2CLearner.state`): ``policy.<name>`` — every entry of the SB3 policy's
``state_dict()`` (``mlp_extractor.policy_net.0.weight`` (64, 6), …, ``action_net.weight`` (2, 64),
``log_std`` (2,), ``value_net.weight`` (1, 64), …), float32; ``optimizer.<i>.<key>`` — RMSprop's
per-parameter state (``step`` (0-d) and ``square_avg`` shaped like parameter ``i``; empty for an
untrained learner); card fields ``steps`` (SB3's ``num_timesteps``), ``updates`` (``_n_updates``)
and ``optimizer`` (class name and ``param_groups``). Nothing else carries over between units: each
unit reseeds every generator and resets the environment.

Two SB3 private attributes are used, because SB3 has no public way to do either while keeping the
step counters: ``_last_obs = None`` makes ``learn(reset_num_timesteps=False)`` reset the (reseeded)
environment at the start of a unit, and ``_n_updates`` is restored on resume.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from pydantic import Field

from conbots_cli.errors import ConbotsError
from conbots_cli.learners.mlp_policy import MeanPolicy
from conbots_cli.learners.protocol import LearnerState, Progress
from conbots_cli.learners.sb3_common import RowSink, quiet, training_callback
from conbots_cli.learners.seeds import seeded_generators
from conbots_cli.runtime.config import StrictModel
from conbots_cli.runtime.jsonsafe import json_ready

POLICY_PREFIX = "policy."
OPTIMIZER_PREFIX = "optimizer."


class A2CConfig(StrictModel):
    """Hyper-parameters of SB3's A2C; the defaults are SB3's own (checked by the tests)."""

    learning_rate: float = Field(7e-4, gt=0)
    n_steps: int = Field(5, ge=1)
    gamma: float = Field(0.99, gt=0, le=1)
    gae_lambda: float = Field(1.0, ge=0, le=1)
    ent_coef: float = Field(0.0, ge=0)
    vf_coef: float = Field(0.5, ge=0)
    max_grad_norm: float = Field(0.5, gt=0)
    rms_prop_eps: float = Field(1e-5, gt=0)
    use_rms_prop: bool = True
    normalize_advantage: bool = False


def build_model(params: A2CConfig, env: Any, init_seed: int) -> Any:
    """A fresh SB3 ``A2C("MlpPolicy", env)`` with ``params`` on the CPU, its network initialised
    from ``init_seed``. Its logger writes nothing (SB3's default logger makes an empty
    ``SB3-<time>`` folder in the temporary directory at every ``learn`` call)."""
    # SB3 is imported lazily: importing it (and torch) takes seconds, and the CLI starts without it
    from stable_baselines3 import A2C

    with seeded_generators(init_seed):
        model = A2C("MlpPolicy", env, device="cpu", verbose=0, seed=None, **params.model_dump())
    return quiet(model)


def train_unit(
    model: Any, steps: int, torch_seed: int, env_seed: int, progress: Progress | None = None, log: RowSink | None = None
) -> int:
    """Train the SB3 ``model`` for one game unit of ``steps`` steps (rounded up to whole rollouts).

    Seeds the global generators with ``torch_seed`` for the unit (restored afterwards) and resets
    the environment with ``env_seed``. ``log`` receives one training-log row per update
    (:func:`~conbots_cli.learners.sb3_common.training_callback`). Returns the steps trained.
    """
    before = model.num_timesteps
    callback = training_callback(progress, log) if progress is not None or log is not None else None
    with seeded_generators(torch_seed):
        model.env.seed(int(env_seed))
        model._last_obs = None  # makes learn() reset the environment (with the seed above)
        model.learn(total_timesteps=steps, reset_num_timesteps=False, callback=callback, log_interval=None, progress_bar=False)
    return int(model.num_timesteps - before)


def model_state(model: Any) -> LearnerState:
    """The SB3 ``model``'s resumable state (module docstring); tensors are CPU copies."""
    tensors: dict[str, Any] = {}
    for name, tensor in model.policy.state_dict().items():
        tensors[POLICY_PREFIX + name] = tensor.detach().cpu().clone().contiguous()
    optimizer = model.policy.optimizer
    state = optimizer.state_dict()
    for index, entries in state["state"].items():
        for key, value in entries.items():
            if not hasattr(value, "dim"):
                raise ValueError(f"optimizer state {index}.{key} is not a tensor ({type(value).__name__})")
            tensors[f"{OPTIMIZER_PREFIX}{int(index)}.{key}"] = value.detach().cpu().clone().contiguous()
    groups = [json_ready(dict(group)) for group in state["param_groups"]]
    card = {
        "steps": int(model.num_timesteps),
        "updates": int(model._n_updates),
        "optimizer": {"class": type(optimizer).__name__, "param_groups": groups},
    }
    return LearnerState(tensors, card)


def load_model_state(model: Any, state: LearnerState, where: str) -> None:
    """Restore :func:`model_state` output into ``model`` (built from the same config): the policy's
    parameters, the optimizer's state and ``param_groups``, and the counters ``num_timesteps`` and
    ``_n_updates``. :class:`ConbotsError` starting with ``where`` when it does not fit."""
    policy_state = {n[len(POLICY_PREFIX):]: v for n, v in state.tensors.items() if n.startswith(POLICY_PREFIX)}
    try:
        model.policy.load_state_dict(policy_state, strict=True)
    except RuntimeError as exc:
        first = str(exc).splitlines()[0]
        raise ConbotsError(f"{where}: does not fit the run's policy network ({first})") from None
    optimizer = model.policy.optimizer
    info = state.card.get("optimizer") or {}
    if info.get("class") != type(optimizer).__name__:
        raise ConbotsError(f"{where}: optimizer {info.get('class')!r}, but the run's config builds {type(optimizer).__name__}")
    optimizer_state: dict[int, dict[str, Any]] = {}
    for name, value in state.tensors.items():
        if name.startswith(OPTIMIZER_PREFIX):
            index, key = name[len(OPTIMIZER_PREFIX):].split(".", 1)
            optimizer_state.setdefault(int(index), {})[key] = value
    try:
        optimizer.load_state_dict({"state": optimizer_state, "param_groups": info.get("param_groups", [])})
    except (ValueError, KeyError, TypeError) as exc:
        raise ConbotsError(f"{where}: optimizer state does not fit the run's network ({exc})") from None
    model.num_timesteps = int(state.card.get("steps", 0))
    model._n_updates = int(state.card.get("updates", 0))


class A2CLearner:
    """One SB3 A2C learner (:class:`~conbots_cli.learners.protocol.Learner`); ``model`` is the SB3
    model."""

    def __init__(self, model: Any) -> None:
        self.model = model

    @property
    def steps(self) -> int:
        return int(self.model.num_timesteps)

    def train_unit(
        self, steps: int, torch_seed: int, env_seed: int, progress: Progress | None = None, log: RowSink | None = None
    ) -> int:
        return train_unit(self.model, steps, torch_seed, env_seed, progress, log)

    def state(self) -> LearnerState:
        return model_state(self.model)

    def load_state(self, state: LearnerState, where: str) -> None:
        load_model_state(self.model, state, where)

    def close(self) -> None:
        self.model.get_env().close()


def policy_arrays(tensors: Mapping[str, Any]) -> dict[str, np.ndarray]:
    """The ``policy.`` tensors of a learner state as numpy arrays, names without the prefix."""
    return {
        name[len(POLICY_PREFIX):]: value.detach().cpu().numpy() if hasattr(value, "detach") else np.asarray(value)
        for name, value in tensors.items()
        if name.startswith(POLICY_PREFIX)
    }


class A2CAlgorithm:
    """SB3-default A2C (module docstring)."""

    name = "a2c"
    source = "stable-baselines3 A2C"
    hyperparameters = A2CConfig

    def unit_granularity(self, params: A2CConfig) -> int:
        return int(params.n_steps)

    def build(self, env: Any, params: A2CConfig, seed: int) -> A2CLearner:
        return A2CLearner(build_model(params, env, seed))

    def batch_policy(self, states: Sequence[Mapping[str, Any]]) -> MeanPolicy:
        return MeanPolicy.from_state_dicts([policy_arrays(state) for state in states])

    def population_supports(self, params: A2CConfig) -> bool:
        """The batched engine implements RMSprop (SB3's default) only."""
        return bool(params.use_rms_prop)

    def population(self, params: A2CConfig, init_seeds: Sequence[int]) -> Any:
        """The batched learners (:class:`conbots_cli.learners.population.a2c.BatchedA2C`), the same
        initial weights as :meth:`build` for each seed."""
        # imported here: that module imports this one, and torch (the CLI starts without it)
        from conbots_cli.learners.population.a2c import BatchedA2C

        return BatchedA2C(params, init_seeds)


A2C_ALGORITHM = A2CAlgorithm()

__all__ = [
    "A2CAlgorithm",
    "A2CConfig",
    "A2CLearner",
    "A2C_ALGORITHM",
    "build_model",
    "load_model_state",
    "model_state",
    "policy_arrays",
    "train_unit",
]
