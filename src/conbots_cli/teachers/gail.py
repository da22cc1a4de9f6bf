"""GAIL teacher training on stable-baselines3: a TRPO generator and a small discriminator.

This is the algorithm of the paper's teachers (the TF1-era stable-baselines ``GAIL``) rewritten on
stable-baselines3 + sb3-contrib, readable top to bottom. One *iteration* is what the archives' run
did per loop:

1. ``g_step`` (3) times: collect ``n_steps`` (1024) transitions with the current policy in
   :class:`~conbots_cli.board.envs.TeacherEnv` (the teacher is the agent, the heuristic learner is attached
   and coupled by the modality's springs), replace their rewards by the GAIL reward of the current
   discriminator, recompute GAE advantages, and take one TRPO step (:meth:`sb3_contrib.TRPO.train`).
2. ``d_step`` Adam steps of the discriminator (16 by default; the archives: 1) on the last
   rollout's transitions, split in ``d_step`` batches, each against as many expert transitions
   drawn without replacement from the expert dataset.

Sign convention: the discriminator's output ``D(s, a) = sigmoid(logit)`` is the probability that the
transition ``(s, a)`` is the *expert's* (expert label 1, generator label 0). The generator's reward
is ``−log(1 − D(s, a)) = softplus(logit) ≥ 0``: higher for more expert-like transitions. The
discriminator minimises binary cross-entropy on both batches minus ``d_entropy_coef`` times the mean
Bernoulli entropy of its outputs (the archives' ``adversary_entcoeff``, a regulariser against
over-confidence).

Reward substitution: the environment is wrapped in :class:`ZeroReward`, so after
:meth:`~stable_baselines3.common.on_policy_algorithm.OnPolicyAlgorithm.collect_rollouts` the
rollout buffer's rewards hold only SB3's time-limit bootstrap ``γ·V(s_T)`` (added at truncated
episode ends). The GAIL rewards are added to that, and
:meth:`~stable_baselines3.common.buffers.RolloutBuffer.compute_returns_and_advantage` is run again
before ``train()``. The environment's own reward (a distance diagnostic) is never seen by TRPO.

Discriminator input (``d_features``): by default the *relative* geometry ``(Ψ − Υ, Λ − Υ,
action)`` in board units (where target and learner are seen from the teacher, and its move);
``"observation"`` gives the archives' ``(observation (6,), action (2,))``, ``"both"`` the two
together. The features are normalised with the mean and standard deviation of the *expert* data
(fitted once, stored with the discriminator). A fixed, expert-fitted normaliser keeps the reward function from drifting with the generator's data (the archives used a
running mean over both) and makes resuming trivial. Generator actions are the *executed* ones,
clipped to the action box [−2, 2]. Expert actions are the recorded teacher displacements, whole
numbers up to ±5 in the archives (under 1 % of them leave the box); with ``expert_actions="clip"``
(default) they are clipped to the box too, so that the discriminator cannot tell the expert apart by
moves the generator can never make; ``"raw"`` keeps them.

Episodes: with ``episodes="expert"`` (default) every training episode replays the target path of a
randomly chosen expert trajectory (the human pairs did not follow the FC cursor: their targets
move faster and over a wider part of the board), so generator and expert see the same task; with
``"task"`` the episodes are the configured task's (FC) training episodes.

Behaviour-cloning warm start (``bc_epochs``, 10 by default; 0 turns it off): before the first
iteration the policy's mean is fitted to the expert actions by mean squared error, as stable-baselines'
``pretrain`` (which the archives' ``ExpertDataset`` was built for) did. Whether the paper's authors
used it is not recorded; ``docs/teacher.md`` shows why the project does: without it a run on the
simulated data lost the target in its first iterations and never found it again.

Determinism and resume: every iteration derives its own seeds from ``(seed, iteration)`` and
resets the environment at its start, so an iteration's result depends only on the state at its
start. That state — policy and value net, TRPO's (value) optimiser, discriminator, its optimiser —
is saved as safetensors with every snapshot (counters and seeds in JSON beside it); resuming from
the last snapshot continues exactly as an uninterrupted run would.
"""

from __future__ import annotations

import json
import math
import time
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import torch as th
from numpy.typing import NDArray
from pydantic import Field, model_validator
from torch import nn
from torch.nn import functional as F

from conbots_cli.board import physics
from conbots_cli.board.config import EnvConfig, NoiseConfig
from conbots_cli.runtime.config import StrictModel
from conbots_cli.errors import ConbotsError
from conbots_cli.data.expert import ExpertDataset
from conbots_cli.runtime.io import atomic_path, write_json_atomic, write_text_atomic
from conbots_cli.teachers.files import load_teacher, save_teacher
from conbots_cli.teachers.policies import MlpTeacher

FloatArray = NDArray[np.float64]

STATE_FILE = "training-state.safetensors"
STATE_CARD = "training-state.json"
METRICS_FILE = "metrics.jsonl"
MANIFEST_FILE = "manifest.json"
SNAPSHOTS_DIR = "snapshots"
FINAL_DIR = "teacher"


# --------------------------------------------------------------------------------------------
# Hyper-parameters


