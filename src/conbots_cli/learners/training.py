"""Training A2C learners with and without the teacher, game unit by game unit (the paper's protocol).

One *chain* is one learner (a seed) in one condition: ``connected`` (the teacher's spring acts on
the pair) or ``alone`` (no forces; the teacher still moves and the learner still sees it). A chain
trains stable-baselines3's A2C with its defaults (``"MlpPolicy"``: separate 6 → 64 → 64 tanh
networks for the policy and the value, RMSprop α 0.99 ε 1e−5, learning rate 7e−4, n_steps 5,
γ 0.99, no entropy bonus, gradient norm 0.5) in :class:`~conbots_cli.board.envs.LearnerEnv` for
``units`` game units of ``steps_per_unit`` steps, and saves a snapshot after every unit (and, by
default, of the untrained learner as unit 0).

Seeds and resume
----------------
Every random number is drawn from a seed derived from (run seed, learner, condition, unit) by
:func:`derive_seed` (a :class:`numpy.random.SeedSequence` with those as its spawn key):

* ``init``: the generators when the network is built (its initial weights);
* per unit ``u`` ≥ 1, at the start of the unit: ``torch`` (seeds python's ``random``, numpy's
  global generator — SB3 shuffles its rollout buffer with it — and torch, which samples the
  actions) and ``env`` (the environment is reset with it; its episodes and noise follow from it).

Nothing else carries over from one unit to the next but the policy's parameters, the optimizer's
(RMSprop) state and the step counters, which is exactly what a snapshot holds
(:mod:`conbots_cli.learners.snapshots`). So resuming from the snapshot of unit u gives bit for bit what an
uninterrupted run gives, whatever the number of worker processes.

With ``paired_seeds`` (the default) the condition is left out of the derivation: learner i starts
from the same initial network and draws the same per-unit seeds in both conditions, a paired design
like the paper's "10 learners (seeds) per condition". ``paired_seeds = false`` derives them per
condition.

Units, rollouts and episodes
----------------------------
SB3 collects rollouts of ``n_steps`` (5) steps and never stops inside one, so a unit trains
``ceil(S / n_steps) · n_steps`` steps (:func:`unit_plan`; the card records the actual count).
The environment is reset at the start of every unit. With the paper's S = 1500 a unit is exactly
300 rollouts and 6 FC episodes of 250 steps, so units end on episode boundaries. When S is not a
multiple of the episode length the unit's last episode is cut: SB3 bootstraps its value at the end
of the last rollout (as at any rollout boundary), and the next unit starts a fresh episode.
"""

from __future__ import annotations

import math
import random
import time
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pydantic import Field, field_validator, model_validator

from conbots_cli.tasks import plugins
from conbots_cli.runtime import runs
from conbots_cli.learners import snapshots
from conbots_cli.board.config import CONDITIONS, ConditionName, EnvConfig
from conbots_cli.runtime.config import StrictModel
from conbots_cli.errors import ConbotsError

CONDITION_CODES: dict[str, int] = {"connected": 1, "alone": 2}
SEED_PURPOSES: dict[str, int] = {"init": 0, "torch": 1, "env": 2}
PROGRESS_EVERY = 250
"""Steps between two progress reports of a training unit."""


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