class GailConfig(StrictModel):
    """GAIL hyper-parameters. The generator's defaults are the published archives' (names in
    parentheses). The discriminator's are not: with the archives' (one Adam step of 3e-4 per 3072
    environment steps, on the raw observation) the discriminator stays near its initialisation for
    hundreds of iterations and the generator drifts away from the target (measured in
    ``docs/teacher.md``); ``d_step = 1, d_learning_rate = 3e-4, d_features = "observation"``
    restores them."""

    gamma: float = Field(0.99, gt=0, le=1, description="discount (gamma)")
    n_steps: int = Field(1024, ge=2, description="transitions per TRPO step (timesteps_per_batch)")
    target_kl: float = Field(0.01, gt=0, description="TRPO trust region (max_kl)")
    cg_max_steps: int = Field(10, ge=1, description="conjugate-gradient iterations (cg_iters)")
    cg_damping: float = Field(0.01, ge=0, description="Fisher damping (cg_damping)")
    gae_lambda: float = Field(0.98, ge=0, le=1, description="GAE lambda (lam)")
    vf_learning_rate: float = Field(3e-4, gt=0, description="value-function Adam step (vf_stepsize)")
    n_critic_updates: int = Field(3, ge=1, description="value-function epochs per TRPO step (vf_iters)")
    vf_batch_size: int = Field(128, ge=1, description="value-function minibatch (128 in the archives' TRPO)")
    line_search_shrinking_factor: float = Field(0.8, gt=0, lt=1)
    line_search_max_iter: int = Field(10, ge=1)
    policy_hidden: tuple[int, int] = Field((64, 64), description="policy and value net: two tanh layers")
    g_step: int = Field(3, ge=1, description="generator (TRPO) steps per iteration (g_step)")
    d_step: int = Field(16, ge=1, description="discriminator Adam steps per iteration (archives: d_step 1)")
    d_learning_rate: float = Field(1e-3, gt=0, description="discriminator Adam step (archives: d_stepsize 3e-4)")
    d_hidden: tuple[int, int] = Field((100, 100), description="discriminator tanh layers (hidden_size_adversary)")
    d_entropy_coef: float = Field(0.001, ge=0, description="discriminator entropy bonus (adversary_entcoeff)")
    d_features: Literal["relative", "observation", "both"] = Field(
        "relative", description="discriminator input: relative geometry (default) or the raw observation"
    )
    expert_actions: Literal["clip", "raw"] = Field(
        "clip", description="clip expert actions to the action box [-2, 2] (default) or keep them raw"
    )
    episodes: Literal["expert", "task"] = Field(
        "expert", description="replay the expert trajectories' target paths, or the task's episodes"
    )
    bc_epochs: int = Field(
        10, ge=0, description="behaviour-cloning epochs before GAIL (stable-baselines' pretrain); 0 = none"
    )
    bc_batch_size: int = Field(64, ge=1, description="behaviour-cloning minibatch")
    bc_learning_rate: float = Field(1e-3, gt=0, description="behaviour-cloning Adam step")

    @property
    def timesteps_per_iteration(self) -> int:
        return self.g_step * self.n_steps


TEACHER_NOISE = NoiseConfig(kind="uniform", level=3.0)
"""The heuristic learner's visual noise while a teacher is trained (and measured): a point on the
circle of radius 3 around the target. With it, the published teachers and the heuristic learner
reproduce the human pairs' distances in the archives (HH: teacher–target 1.77 vs 1.91 units,
learner–target 2.84 vs 2.78, teacher–learner 1.93 vs 1.92); with the learner environment's
default (normal, σ = 16) the learner wanders 7 units from the target and the discriminator tells
the pairs apart by the learner alone. See ``docs/teacher.md``."""


class TeacherEnvConfig(EnvConfig):
    """:class:`EnvConfig` of teacher training: the same fields, the heuristic learner's noise
    defaulting to :data:`TEACHER_NOISE`."""

    noise: NoiseConfig = Field(default_factory=lambda: TEACHER_NOISE.model_copy())


class TeacherTrainingConfig(StrictModel):
    """Everything that defines one ``train-teacher`` run (a config file's top level)."""

    env: TeacherEnvConfig = Field(default_factory=TeacherEnvConfig)
    gail: GailConfig = Field(default_factory=GailConfig)
    timesteps: int = Field(
        300_000, ge=1, description="environment steps in total (rounded up to whole iterations)"
    )
    snapshots: int = Field(10, ge=1, description="teacher versions saved over training (the paper's ten)")
    seed: int = Field(0, ge=0)
    eval_episodes: int = Field(4, ge=1, description="fixed FC episodes of the tracking metric")

    @model_validator(mode="after")
    def _trainable_env(self) -> TeacherTrainingConfig:
        if self.gail.n_steps * self.gail.g_step < self.gail.d_step:
            raise ValueError("gail.d_step: more discriminator batches than generator transitions")
        return self

    @property
    def iterations(self) -> int:
        """Whole iterations covering ``timesteps``."""
        return max(1, math.ceil(self.timesteps / self.gail.timesteps_per_iteration))

    def snapshot_iterations(self) -> list[int]:
        """The (1-based) iterations after which a snapshot is saved: ``snapshots`` of them spread
        evenly, the last one at the end (fewer when there are fewer iterations)."""
        total = self.iterations
        return sorted({math.ceil(k * total / self.snapshots) for k in range(1, self.snapshots + 1)})


# --------------------------------------------------------------------------------------------
# Environment wrappers


class ZeroReward(gym.Wrapper):
    """Replace the environment's reward by 0 (GAIL supplies the reward); the original goes to
    ``info["env_reward"]``."""

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        info["env_reward"] = float(reward)
        return observation, 0.0, terminated, truncated, info


class ExpertTargetEpisodes(gym.Wrapper):
    """Every reset replays the target path ``(T, 2)`` (board units) of one expert trajectory,
    chosen uniformly by the wrapper's generator (seeded by ``reset(seed=…)``)."""

    def __init__(self, env: gym.Env, targets: Sequence[FloatArray]) -> None:
        super().__init__(env)
        if not targets:
            raise ValueError("ExpertTargetEpisodes: no target paths")
        self.targets = [np.asarray(target, dtype=np.float64) for target in targets]
        self._rng = np.random.default_rng()

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[Any, dict[str, Any]]:
        if seed is not None:
            self._rng = np.random.default_rng([seed, 1])
        target = self.targets[int(self._rng.integers(len(self.targets)))]
        return self.env.reset(seed=seed, options={**(options or {}), "target": target})


def expert_target_paths(expert: ExpertDataset) -> list[FloatArray]:
    """The target path ``(T, 2)`` in board units of every expert trajectory (rows of observation
    columns 4–5 × 60, clipped to the target range); trajectories shorter than 2 rows are skipped."""
    paths = []
    for observations, _ in expert.trajectories():
        if observations.shape[0] >= 2:
            paths.append(physics.clip_round_targets(observations[:, 4:6] * physics.BOARD_SIZE))
    return paths


def make_teacher_env(config: TeacherTrainingConfig, expert: ExpertDataset) -> gym.Env:
    """The generator's environment: :class:`TeacherEnv` from ``config.env``, optionally replaying
    expert target paths, with its reward zeroed."""
    from conbots_cli.board.envs import TeacherEnv

    env_config = config.env
    try:
        env: gym.Env = TeacherEnv(
            task=env_config.task,
            modality=env_config.coupling.modality,
            stiffness=env_config.coupling.stiffness,
            connected=env_config.connected,
            noise=env_config.noise.kind,
            noise_level=env_config.noise.level,
            step_scale=env_config.step_scale,
            offset=env_config.offset,
        )
    except ValueError as exc:
        raise ConbotsError(f"teacher environment: {exc}") from None
    if config.gail.episodes == "expert":
        env = ExpertTargetEpisodes(env, expert_target_paths(expert))
    return ZeroReward(env)


# --------------------------------------------------------------------------------------------
# Discriminator


FeatureMode = Literal["relative", "observation", "both"]


def discriminator_features(observations: th.Tensor, actions: th.Tensor, mode: FeatureMode) -> th.Tensor:
    """What the discriminator looks at, ``(n, 6)`` or ``(n, 8)``, from observations ``(n, 6)``
    (positions / 60) and actions ``(n, 2)`` (board units per step).

    * ``"observation"``: ``(observation, action)`` as they are (the archives' discriminator);
    * ``"relative"``: ``(Ψ − Υ, Λ − Υ, action)`` in board units: where the target and the learner
      are *seen from the teacher*, and its move. The human teachers differ from a poor generator in
      this relative geometry (a move toward the target, a distance of about 2 units), which the
      absolute observation buries under positions spread over the whole board;
    * ``"both"``: ``(observation, Ψ − Υ, Λ − Υ, action)``, ``(n, 12)``.
    """
    if mode == "observation":
        return th.cat([observations, actions], dim=-1)
    board = observations * physics.BOARD_SIZE
    teacher = board[..., 0:2]
    relative = th.cat([board[..., 4:6] - teacher, board[..., 2:4] - teacher, actions], dim=-1)
    if mode == "relative":
        return relative
    return th.cat([observations, relative], dim=-1)


class Discriminator(nn.Module):
    """``(observation (n, 6), action (n, 2)) → logit (n,)``; ``sigmoid(logit)`` = P(expert).

    The inputs are turned into :func:`discriminator_features` (``features`` mode), normalised by
    the fixed ``mean`` and ``std`` given at construction (the expert data's, see
    :func:`fit_normaliser`), then pass two tanh layers (default 100 wide).
    """

    def __init__(
        self,
        mean: ArrayLike8,
        std: ArrayLike8,
        hidden: Sequence[int] = (100, 100),
        features: FeatureMode = "observation",
    ) -> None:
        super().__init__()
        self.features = features
        self.register_buffer("input_mean", th.as_tensor(np.asarray(mean, dtype=np.float32)))
        self.register_buffer("input_std", th.as_tensor(np.asarray(std, dtype=np.float32)))
        layers: list[nn.Module] = []
        width = self.input_mean.shape[0]
        for size in hidden:
            layers += [nn.Linear(width, int(size)), nn.Tanh()]
            width = int(size)
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, observations: th.Tensor, actions: th.Tensor) -> th.Tensor:
        inputs = discriminator_features(observations, actions, self.features)
        return self.net((inputs - self.input_mean) / self.input_std).squeeze(-1)

    def reward(self, observations: FloatArray, actions: FloatArray) -> FloatArray:
        """GAIL reward ``−log(1 − D) = softplus(logit)`` ``(n,)`` for numpy inputs ``(n, 6)``, ``(n, 2)``."""
        with th.no_grad():
            logits = self(_tensor(observations), _tensor(actions))
        return F.softplus(logits).numpy().astype(np.float64)

    def probability(self, observations: FloatArray, actions: FloatArray) -> FloatArray:
        """``D(s, a)`` = P(expert) ``(n,)``."""
        with th.no_grad():
            return th.sigmoid(self(_tensor(observations), _tensor(actions))).numpy().astype(np.float64)


ArrayLike8 = Sequence[float] | NDArray[np.floating]


def _tensor(array: NDArray[np.floating]) -> th.Tensor:
    return th.as_tensor(np.asarray(array, dtype=np.float32))