class LearnerRunConfig(StrictModel):
    """Everything that defines a ``conbots train-learner`` run (file keys = these field names).

    ``env`` is the board (task, coupling, noise, step scale, offset); its ``connected`` field is not
    used — the ``conditions`` decide. ``teacher`` is ``"oracle"``, a published archive ``.zip`` or
    a project teacher directory.
    """

    env: EnvConfig = Field(default_factory=EnvConfig)
    teacher: str = "oracle"
    learners: int = Field(10, ge=1, le=10_000)
    units: int = Field(7, ge=1, le=10_000)
    steps_per_unit: int = Field(1500, ge=1)
    conditions: tuple[ConditionName, ...] = CONDITIONS
    seed: int = Field(0, ge=0)
    save_untrained: bool = Field(True, description="save the untrained learner as unit 0")
    paired_seeds: bool = Field(True, description="learner i shares its seeds across conditions")
    a2c: A2CConfig = Field(default_factory=A2CConfig)

    @field_validator("conditions", mode="before")
    @classmethod
    def _split_conditions(cls, value: Any) -> Any:
        if isinstance(value, str):
            value = [part.strip() for part in value.split(",") if part.strip()]
        return value

    @field_validator("conditions")
    @classmethod
    def _distinct_conditions(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        if not value:
            raise ValueError("expected at least one of connected, alone")
        if len(set(value)) != len(value):
            raise ValueError(f"{', '.join(value)}: a condition is listed twice")
        return tuple(condition for condition in CONDITIONS if condition in value)

    @field_validator("teacher")
    @classmethod
    def _teacher_given(cls, value: str) -> str:
        if not value.strip():
            raise ValueError("expected 'oracle', a teacher archive .zip or a teacher directory")
        return value.strip()

    @model_validator(mode="after")
    def _no_connected_flag(self) -> LearnerRunConfig:
        if "connected" in self.env.model_fields_set:
            raise ValueError("env.connected is not used by learner runs: set conditions (connected, alone) instead")
        if self.env.noise.level is None:  # explicit in the manifest: "16" and the default are one config
            self.env.noise.level = self.env.noise.effective_level
        return self

    def to_data(self) -> dict[str, Any]:
        """The config as plain JSON data (for the manifest), without the unused ``env.connected``."""
        return self.model_dump(mode="json", exclude={"env": {"connected"}})

    @property
    def first_unit(self) -> int:
        """The first unit with a snapshot: 0 (the untrained learner) or 1."""
        return 0 if self.save_untrained else 1

    @property
    def modality_label(self) -> str:
        """The coupling as written in tables: the modality, or ``k=(teacher,learner)``."""
        coupling = self.env.coupling
        if coupling.stiffness is not None:
            return f"k=({coupling.stiffness[0]:g},{coupling.stiffness[1]:g})"
        return coupling.modality


# --------------------------------------------------------------------------------------------
# Seeds


def derive_seed(run_seed: int, learner: int, condition: str, unit: int, purpose: str, paired: bool = True) -> int:
    """A 32-bit seed for ``purpose`` (``init``, ``torch``, ``env``) of one (learner, condition, unit).

    ``SeedSequence(run_seed, spawn_key=(learner, condition code, unit, purpose code))``; the
    condition code is 0 for both conditions when ``paired``.
    """
    code = 0 if paired else CONDITION_CODES[condition]
    sequence = np.random.SeedSequence(int(run_seed), spawn_key=(int(learner), code, int(unit), SEED_PURPOSES[purpose]))
    return int(sequence.generate_state(1, np.uint32)[0])


def chain_seeds(config: LearnerRunConfig, learner: int, condition: str) -> dict[str, Any]:
    """The seeds of one chain: ``init`` and, per unit, ``torch`` and ``env`` (for the manifest)."""
    def seed(unit: int, purpose: str) -> int:
        return derive_seed(config.seed, learner, condition, unit, purpose, config.paired_seeds)

    return {
        "init": seed(0, "init"),
        "units": {str(unit): {"torch": seed(unit, "torch"), "env": seed(unit, "env")} for unit in range(1, config.units + 1)},
    }


@contextmanager
def seeded_generators(seed: int) -> Iterator[None]:
    """Seed python's ``random``, numpy's global generator and torch with ``seed`` (SB3's
    ``set_random_seed``) for the block, and restore their previous states afterwards."""
    import torch
    from stable_baselines3.common.utils import set_random_seed

    saved = (random.getstate(), np.random.get_state(), torch.get_rng_state())
    set_random_seed(int(seed))
    try:
        yield
    finally:
        random.setstate(saved[0])
        np.random.set_state(saved[1])
        torch.set_rng_state(saved[2])


@contextmanager
def torch_threads(count: int) -> Iterator[None]:
    """Use ``count`` torch threads for the block (one thread makes CPU results reproducible)."""
    import torch

    previous = torch.get_num_threads()
    torch.set_num_threads(count)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


# --------------------------------------------------------------------------------------------
# Units


@dataclass(frozen=True)
class UnitPlan:
    """How S steps per unit split into rollouts and episodes."""

    steps: int
    """Steps asked for per unit (S)."""
    rollouts: int
    """A2C rollouts per unit: ceil(S / n_steps)."""
    trained_steps: int
    """Steps actually trained per unit: rollouts · n_steps."""
    episode_length: int
    episodes: float
    """Episodes per unit: trained_steps / episode_length."""

    @property
    def whole_rollouts(self) -> bool:
        return self.trained_steps == self.steps

    @property
    def whole_episodes(self) -> bool:
        return self.trained_steps % self.episode_length == 0

    def notes(self) -> list[str]:
        """Plain-language warnings for a unit that does not end on a rollout or episode boundary."""
        notes = []
        if not self.whole_rollouts:
            notes.append(
                f"{self.steps} steps per unit is not a multiple of A2C's n_steps: each unit trains "
                f"{self.trained_steps} steps ({self.rollouts} whole rollouts)"
            )
        if not self.whole_episodes:
            notes.append(
                f"{self.trained_steps} steps per unit is not a multiple of the episode length {self.episode_length}: "
                "each unit's last episode is cut short and the next unit starts a fresh one"
            )
        return notes


def unit_plan(steps: int, n_steps: int, episode_length: int) -> UnitPlan:
    """The :class:`UnitPlan` of S = ``steps`` with rollouts of ``n_steps`` and episodes of
    ``episode_length`` steps (1500, 5, 250 → 300 rollouts, 6 episodes)."""
    rollouts = math.ceil(steps / n_steps)
    trained = rollouts * n_steps
    return UnitPlan(steps, rollouts, trained, episode_length, trained / episode_length)


def training_episode_length(config: LearnerRunConfig) -> int:
    """Length T of one training episode of the run's task (drawn with seed 0)."""
    task = plugins.get_task(config.env.task)
    return int(task.episodes("train", 1, 0, {"offset": config.env.offset})[0].shape[0])


def make_env(config: LearnerRunConfig, condition: str, teacher: Any) -> Any:
    """The :class:`~conbots_cli.board.envs.LearnerEnv` of ``condition`` with ``teacher`` attached."""
    from conbots_cli.board.envs import LearnerEnv

    env = config.env
    try:
        return LearnerEnv(
            task=env.task,
            modality=env.coupling.modality,
            stiffness=env.coupling.stiffness,
            connected=condition == "connected",
            noise=env.noise.kind,
            noise_level=env.noise.level,
            step_scale=env.step_scale,
            offset=env.offset,
            teacher=teacher,
        )
    except ValueError as exc:
        raise ConbotsError(f"learner environment: {exc}") from None


def build_model(config: LearnerRunConfig, env: Any, init_seed: int) -> Any:
    """A fresh SB3 ``A2C("MlpPolicy", env)`` with the config's hyper-parameters on the CPU, its
    network initialised from ``init_seed``. Its logger writes nothing (SB3's default logger makes
    an empty ``SB3-<time>`` folder in the temporary directory at every ``learn`` call)."""
    from stable_baselines3 import A2C
    from stable_baselines3.common.logger import Logger

    with seeded_generators(init_seed):
        model = A2C("MlpPolicy", env, device="cpu", verbose=0, seed=None, **config.a2c.model_dump())
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def _progress_callback(report: runs.Report, learner: int, condition: str, unit: int) -> Any:
    from stable_baselines3.common.callbacks import BaseCallback

    class Progress(BaseCallback):
        """Reports the steps done in the unit every :data:`PROGRESS_EVERY` steps."""

        def __init__(self) -> None:
            super().__init__()
            self.done = 0

        def _on_step(self) -> bool:
            self.done += 1
            if self.done % PROGRESS_EVERY == 0:
                report(runs.Event("steps", learner, condition, unit, float(self.done)))
            return True

    return Progress()


def train_unit(model: Any, steps: int, torch_seed: int, env_seed: int, callback: Any = None) -> int:
    """Train ``model`` for one game unit of ``steps`` steps (rounded up to whole rollouts).

    Seeds the global generators with ``torch_seed`` for the unit (restored afterwards) and resets
    the environment with ``env_seed``. Returns the steps trained.
    """
    before = model.num_timesteps
    with seeded_generators(torch_seed):
        model.env.seed(int(env_seed))
        model._last_obs = None  # makes learn() reset the environment (with the seed above)
        model.learn(total_timesteps=steps, reset_num_timesteps=False, callback=callback, log_interval=None, progress_bar=False)
    return int(model.num_timesteps - before)


# --------------------------------------------------------------------------------------------
# Chains


@dataclass(frozen=True)
class ChainJob:
    """One (learner, condition) chain to (continue to) train; picklable for worker processes."""

    run_dir: str
    config: dict[str, Any]
    teacher_spec: str
    learner: int
    condition: str
    first_unit: int
    last_unit: int
    resume_from: int | None


@dataclass
class ChainResult:
    """What a chain job did: the units it saved and their training seconds."""

    learner: int
    condition: str
    units: list[int] = field(default_factory=list)
    seconds: list[float] = field(default_factory=list)


def train_chain(job: ChainJob, report: runs.Report, should_stop: runs.ShouldStop) -> ChainResult:
    """Train one chain from ``job.first_unit`` to ``job.last_unit``, saving a snapshot per unit.

    Stops early (after a whole unit) when ``should_stop()`` turns true. Runs with one torch thread.
    """
    from conbots_cli.teachers.policies import resolve_teacher

    config = LearnerRunConfig.model_validate(job.config)
    layout = runs.RunLayout(Path(job.run_dir))
    digest = runs.config_digest(job.config)
    result = ChainResult(job.learner, job.condition)
    seed = lambda unit, purpose: derive_seed(config.seed, job.learner, job.condition, unit, purpose, config.paired_seeds)  # noqa: E731
    init_seed = seed(0, "init")
    with torch_threads(1):
        teacher = resolve_teacher(job.teacher_spec)
        env = make_env(config, job.condition, teacher)
        model = build_model(config, env, init_seed)
        if job.resume_from is not None:
            snapshots.restore_model(model, layout.snapshot_stem(job.learner, job.condition, job.resume_from))

        def save(unit: int, unit_steps: int, seconds: float, seeds: dict[str, int]) -> None:
            card = {
                "learner": job.learner,
                "condition": job.condition,
                "unit": unit,
                "steps": int(model.num_timesteps),
                "unit_steps": unit_steps,
                "updates": int(model._n_updates),
                "seeds": {"run": config.seed, "init": init_seed, **seeds},
                "timings": {"train_seconds": round(seconds, 3), "saved": runs.now_iso()},
                "config_digest": digest,
            }
            snapshots.save_snapshot(model, layout.snapshot_stem(job.learner, job.condition, unit), card)

        for unit in range(job.first_unit, job.last_unit + 1):
            if should_stop():
                break
            if unit == 0:
                save(0, 0, 0.0, {})
            else:
                seeds = {"torch": seed(unit, "torch"), "env": seed(unit, "env")}
                report(runs.Event("unit_start", job.learner, job.condition, unit, float(config.steps_per_unit)))
                started = time.perf_counter()
                callback = _progress_callback(report, job.learner, job.condition, unit)
                trained = train_unit(model, config.steps_per_unit, seeds["torch"], seeds["env"], callback)
                seconds = time.perf_counter() - started
                save(unit, trained, seconds, seeds)
                result.seconds.append(seconds)
            result.units.append(unit)
            report(runs.Event("unit_done", job.learner, job.condition, unit, result.seconds[-1] if unit else 0.0))
    report(runs.Event("chain_done", job.learner, job.condition))
    return result


# --------------------------------------------------------------------------------------------
# A whole run


@dataclass
class TrainSummary:
    """What ``train_run`` did."""

    run_dir: Path
    units_total: int
    units_skipped: int
    units_trained: int
    seconds: list[float]
    notes: list[str]


def teacher_identity(spec: str) -> dict[str, Any]:
    """The teacher's entry in the manifest: normalised spec, checksum, kind and modality.

    Loads the teacher once, so a missing or corrupt file fails here, before any work starts.
    """
    from conbots_cli.teachers.policies import resolve_teacher, teacher_checksum

    teacher = resolve_teacher(spec)  # errors name the spec as the user gave it
    normalised = "oracle" if spec.strip().lower() == "oracle" else str(Path(spec).expanduser().resolve())
    card = getattr(teacher, "card", {}) or {}
    return {
        "spec": normalised,
        "checksum": teacher_checksum(normalised),
        "kind": card.get("kind"),
        "modality": card.get("modality"),
        "source": card.get("source"),
    }


def build_manifest(config: LearnerRunConfig, teacher: Mapping[str, Any]) -> dict[str, Any]:
    """The manifest of a learner run (see :mod:`conbots_cli.runtime.runs`)."""
    task = plugins.get_task(config.env.task)
    data = config.to_data()
    return {
        "format": runs.RUN_FORMAT,
        "format_version": runs.RUN_FORMAT_VERSION,
        "created": runs.now_iso(),
        "updated": runs.now_iso(),
        "config": data,
        "config_digest": runs.config_digest(data),
        "teacher": dict(teacher),
        "tasks": {"train": {"name": task.name, "plugin": task.plugin, "distribution": runs.plugin_version(task.plugin)}},
        "versions": runs.versions(),
        "seeds": {
            f"learner-{learner:02d}": {condition: chain_seeds(config, learner, condition) for condition in config.conditions}
            for learner in range(config.learners)
        },
    }


def train_run(
    run_dir: str | Path,
    config: LearnerRunConfig,
    *,
    workers: int = 1,
    force: bool = False,
    on_event: runs.Report | None = None,
    on_plan: Any = None,
) -> TrainSummary:
    """Train (or resume) every chain of ``config`` into ``run_dir``; returns a :class:`TrainSummary`.

    Validates the task and the teacher first, writes the manifest (refusing a folder made with
    another config unless ``force``), then trains the unfinished chains over ``workers`` processes.
    ``on_plan(work)`` (optional) is called with the list of :class:`runs.ChainWork` before training.
    """
    plugins.get_task(config.env.task)
    layout = runs.RunLayout(Path(run_dir))
    teacher = teacher_identity(config.teacher)
    config = config.model_copy(update={"teacher": teacher["spec"]})
    manifest = build_manifest(config, teacher)
    runs.prepare_run(layout, manifest, force)
    plan = unit_plan(config.steps_per_unit, config.a2c.n_steps, training_episode_length(config))
    notes = plan.notes()
    if teacher.get("modality") and teacher["modality"] != config.env.coupling.modality and config.env.coupling.stiffness is None:
        notes.append(
            f"the teacher was trained for modality {teacher['modality']}, the run couples it as {config.env.coupling.modality}"
        )
    work = runs.chain_work(layout, config.learners, config.conditions, config.units, config.first_unit, manifest["config_digest"])
    if on_plan is not None:
        on_plan(work)
    data = manifest["config"]
    jobs = [
        ChainJob(str(layout.root), data, teacher["spec"], w.learner, w.condition, w.first_unit, w.last_unit, w.resume_from)
        for w in work
        if not w.done
    ]
    total = len(work) * (config.units - config.first_unit + 1)
    pending = sum(w.pending_units for w in work)
    results = runs.run_jobs(train_chain, jobs, workers, on_event)
    seconds = [value for result in results for value in result.seconds]
    trained = sum(len(result.units) for result in results)
    return TrainSummary(layout.root, total, total - pending, trained, seconds, notes)


__all__ = [
    "A2CConfig",
    "CONDITIONS",
    "ChainJob",
    "ChainResult",
    "LearnerRunConfig",
    "TrainSummary",
    "UnitPlan",
    "build_manifest",
    "build_model",
    "chain_seeds",
    "derive_seed",
    "make_env",
    "seeded_generators",
    "teacher_identity",
    "train_chain",
    "train_run",
    "train_unit",
    "unit_plan",
]