def fit_normaliser(
    observations: FloatArray, actions: FloatArray, features: FeatureMode = "observation", floor: float = 1e-3
) -> tuple[FloatArray, FloatArray]:
    """Mean and standard deviation of the :func:`discriminator_features` of ``(observation,
    action)`` rows; std floored at ``floor`` so a constant column does not divide by zero."""
    inputs = discriminator_features(_tensor(observations), _tensor(actions), features).numpy().astype(np.float64)
    return inputs.mean(axis=0), np.maximum(inputs.std(axis=0), floor)


def bernoulli_entropy(logits: th.Tensor) -> th.Tensor:
    """Entropy (nats) of Bernoulli(sigmoid(logit)), elementwise: ``(1 − σ(z))·z − log σ(z)``."""
    return (1.0 - th.sigmoid(logits)) * logits - F.logsigmoid(logits)


def discriminator_loss(
    discriminator: Discriminator,
    expert_observations: th.Tensor,
    expert_actions: th.Tensor,
    generator_observations: th.Tensor,
    generator_actions: th.Tensor,
    entropy_coef: float,
) -> tuple[th.Tensor, dict[str, float]]:
    """BCE (expert → 1, generator → 0) minus ``entropy_coef`` × mean entropy; returns the loss and
    its diagnostics: ``d_loss``, ``d_expert_accuracy`` (share of expert rows with D > ½),
    ``d_generator_accuracy`` (share of generator rows with D < ½), ``d_entropy``."""
    expert_logits = discriminator(expert_observations, expert_actions)
    generator_logits = discriminator(generator_observations, generator_actions)
    expert_loss = F.binary_cross_entropy_with_logits(expert_logits, th.ones_like(expert_logits))
    generator_loss = F.binary_cross_entropy_with_logits(generator_logits, th.zeros_like(generator_logits))
    entropy = bernoulli_entropy(th.cat([expert_logits, generator_logits])).mean()
    loss = expert_loss + generator_loss - entropy_coef * entropy
    stats = {
        "d_loss": float(loss.detach()),
        "d_expert_accuracy": float((expert_logits > 0).float().mean()),
        "d_generator_accuracy": float((generator_logits < 0).float().mean()),
        "d_entropy": float(entropy.detach()),
    }
    return loss, stats


def expert_arrays(expert: ExpertDataset, mode: Literal["clip", "raw"]) -> tuple[FloatArray, FloatArray]:
    """The expert's ``(observations (N, 6), actions (N, 2))`` as the discriminator sees them."""
    actions = physics.clip_actions(expert.actions) if mode == "clip" else np.asarray(expert.actions, dtype=np.float64)
    return np.asarray(expert.observations, dtype=np.float64), actions


# --------------------------------------------------------------------------------------------
# Flat state for safetensors


def optimizer_to_flat(optimizer: th.optim.Optimizer, prefix: str) -> tuple[dict[str, th.Tensor], dict[str, Any]]:
    """An optimiser's state as flat tensors ``{prefix.state.<param>.<key>: tensor}`` and its
    param groups as JSON-ready metadata."""
    state = optimizer.state_dict()
    tensors: dict[str, th.Tensor] = {}
    for index, entry in state["state"].items():
        for key, value in entry.items():
            tensor = value if isinstance(value, th.Tensor) else th.tensor(value)
            tensors[f"{prefix}.state.{index}.{key}"] = tensor.detach().clone().contiguous()
    groups = [{key: (list(value) if isinstance(value, tuple) else value) for key, value in group.items()} for group in state["param_groups"]]
    return tensors, {"param_groups": groups}


def optimizer_from_flat(
    optimizer: th.optim.Optimizer, tensors: dict[str, th.Tensor], meta: dict[str, Any], prefix: str
) -> None:
    """Load what :func:`optimizer_to_flat` wrote into ``optimizer``."""
    state: dict[int, dict[str, th.Tensor]] = {}
    start = f"{prefix}.state."
    for name, tensor in tensors.items():
        if name.startswith(start):
            index, key = name[len(start):].split(".", 1)
            state.setdefault(int(index), {})[key] = tensor
    groups = []
    for group in meta["param_groups"]:
        group = dict(group)
        if "betas" in group:
            group["betas"] = tuple(group["betas"])
        groups.append(group)
    optimizer.load_state_dict({"state": state, "param_groups": groups})


def module_to_flat(module: nn.Module, prefix: str) -> dict[str, th.Tensor]:
    return {f"{prefix}.{name}": value.detach().clone().contiguous() for name, value in module.state_dict().items()}


def module_from_flat(module: nn.Module, tensors: dict[str, th.Tensor], prefix: str) -> None:
    start = f"{prefix}."
    module.load_state_dict({name[len(start):]: value for name, value in tensors.items() if name.startswith(start)})


# --------------------------------------------------------------------------------------------
# The trainer


@contextmanager
def torch_threads(threads: int | None) -> Iterator[None]:
    """Run the block with ``threads`` torch threads (``None``: leave torch's setting alone).

    The networks here are tiny (a few thousand weights, batches of ~1000 rows): extra threads
    give no speed and, on a shared machine, spin against other processes (7× slower measured
    with 2 threads on a loaded 2-core machine), so the default everywhere is 1.
    """
    if threads is None:
        yield
        return
    previous = th.get_num_threads()
    th.set_num_threads(int(threads))
    try:
        yield
    finally:
        th.set_num_threads(previous)


def iteration_seeds(seed: int, iteration: int) -> dict[str, int]:
    """Seeds of one (1-based) iteration, derived from the run's seed: ``global`` (python, numpy,
    torch: action sampling, minibatch shuffles), ``env`` (episodes, noise, learner) and ``expert``
    (the discriminator's expert batches)."""
    words = np.random.SeedSequence([int(seed), int(iteration)]).generate_state(3)
    return {"global": int(words[0]), "env": int(words[1]), "expert": int(words[2])}


def policy_teacher(policy: Any, card: dict[str, Any] | None = None) -> MlpTeacher:
    """The project's :class:`MlpTeacher` of an SB3 ``MlpPolicy`` with two tanh layers: policy net
    ``Linear(6, h0), Tanh, Linear(h0, h1), Tanh``, ``action_net`` ``Linear(h1, 2)``, ``log_std`` (2,).
    Weights keep float32; MlpTeacher stores them as ``x @ w``, i.e. transposed."""
    net = policy.mlp_extractor.policy_net
    linears = [layer for layer in net if isinstance(layer, nn.Linear)]
    if len(linears) != 2 or not all(isinstance(layer, nn.Tanh) for layer in net if not isinstance(layer, nn.Linear)):
        raise ValueError("policy_teacher: expected a policy net of two Linear layers with Tanh")

    def array(tensor: th.Tensor) -> np.ndarray:
        return tensor.detach().cpu().numpy().copy()

    return MlpTeacher(
        w0=array(linears[0].weight).T,
        b0=array(linears[0].bias),
        w1=array(linears[1].weight).T,
        b1=array(linears[1].bias),
        w2=array(policy.action_net.weight).T,
        b2=array(policy.action_net.bias),
        logstd=array(policy.log_std)[None, :],
        card=card,
    )


class GailTrainer:
    """GAIL state and one-iteration step (see the module docstring).

    ``expert``: the demonstrations; ``config``: the run. ``metric_fn(teacher) -> dict`` adds
    per-iteration metrics of the current deterministic teacher (the tracking similarity), or ``None``.
    ``threads``: torch threads while an iteration runs (see :func:`torch_threads`); results are
    bit-identical only for the same thread count.
    """

    def __init__(
        self,
        config: TeacherTrainingConfig,
        expert: ExpertDataset,
        metric_fn: Callable[[MlpTeacher], dict[str, float]] | None = None,
        threads: int | None = 1,
    ) -> None:
        from sb3_contrib import TRPO
        from stable_baselines3.common.logger import Logger
        from stable_baselines3.common.utils import set_random_seed
        from stable_baselines3.common.vec_env import DummyVecEnv

        self.config = config
        self.metric_fn = metric_fn
        self.threads = threads
        hp = config.gail
        set_random_seed(config.seed)
        self.vec_env = DummyVecEnv([lambda: make_teacher_env(config, expert)])
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # batch size not dividing n_steps
            self.model = TRPO(
                "MlpPolicy",
                self.vec_env,
                learning_rate=hp.vf_learning_rate,
                n_steps=hp.n_steps,
                batch_size=hp.vf_batch_size,
                gamma=hp.gamma,
                cg_max_steps=hp.cg_max_steps,
                cg_damping=hp.cg_damping,
                line_search_shrinking_factor=hp.line_search_shrinking_factor,
                line_search_max_iter=hp.line_search_max_iter,
                n_critic_updates=hp.n_critic_updates,
                gae_lambda=hp.gae_lambda,
                target_kl=hp.target_kl,
                policy_kwargs={"net_arch": {"pi": list(hp.policy_hidden), "vf": list(hp.policy_hidden)}, "activation_fn": nn.Tanh},
                seed=config.seed,
                device="cpu",
                verbose=0,
            )
        self.model.set_logger(Logger(folder=None, output_formats=[]))
        self.model._setup_learn(total_timesteps=config.iterations * hp.timesteps_per_iteration)
        self.callback = self.model._init_callback(None)

        self.expert_observations, self.expert_actions = expert_arrays(expert, hp.expert_actions)
        mean, std = fit_normaliser(self.expert_observations, self.expert_actions, hp.d_features)
        th.manual_seed(config.seed)
        self.discriminator = Discriminator(mean, std, hp.d_hidden, hp.d_features)
        self.d_optimizer = th.optim.Adam(self.discriminator.parameters(), lr=hp.d_learning_rate)
        self.iteration = 0

    # -- behaviour cloning -------------------------------------------------------------------

    def pretrain(self) -> dict[str, float]:
        """Behaviour cloning before GAIL: ``bc_epochs`` epochs of Adam on the mean squared error
        between the policy's mean action and the expert's (clipped) action, over shuffled
        minibatches, as stable-baselines' ``pretrain`` did for continuous actions. Only the policy
        net and ``action_net`` move (``log_std`` and the value net stay). Seeded by iteration 0's
        seeds. Returns ``bc_loss_first`` / ``bc_loss_last`` (mean MSE of the first / last epoch)."""
        hp = self.config.gail
        if hp.bc_epochs == 0:
            return {}
        with torch_threads(self.threads):
            seeds = iteration_seeds(self.config.seed, 0)
            rng = np.random.default_rng(seeds["expert"])
            policy = self.model.policy
            parameters = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
            optimizer = th.optim.Adam(parameters, lr=hp.bc_learning_rate)
            observations, actions = _tensor(self.expert_observations), _tensor(self.expert_actions)
            losses = []
            for _ in range(hp.bc_epochs):
                order = rng.permutation(observations.shape[0])
                epoch = []
                for start in range(0, order.size, hp.bc_batch_size):
                    rows = th.as_tensor(order[start : start + hp.bc_batch_size])
                    latent = policy.mlp_extractor.forward_actor(observations[rows])
                    loss = F.mse_loss(policy.action_net(latent), actions[rows])
                    optimizer.zero_grad()
                    loss.backward()
                    optimizer.step()
                    epoch.append(float(loss.detach()))
                losses.append(float(np.mean(epoch)))
        return {"bc_loss_first": losses[0], "bc_loss_last": losses[-1]}

    # -- one iteration -----------------------------------------------------------------------

    def _relabel(self) -> FloatArray:
        """Add GAIL rewards to the rollout buffer and recompute returns and advantages.

        Returns the GAIL rewards ``(n_steps,)``. The buffer's rewards held only the time-limit
        bootstrap (the env's reward is zeroed); ``_last_obs`` / ``_last_episode_starts`` are what
        ``collect_rollouts`` ended on.
        """
        buffer = self.model.rollout_buffer
        observations = buffer.observations.reshape(-1, buffer.observations.shape[-1])
        actions = physics.clip_actions(buffer.actions.reshape(-1, buffer.actions.shape[-1]))
        rewards = self.discriminator.reward(observations, actions)
        buffer.rewards += rewards.reshape(buffer.rewards.shape).astype(np.float32)
        with th.no_grad():
            last_values = self.model.policy.predict_values(_tensor(self.model._last_obs))
        buffer.compute_returns_and_advantage(last_values=last_values, dones=self.model._last_episode_starts)
        return rewards

    def _discriminator_step(self, rng: np.random.Generator) -> dict[str, float]:
        """``d_step`` Adam steps on the last rollout vs. expert rows drawn without replacement."""
        hp = self.config.gail
        buffer = self.model.rollout_buffer
        generator_observations = buffer.observations.reshape(-1, buffer.observations.shape[-1]).astype(np.float64)
        generator_actions = physics.clip_actions(buffer.actions.reshape(-1, buffer.actions.shape[-1]))
        batch = generator_observations.shape[0] // hp.d_step
        stats: list[dict[str, float]] = []
        for index in range(hp.d_step):
            rows = slice(index * batch, (index + 1) * batch)
            expert_rows = rng.choice(self.expert_observations.shape[0], size=batch, replace=batch > self.expert_observations.shape[0])
            loss, step_stats = discriminator_loss(
                self.discriminator,
                _tensor(self.expert_observations[expert_rows]),
                _tensor(self.expert_actions[expert_rows]),
                _tensor(generator_observations[rows]),
                _tensor(generator_actions[rows]),
                hp.d_entropy_coef,
            )
            self.d_optimizer.zero_grad()
            loss.backward()
            self.d_optimizer.step()
            stats.append(step_stats)
        return {key: float(np.mean([entry[key] for entry in stats])) for key in stats[0]}

    def run_iteration(self, on_rollout: Callable[[int], None] | None = None) -> dict[str, Any]:
        """Run the next iteration; returns its metrics (JSON-ready)."""
        with torch_threads(self.threads):
            return self._run_iteration(on_rollout)

    def _run_iteration(self, on_rollout: Callable[[int], None] | None) -> dict[str, Any]:
        from stable_baselines3.common.utils import set_random_seed

        hp = self.config.gail
        self.iteration += 1
        seeds = iteration_seeds(self.config.seed, self.iteration)
        set_random_seed(seeds["global"])
        self.vec_env.seed(seeds["env"])
        self.model._last_obs = self.vec_env.reset()
        self.model._last_episode_starts = np.ones((self.vec_env.num_envs,), dtype=bool)
        started = time.perf_counter()

        rewards, distances, policy_stats = [], [], []
        for _ in range(hp.g_step):
            self.model.collect_rollouts(self.vec_env, self.callback, self.model.rollout_buffer, n_rollout_steps=hp.n_steps)
            rewards.append(self._relabel())
            board = self.model.rollout_buffer.observations.reshape(-1, 6) * physics.BOARD_SIZE
            distances.append(np.linalg.norm(board[:, 0:2] - board[:, 4:6], axis=1))
            self.model.train()
            values = self.model.logger.name_to_value
            policy_stats.append(
                {
                    "kl": float(values["train/kl_divergence_loss"]),
                    "line_search_success": float(values["train/is_line_search_success"]),
                    "value_loss": float(values["train/value_loss"]),
                    "policy_std": float(values["train/std"]),
                }
            )
            if on_rollout is not None:
                on_rollout(hp.n_steps)
        d_stats = self._discriminator_step(np.random.default_rng(seeds["expert"]))

        metrics: dict[str, Any] = {
            "iteration": self.iteration,
            "timesteps": int(self.model.num_timesteps),
            "gail_reward_mean": float(np.mean(np.concatenate(rewards))),
            "train_teacher_target_distance": float(np.mean(np.concatenate(distances))),
            **{key: float(np.mean([entry[key] for entry in policy_stats])) for key in policy_stats[0]},
            **d_stats,
        }
        if self.metric_fn is not None:
            metrics.update(self.metric_fn(self.teacher()))
        metrics["seconds"] = round(time.perf_counter() - started, 3)
        return metrics

    def teacher(self, card: dict[str, Any] | None = None) -> MlpTeacher:
        """The current policy as a project teacher."""
        return policy_teacher(self.model.policy, card)

    # -- state ---------------------------------------------------------------------------------

    def state(self) -> tuple[dict[str, th.Tensor], dict[str, Any]]:
        """Everything an iteration depends on: tensors (policy, value net, optimisers,
        discriminator with its normaliser) and JSON metadata (counters, optimiser groups)."""
        tensors = module_to_flat(self.model.policy, "policy")
        tensors |= module_to_flat(self.discriminator, "discriminator")
        policy_tensors, policy_meta = optimizer_to_flat(self.model.policy.optimizer, "policy_optimizer")
        d_tensors, d_meta = optimizer_to_flat(self.d_optimizer, "discriminator_optimizer")
        tensors |= policy_tensors | d_tensors
        meta = {
            "iteration": self.iteration,
            "num_timesteps": int(self.model.num_timesteps),
            "n_updates": int(self.model._n_updates),
            "seed": self.config.seed,
            "next_iteration_seeds": iteration_seeds(self.config.seed, self.iteration + 1),
            "policy_optimizer": policy_meta,
            "discriminator_optimizer": d_meta,
        }
        return tensors, meta

    def load_state(self, tensors: dict[str, th.Tensor], meta: dict[str, Any]) -> None:
        """Restore what :meth:`state` returned."""
        module_from_flat(self.model.policy, tensors, "policy")
        module_from_flat(self.discriminator, tensors, "discriminator")
        optimizer_from_flat(self.model.policy.optimizer, tensors, meta["policy_optimizer"], "policy_optimizer")
        optimizer_from_flat(self.d_optimizer, tensors, meta["discriminator_optimizer"], "discriminator_optimizer")
        self.iteration = int(meta["iteration"])
        self.model.num_timesteps = int(meta["num_timesteps"])
        self.model._n_updates = int(meta["n_updates"])


def save_training_state(trainer: GailTrainer, directory: Path) -> None:
    """Write ``training-state.safetensors`` then ``training-state.json`` (with the tensors'
    SHA-256) into ``directory``, each atomically."""
    from safetensors.torch import save_file

    from conbots_cli.runtime.io import sha256_file

    tensors, meta = trainer.state()
    weights = directory / STATE_FILE
    with atomic_path(weights, suffix=".safetensors") as temporary:
        save_file(tensors, str(temporary))
    meta["sha256"] = sha256_file(weights)
    write_json_atomic(directory / STATE_CARD, meta)


def load_training_state(directory: Path) -> tuple[dict[str, th.Tensor], dict[str, Any]]:
    """Read a training state; :class:`ConbotsError` when missing, corrupt or mismatched."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    from conbots_cli.runtime.io import sha256_file

    card, weights = directory / STATE_CARD, directory / STATE_FILE
    try:
        meta = json.loads(card.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConbotsError(f"training state {card}: unreadable ({exc})") from None
    if not weights.is_file() or sha256_file(weights) != meta.get("sha256"):
        raise ConbotsError(f"training state {weights}: missing or does not match {card.name}")
    try:
        return load_file(str(weights)), meta
    except (SafetensorError, OSError) as exc:
        raise ConbotsError(f"training state {weights}: unreadable ({exc})") from None


# --------------------------------------------------------------------------------------------
# The stage


@dataclass
class TrainingResult:
    """What :func:`train_teacher` produced: the final teacher's directory, the snapshot
    directories (in order), the metrics of every iteration and whether it resumed."""

    teacher_dir: Path
    snapshot_dirs: list[Path]
    metrics: list[dict[str, Any]]
    resumed_from: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)


def snapshot_dir(out: Path, index: int) -> Path:
    return out / SNAPSHOTS_DIR / f"{index:02d}"


def _completed_snapshots(out: Path, count: int) -> list[int]:
    """Indices (1-based) of snapshots whose teacher card and training state are both written."""
    done = []
    for index in range(1, count + 1):
        directory = snapshot_dir(out, index)
        if (directory / "teacher.json").is_file() and (directory / STATE_CARD).is_file():
            done.append(index)
        else:
            break
    return done


def _read_metrics(path: Path, up_to: int) -> list[dict[str, Any]]:
    if not path.is_file():
        return []
    lines = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.strip():
            entry = json.loads(line)
            if entry["iteration"] <= up_to:
                lines.append(entry)
    return lines


def _config_for_manifest(config: TeacherTrainingConfig) -> dict[str, Any]:
    return json.loads(config.model_dump_json())


def _versions() -> dict[str, str]:
    import importlib.metadata as metadata

    versions = {}
    for package in ("conbots", "stable-baselines3", "sb3-contrib", "torch", "numpy", "gymnasium"):
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = "unknown"
    return versions


def prepare_output(out: Path, manifest: dict[str, Any], resume: bool, force: bool) -> list[dict[str, Any]]:
    """Claim ``out`` for a run with ``manifest``; returns ``[previous manifest]`` when resuming a
    run found there, else ``[]``.

    A folder holding another run is an error unless ``resume`` (the config and data must match)
    or ``force`` (the run's own files are removed first).
    """
    import shutil

    manifest_path = out / MANIFEST_FILE
    if out.exists() and not out.is_dir():
        raise ConbotsError(f"output {out}: exists and is not a directory")
    if manifest_path.is_file():
        if force:
            for name in (SNAPSHOTS_DIR, FINAL_DIR):
                shutil.rmtree(out / name, ignore_errors=True)
            for name in (METRICS_FILE, MANIFEST_FILE):
                (out / name).unlink(missing_ok=True)
        elif resume:
            try:
                previous = json.loads(manifest_path.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise ConbotsError(f"{manifest_path}: unreadable ({exc}); use --force to start over") from None
            for key in ("config", "data_checksum"):
                if previous.get(key) != manifest.get(key):
                    differing = key
                    if key == "config":
                        differing = next(
                            (f"config.{k}" for k in manifest["config"] if previous.get("config", {}).get(k) != manifest["config"][k]),
                            "config",
                        )
                    raise ConbotsError(
                        f"{out}: cannot resume, {differing} differs from the run there; use the same settings or --force"
                    )
            return [previous]
        else:
            raise ConbotsError(f"{out}: holds a teacher training run; pass --resume to continue it or --force to start over")
    elif not force and any((out / name).exists() for name in (SNAPSHOTS_DIR, FINAL_DIR, METRICS_FILE)):
        raise ConbotsError(f"{out}: holds teacher files without a manifest; use --force to start over")
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(manifest_path, manifest)
    return []


def train_teacher(
    config: TeacherTrainingConfig,
    expert: ExpertDataset,
    out: str | Path,
    *,
    data_checksum: str,
    data_source: str | None = None,
    resume: bool = False,
    force: bool = False,
    metric_fn: Callable[[MlpTeacher], dict[str, float]] | None = None,
    on_iteration: Callable[[dict[str, Any]], None] | None = None,
    on_rollout: Callable[[int], None] | None = None,
    threads: int | None = 1,
) -> TrainingResult:
    """Train a GAIL teacher on ``expert``; write snapshots, metrics and the final teacher to ``out``.

    Layout of ``out``: ``manifest.json`` (config, versions, data checksum), ``metrics.jsonl`` (one
    JSON object per iteration), ``snapshots/NN/`` (``teacher.safetensors`` + ``teacher.json`` and
    the training state, for ``NN`` = 01 … ``config.snapshots``) and ``teacher/`` (the final teacher,
    a copy of the last snapshot's). With ``resume`` the run continues after the last complete
    snapshot (a finished run is left as it is). ``on_iteration(metrics)`` and
    ``on_rollout(steps)`` report progress; ``threads``: torch threads (:func:`torch_threads`).
    """
    out = Path(out)
    stiffness = config.env.coupling.resolve()
    manifest = {
        "kind": "conbots.train-teacher",
        "config": _config_for_manifest(config),
        "data_checksum": data_checksum,
        "data_source": data_source,
        "modality": config.env.coupling.modality if config.env.coupling.stiffness is None else None,
        "stiffness": [stiffness.teacher, stiffness.learner],
        "iterations": config.iterations,
        "snapshot_iterations": config.snapshot_iterations(),
        "seed": config.seed,
        "versions": _versions(),
    }
    found = prepare_output(out, manifest, resume, force)

    trainer = GailTrainer(config, expert, metric_fn, threads)
    schedule = config.snapshot_iterations()
    done = _completed_snapshots(out, len(schedule)) if found else []
    resumed_from = None
    pretrain_stats: dict[str, float] = {}
    if done:
        tensors, meta = load_training_state(snapshot_dir(out, done[-1]))
        trainer.load_state(tensors, meta)
        resumed_from = trainer.iteration
    else:
        pretrain_stats = trainer.pretrain()
    metrics_path = out / METRICS_FILE
    metrics = _read_metrics(metrics_path, trainer.iteration)
    write_text_atomic(metrics_path, "".join(json.dumps(entry) + "\n" for entry in metrics))

    def card(index: int, iteration_metrics: dict[str, Any]) -> dict[str, Any]:
        return {
            "modality": manifest["modality"],
            "stiffness": manifest["stiffness"],
            "source": "gail",
            "data_checksum": data_checksum,
            "data_source": data_source,
            "hyperparameters": manifest["config"],
            "metrics": iteration_metrics,
            "snapshot": {
                "index": index,
                "of": len(schedule),
                "iteration": trainer.iteration,
                "timesteps": int(trainer.model.num_timesteps),
            },
        }

    with open(metrics_path, "a", encoding="utf-8") as stream:
        while trainer.iteration < config.iterations:
            iteration_metrics = trainer.run_iteration(on_rollout)
            if trainer.iteration == 1:
                iteration_metrics.update(pretrain_stats)
            metrics.append(iteration_metrics)
            stream.write(json.dumps(iteration_metrics) + "\n")
            stream.flush()
            if trainer.iteration in schedule:
                index = schedule.index(trainer.iteration) + 1
                directory = snapshot_dir(out, index)
                save_teacher(trainer.teacher(), directory, card(index, iteration_metrics))
                save_training_state(trainer, directory)
            if on_iteration is not None:
                on_iteration(iteration_metrics)

    last = snapshot_dir(out, len(schedule))
    final = out / FINAL_DIR


    last_teacher = load_teacher(last)
    final_card = dict(last_teacher.card)
    final_card["final"] = True
    save_teacher(last_teacher, final, final_card)
    return TrainingResult(
        teacher_dir=final,
        snapshot_dirs=[snapshot_dir(out, index) for index in range(1, len(schedule) + 1)],
        metrics=metrics,
        resumed_from=resumed_from,
    )


def iter_metrics(path: str | Path) -> Iterator[dict[str, Any]]:
    """The entries of a ``metrics.jsonl`` file, in order."""
    with open(path, encoding="utf-8") as stream:
        for line in stream:
            if line.strip():
                yield json.loads(line)


__all__ = [
    "Discriminator",
    "ExpertTargetEpisodes",
    "GailConfig",
    "GailTrainer",
    "TEACHER_NOISE",
    "TeacherEnvConfig",
    "TeacherTrainingConfig",
    "TrainingResult",
    "ZeroReward",
    "bernoulli_entropy",
    "discriminator_loss",
    "expert_target_paths",
    "fit_normaliser",
    "iteration_seeds",
    "make_teacher_env",
    "policy_teacher",
    "torch_threads",
    "train_teacher",
]
