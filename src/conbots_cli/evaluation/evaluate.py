"""Batched evaluation of learner snapshots on task episodes (``conbots evaluate``).

For every snapshot of a run and every task asked for, the learner plays the task's evaluation
episodes (FC 50, WESL 26 by default: ``task.info.evaluation_size``) and every path is scored by the
task's rule (:meth:`conbots_cli.tasks.plugins.Task.score`).

The board is the one the learner was trained on (modality, step scale) with the run's teacher
attached *as in training* (``coupling="teacher"``): the spring acts on connected learners; alone
learners have no forces but still see the teacher move. ``coupling="none"`` removes the forces for
every learner — the teacher still moves and is seen, so the observation stays the one the learner
was trained on — and measures what the learner does by itself. The learner sees the noisy target
as in training (the run's noise unless overridden); the teacher sees the true target.

Learner actions
---------------
Deterministic: the policy's mean action clipped to [−2, 2], as SB3's
``predict(deterministic=True)``. :class:`MeanPolicy` computes it from the snapshot's actor weights
in numpy float64 and rounds the mean to float32 (SB3's action dtype) before clipping. This makes the
action of one observation independent of the batch it is computed in — torch's float32 matrix
products are not: a row computed alone or among 50 may differ in the last bit, and a last-bit
difference occasionally flips the board's rounding to 2 decimals. The result differs from SB3's
float32 forward pass by at most a few float32 ulps (< 1e-5 board units; tested).

Batching
--------
All episodes of one snapshot — and all snapshots of one learner chain — roll out together through
:func:`physics.reset_pairs` / :func:`physics.step_pairs`: one policy evaluation per step on the
whole ``(P, E, 6)`` batch (P snapshots × E episodes) and one ``teacher.act`` on ``(P·E, 6)``.
Episodes of different lengths are grouped by length. The result is exactly what stepping
``conbots/Learner-v0`` one episode at a time gives with ``reset(seed=episode seed,
options={"target": episode})`` (tested).

Common random numbers
---------------------
Episode e of task k gets the seed :func:`episode_seed` (evaluation seed, k, e); its visual noise is
drawn from that seed exactly as the environment draws it at reset
(:func:`conbots_cli.board.envs.draw_episode`). Every snapshot, unit and condition therefore plays the
same episodes through the same noise, so differences between them are not noise-draw luck.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
from collections import defaultdict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from conbots_cli.board import physics
from conbots_cli.tasks import plugins
from conbots_cli.runtime import runs
from conbots_cli.learners import snapshots
from conbots_cli.board.config import NoiseConfig
from conbots_cli.runtime.config import StrictModel
from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.io import atomic_path, write_json_atomic

FloatArray = NDArray[np.float64]
Coupling = Literal["teacher", "none"]
COUPLINGS: tuple[str, ...] = ("teacher", "none")
SETTINGS_FILE = "settings.json"
EPISODES_FILE = "episodes.npz"
_POLICY_LAYER = re.compile(r"^mlp_extractor\.policy_net\.(\d+)\.weight$")
ArrayLikeObs = Any
"""Observations: an array-like of shape ``(P, n, 6)``, ``(n, 6)`` or ``(6,)``."""


class EvaluationSettings(StrictModel):
    """One evaluation of a run: a task under a coupling, its episodes and the learner's noise."""

    task: str
    plugin: str
    coupling: Coupling = "teacher"
    episodes: int = Field(ge=1)
    noise: NoiseConfig
    seed: int = Field(0, ge=0, description="evaluation seed: the episode set and its noise")

    def digest(self) -> str:
        """SHA-256 of the settings' canonical JSON (recorded in every result part)."""
        text = json.dumps(self.model_dump(mode="json"), sort_keys=True)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


# --------------------------------------------------------------------------------------------
# Episodes


def task_code(name: str) -> int:
    """A stable 32-bit number for a task name (first 4 bytes of its SHA-256)."""
    return int.from_bytes(hashlib.sha256(name.encode("utf-8")).digest()[:4], "little")


def episode_seed(evaluation_seed: int, task: str, index: int) -> int:
    """The seed of evaluation episode ``index`` of ``task``: shared by every snapshot and condition."""
    sequence = np.random.SeedSequence(int(evaluation_seed), spawn_key=(task_code(task), int(index)))
    return int(sequence.generate_state(1, np.uint32)[0])


@dataclass(frozen=True)
class EvaluationSet:
    """The episodes of one evaluation: target rows and noise offsets, each ``(T_e, 2)``, and seeds."""

    episodes: list[FloatArray]
    offsets: list[FloatArray]
    seeds: list[int]


def evaluation_set(task: plugins.Task, settings: EvaluationSettings, offset: str | float) -> EvaluationSet:
    """The task's evaluation episodes and, per episode, its noise drawn from :func:`episode_seed`
    in the environment's reset order (:func:`conbots_cli.board.envs.draw_episode`)."""
    from conbots_cli.board.envs import draw_episode

    targets = task.episodes("evaluate", settings.episodes, settings.seed, {"offset": offset})
    episodes, offsets, seeds = [], [], []
    for index, target in enumerate(targets):
        seed = episode_seed(settings.seed, task.name, index)
        episode, noise = draw_episode(
            np.random.default_rng(seed), task, offset, settings.noise.kind, settings.noise.effective_level, target=target
        )
        episodes.append(episode)
        offsets.append(noise)
        seeds.append(seed)
    return EvaluationSet(episodes, offsets, seeds)


# --------------------------------------------------------------------------------------------
# The deterministic policy


class MeanPolicy:
    """P stacked deterministic actors of SB3 ``MlpPolicy`` snapshots (module docstring).

    Layers ``weights[i]`` ``(P, out, in)`` and ``biases[i]`` ``(P, out)`` (torch's orientation),
    tanh between layers, no activation after the last (the action mean). :meth:`act` maps
    observations ``(P, n, 6)`` to actions ``(P, n, 2)`` in board units per step.
    """

    def __init__(self, weights: Sequence[np.ndarray], biases: Sequence[np.ndarray]) -> None:
        if not weights or len(weights) != len(biases):
            raise ValueError("MeanPolicy: expected as many bias vectors as weight matrices (at least one)")
        self.weights = [np.asarray(w, dtype=np.float64) for w in weights]
        self.biases = [np.asarray(b, dtype=np.float64) for b in biases]
        count = self.weights[0].shape[0]
        width = 6
        for index, (w, b) in enumerate(zip(self.weights, self.biases)):
            if w.ndim != 3 or w.shape[0] != count or w.shape[2] != width or b.shape != (count, w.shape[1]):
                raise ValueError(f"MeanPolicy layer {index}: weight {w.shape}, bias {b.shape} do not chain")
            width = w.shape[1]
        if width != 2:
            raise ValueError(f"MeanPolicy: the last layer gives {width} numbers, expected 2 (an action)")
        # (P, in, out) copies so that the forward pass is x @ W + b
        self._w = [np.ascontiguousarray(w.transpose(0, 2, 1)) for w in self.weights]
        self._b = [b[:, None, :] for b in self.biases]

    @property
    def count(self) -> int:
        """P, the number of stacked policies."""
        return self.weights[0].shape[0]

    @classmethod
    def from_state_dicts(cls, states: Sequence[Mapping[str, np.ndarray]]) -> MeanPolicy:
        """Stack the actors of SB3 ``ActorCriticPolicy`` state dicts (``mlp_extractor.policy_net.
        <i>.weight/bias`` in order, then ``action_net.weight/bias``); ``ValueError`` naming a
        missing tensor."""
        if not states:
            raise ValueError("MeanPolicy: no policies given")
        layer_names: list[str] | None = None
        weights: list[list[np.ndarray]] = []
        biases: list[list[np.ndarray]] = []
        for state in states:
            hidden = sorted((int(m.group(1)), key[: -len(".weight")]) for key in state if (m := _POLICY_LAYER.match(key)))
            names = [name for _, name in hidden] + ["action_net"]
            if layer_names is None:
                layer_names = names
                weights = [[] for _ in names]
                biases = [[] for _ in names]
            elif names != layer_names:
                raise ValueError("MeanPolicy: the snapshots have different policy networks")
            for index, name in enumerate(names):
                for kind, store in (("weight", weights), ("bias", biases)):
                    key = f"{name}.{kind}"
                    if key not in state:
                        raise ValueError(f"policy tensor {key!r} is missing")
                    store[index].append(np.asarray(state[key]))
        return cls([np.stack(layer) for layer in weights], [np.stack(layer) for layer in biases])

    def act(self, observations: ArrayLikeObs) -> FloatArray:
        """Deterministic actions for observations ``(P, n, 6)`` → ``(P, n, 2)`` (float64 holding
        float32 values, within [−2, 2]). With P = 1, ``(n, 6)`` → ``(n, 2)`` and ``(6,)`` → ``(2,)``
        are accepted too."""
        x = np.asarray(observations, dtype=np.float64)
        shape = x.shape
        if x.ndim == 1:
            x = x[None, None, :]
        elif x.ndim == 2:
            x = x[None, :, :]
        if x.ndim != 3 or x.shape[0] != self.count or x.shape[2] != 6:
            raise ValueError(f"observations of shape {shape}: expected ({self.count}, n, 6)")
        last = len(self._w) - 1
        for index, (w, b) in enumerate(zip(self._w, self._b)):
            x = np.matmul(x, w) + b
            if index < last:
                x = np.tanh(x)
        actions = physics.clip_actions(x.astype(np.float32).astype(np.float64))
        if len(shape) == 1:
            return actions[0, 0]
        if len(shape) == 2:
            return actions[0]
        return actions

    def __call__(self, observation: ArrayLikeObs) -> FloatArray:
        return self.act(observation)



# --------------------------------------------------------------------------------------------
# Batched rollouts


def rollout(
    policy: MeanPolicy,
    teacher: Any,
    episodes: FloatArray,
    offsets: FloatArray,
    *,
    stiffness: physics.Stiffness,
    connected: bool,
    step_scale: float = 1.0,
) -> FloatArray:
    """The learners' paths ``(P, E, T, 2)`` for E equal-length episodes ``(E, T, 2)`` seen through
    the noise ``offsets`` ``(E, T, 2)``, every one of the P policies playing every episode.

    Follows the environment step by step (:mod:`conbots_cli.board.envs`): at step t the pair acts on row
    t − 1, the target then moves to row min(t, T − 1). The path is the learner's T positions after
    each step. ``teacher`` is a :class:`~conbots_cli.teachers.policies.BatchTeacher` (or any callable,
    wrapped by :func:`~conbots_cli.teachers.policies.as_batch_teacher`).
    """
    from conbots_cli.teachers.policies import as_batch_teacher

    teacher = as_batch_teacher(teacher)
    episodes = np.asarray(episodes, dtype=np.float64)
    offsets = np.asarray(offsets, dtype=np.float64)
    if episodes.ndim != 3 or episodes.shape[1] < 2 or episodes.shape[2] != 2 or offsets.shape != episodes.shape:
        raise ValueError(f"episodes {episodes.shape} and offsets {offsets.shape}: expected the same (E, T, 2), T >= 2")
    count, length = episodes.shape[0], episodes.shape[1]
    policies = policy.count
    rows = policies * count
    targets = np.broadcast_to(episodes[None], (policies, count, length, 2)).reshape(rows, length, 2)
    noise = np.broadcast_to(offsets[None], (policies, count, length, 2)).reshape(rows, length, 2)
    state = physics.reset_pairs(targets[:, 0], noise[:, 0])
    paths = np.empty((rows, length, 2))
    for step in range(1, length + 1):
        seen = physics.observation(state.teacher, state.learner, state.seen_target)
        true = physics.observation(state.teacher, state.learner, state.target)
        learner_action = policy.act(seen.reshape(policies, count, 6)).reshape(rows, 2)
        teacher_action = teacher.act(true)
        row = min(step, length - 1)
        state = physics.step_pairs(
            state,
            teacher_action,
            learner_action,
            targets[:, row],
            noise[:, row],
            stiffness=stiffness,
            connected=connected,
            step_scale=step_scale,
        ).state
        paths[:, step - 1] = state.learner
    return paths.reshape(policies, count, length, 2)


def rollout_episodes(
    policy: MeanPolicy,
    teacher: Any,
    episodes: Sequence[FloatArray],
    offsets: Sequence[FloatArray],
    **board: Any,
) -> list[FloatArray]:
    """Paths of every policy on episodes of any lengths: one ``(P, T_e, 2)`` array per episode, in
    episode order. Episodes of equal length roll out together (:func:`rollout`); ``board`` is
    ``stiffness``, ``connected`` and ``step_scale``."""
    groups: dict[int, list[int]] = defaultdict(list)
    for index, episode in enumerate(episodes):
        groups[len(episode)].append(index)
    paths: list[FloatArray | None] = [None] * len(episodes)
    for indices in groups.values():
        batch = rollout(
            policy, teacher, np.stack([episodes[i] for i in indices]), np.stack([offsets[i] for i in indices]), **board
        )
        for position, index in enumerate(indices):
            paths[index] = batch[:, position]
    return paths  # type: ignore[return-value]


def sequential_paths(env: Any, policy: Any, episodes: Sequence[FloatArray], seeds: Sequence[int]) -> list[FloatArray]:
    """Reference implementation: step ``env`` (a ``conbots/Learner-v0``) one episode at a time with
    ``reset(seed=seed, options={"target": episode})`` and ``policy(observation (6,)) → action``;
    returns each path ``(T, 2)``. Used by the tests and the benchmark."""
    paths = []
    for episode, seed in zip(episodes, seeds):
        observation, info = env.reset(seed=int(seed), options={"target": episode})
        path = []
        truncated = False
        while not truncated:
            observation, _, terminated, truncated, info = env.step(policy(observation))
            path.append(info["learner"])
            if terminated:
                break
        paths.append(np.asarray(path))
    return paths


# --------------------------------------------------------------------------------------------
# Evaluating a run


@dataclass(frozen=True)
class EvalJob:
    """The evaluations still to do for one (learner, condition) chain; picklable.

    ``work`` holds, per evaluation, its settings (JSON data) and the units to evaluate.
    """

    run_dir: str
    config: dict[str, Any]
    teacher_spec: str
    learner: int
    condition: str
    work: tuple[tuple[dict[str, Any], tuple[int, ...]], ...]


def _write_part(path: Path, data: Mapping[str, np.ndarray]) -> None:
    with atomic_path(path, suffix=".npz") as temporary:
        with open(temporary, "wb") as stream:
            np.savez_compressed(stream, **data)


def read_part(path: Path) -> dict[str, np.ndarray] | None:
    """The arrays of one result part, ``None`` when it is missing or unreadable."""
    try:
        with np.load(path, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
    except (OSError, ValueError, EOFError, KeyError):
        return None


def part_is_current(path: Path, snapshot_sha: str, settings_digest: str) -> bool:
    """Whether the part at ``path`` scores the snapshot with weights ``snapshot_sha`` under the
    settings with ``settings_digest``."""
    data = read_part(path)
    return (
        data is not None
        and str(data.get("snapshot_sha", "")) == snapshot_sha
        and str(data.get("settings_digest", "")) == settings_digest
    )


def evaluate_chain(job: EvalJob, report: runs.Report, should_stop: runs.ShouldStop) -> list[tuple[str, str, int]]:
    """Evaluate one chain's snapshots under each evaluation of ``job.work``; write one part per
    (evaluation, snapshot). Returns (task, coupling, snapshots evaluated) per evaluation done."""
    from conbots_cli.learners.training import LearnerRunConfig, torch_threads
    from conbots_cli.teachers.policies import resolve_teacher

    config = LearnerRunConfig.model_validate(job.config)
    layout = runs.RunLayout(Path(job.run_dir))
    stiffness = config.env.coupling.resolve()
    done = []
    with torch_threads(1):
        teacher = resolve_teacher(job.teacher_spec)
        loaded: dict[int, tuple[dict[str, np.ndarray], dict[str, Any]]] = {}
        for data, units in job.work:
            if should_stop():
                break
            settings = EvaluationSettings.model_validate(data)
            for unit in units:
                if unit not in loaded:
                    loaded[unit] = snapshots.read_policy_tensors(layout.snapshot_stem(job.learner, job.condition, unit))
            try:
                policy = MeanPolicy.from_state_dicts([loaded[unit][0] for unit in units])
            except ValueError as exc:
                raise ConbotsError(f"learner snapshots of {layout.chain_dir(job.learner, job.condition)}: {exc}") from None
            task = plugins.get_task(settings.task)
            episodes = load_episodes(layout.evaluation_dir(settings.task, settings.coupling))
            connected = settings.coupling == "teacher" and job.condition == "connected"
            paths = rollout_episodes(
                policy, teacher, episodes.episodes, episodes.offsets,
                stiffness=stiffness, connected=connected, step_scale=config.env.step_scale,
            )
            digest = settings.digest()
            for position, unit in enumerate(units):
                card = loaded[unit][1]
                similarity = np.empty(len(paths))
                distance = np.empty(len(paths))
                for index, episode_paths in enumerate(paths):
                    score = task.score(episode_paths[position], episodes.episodes[index])
                    similarity[index], distance[index] = score.similarity, score.distance
                points = np.concatenate([episode_paths[position] for episode_paths in paths])
                _write_part(
                    layout.part_path(settings.task, settings.coupling, job.learner, job.condition, unit),
                    {
                        "similarity": similarity,
                        "distance": distance,
                        "lengths": np.asarray([len(episode) for episode in episodes.episodes], dtype=np.int64),
                        "points": points,
                        "steps": np.asarray(int(card.get("steps", 0))),
                        "snapshot_sha": np.asarray(card["weights"]["sha256"]),
                        "settings_digest": np.asarray(digest),
                    },
                )
            report(runs.Event("eval_done", job.learner, job.condition, -1, float(len(units)), settings.task))
            done.append((settings.task, settings.coupling, len(units)))
    return done


def save_episodes(directory: Path, evaluation: EvaluationSet) -> None:
    """Write an evaluation's episodes, noise offsets and seeds to ``directory/episodes.npz``."""
    lengths = np.asarray([len(episode) for episode in evaluation.episodes], dtype=np.int64)
    _write_part(
        directory / EPISODES_FILE,
        {
            "lengths": lengths,
            "targets": np.concatenate(evaluation.episodes),
            "offsets": np.concatenate(evaluation.offsets),
            "seeds": np.asarray(evaluation.seeds, dtype=np.int64),
        },
    )


def load_episodes(directory: Path) -> EvaluationSet:
    """Read back :func:`save_episodes`; :class:`ConbotsError` naming the file when unreadable."""
    path = directory / EPISODES_FILE
    data = read_part(path)
    if data is None or not {"lengths", "targets", "offsets", "seeds"} <= set(data):
        raise ConbotsError(f"{path}: missing or unreadable; rerun conbots evaluate with --force")
    bounds = np.concatenate([[0], np.cumsum(data["lengths"])])
    episodes = [data["targets"][a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    offsets = [data["offsets"][a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    return EvaluationSet(episodes, offsets, [int(seed) for seed in data["seeds"]])


def run_teacher_spec(layout: runs.RunLayout, manifest: Mapping[str, Any], override: str | None) -> str:
    """The teacher to attach: ``override`` (e.g. the run's teacher file after a move) or the
    manifest's spec; its checksum must match the manifest's."""
    from conbots_cli.teachers.policies import teacher_checksum

    recorded = manifest.get("teacher") or {}
    spec = override if override is not None else recorded.get("spec")
    if not spec:
        raise ConbotsError(f"{layout.manifest}: no teacher recorded (field teacher.spec)")
    if spec.strip().lower() != "oracle":
        spec = str(Path(spec).expanduser().resolve())
        if not Path(spec).exists():
            hint = " (recorded in the manifest; pass --teacher PATH if it moved)" if override is None else ""
            raise ConbotsError(f"teacher {spec}: not found{hint}")
    checksum = teacher_checksum(spec)
    if checksum != recorded.get("checksum"):
        raise ConbotsError(
            f"teacher {spec}: checksum {checksum[:12]} differs from the one the run was trained with "
            f"({str(recorded.get('checksum'))[:12]}, {layout.manifest})"
        )
    return spec


def open_evaluation(
    layout: runs.RunLayout, settings: EvaluationSettings, offset: str | float, force: bool
) -> None:
    """Create (or check) the folder of one evaluation: its settings and episodes.

    Settings differing from those recorded raise :class:`ConbotsError` unless ``force``, which
    removes that evaluation's results first.
    """
    directory = layout.evaluation_dir(settings.task, settings.coupling)
    settings_path = directory / SETTINGS_FILE
    if force and directory.exists():
        shutil.rmtree(directory)
    elif settings_path.exists():
        try:
            recorded = json.loads(settings_path.read_text(encoding="utf-8"))
            old = recorded.get("settings", {})
        except (OSError, ValueError, AttributeError):
            raise ConbotsError(f"{settings_path}: unreadable; use --force to redo this evaluation") from None
        differences = runs.config_differences(old, settings.model_dump(mode="json"))
        if differences:
            field_name, a, b = differences[0]
            raise ConbotsError(
                f"{directory} was created with different settings (field {field_name}: {json.dumps(a)} vs {json.dumps(b)}); "
                "use --force to start over"
            )
        if (directory / EPISODES_FILE).exists():
            return
    task = plugins.get_task(settings.task)
    save_episodes(directory, evaluation_set(task, settings, offset))
    write_json_atomic(
        settings_path,
        {
            "settings": settings.model_dump(mode="json"),
            "digest": settings.digest(),
            "distribution": runs.plugin_version(settings.plugin),
            "created": runs.now_iso(),
        },
    )


def evaluation_noise(run_noise: NoiseConfig, kind: str | None, level: float | None) -> NoiseConfig:
    """The learner's noise while evaluated: the run's, or ``kind`` (at ``level``, default the
    kind's default level), or the run's kind at ``level``; the level is always made explicit."""
    from pydantic import ValidationError

    try:
        if kind is not None:
            chosen = NoiseConfig(kind=kind, level=level)  # type: ignore[arg-type]
        elif level is not None:
            chosen = NoiseConfig(kind=run_noise.kind, level=level)
        else:
            chosen = run_noise
    except ValidationError as exc:
        from conbots_cli.runtime.config import describe_validation_error

        raise ConbotsError(f"--eval-noise/--eval-noise-level: {describe_validation_error(exc)}") from None
    return NoiseConfig(kind=chosen.kind, level=chosen.effective_level)


@dataclass
class EvaluateSummary:
    """What ``evaluate_run`` did, and the per-unit means of the evaluations it covered."""

    run_dir: Path
    evaluated: int
    skipped: int
    missing_snapshots: int
    tables: list[Path]
    means: dict[tuple[str, str, str, int], tuple[float, float, int]] = field(default_factory=dict)
    """(task, coupling, condition, unit) → (mean similarity, mean distance, number of learners)."""


def evaluate_run(
    run_dir: str | Path,
    tasks: Sequence[str],
    *,
    coupling: str = "teacher",
    episodes: int | None = None,
    noise: str | None = None,
    noise_level: float | None = None,
    seed: int = 0,
    workers: int = 1,
    force: bool = False,
    teacher: str | None = None,
    on_event: runs.Report | None = None,
    on_plan: Any = None,
) -> EvaluateSummary:
    """Score every snapshot of the run at ``run_dir`` on each of ``tasks`` (see module docstring).

    ``episodes`` defaults to each task's evaluation size; ``noise``/``noise_level`` override the
    run's noise for the learner's view; ``seed`` is the evaluation seed. Finished parts are kept
    and skipped on a rerun; ``force`` redoes the named tasks under ``coupling``. Writes
    ``scores.parquet``, ``scores.csv`` and ``paths/<task>-<coupling>.npz``. ``on_plan(total)`` is
    called with the number of (snapshot, task) evaluations to do.
    """
    from conbots_cli.learners.training import LearnerRunConfig

    if coupling not in COUPLINGS:
        raise ConbotsError(f"--coupling {coupling!r}: expected one of {', '.join(COUPLINGS)}")
    if not tasks:
        raise ConbotsError("no task to evaluate: pass --task NAME (e.g. --task fc --task wesl)")
    if episodes is not None and episodes < 1:
        raise ConbotsError(f"--episodes {episodes}: expected a whole number >= 1")
    layout = runs.RunLayout(Path(run_dir))
    manifest = runs.require_manifest(layout)
    try:
        config = LearnerRunConfig.model_validate(manifest["config"])
    except Exception as exc:  # pydantic's ValidationError: the manifest was edited or is foreign
        raise ConbotsError(f"{layout.manifest}: field config is not a valid learner-run config ({str(exc).splitlines()[0]})") from None
    resolved = [plugins.get_task(name) for name in dict.fromkeys(name.lower() for name in tasks)]
    teacher_spec = run_teacher_spec(layout, manifest, teacher)
    from conbots_cli.teachers.policies import resolve_teacher

    resolve_teacher(teacher_spec)  # a corrupt teacher fails here, before any work starts

    noise_config = evaluation_noise(config.env.noise, noise, noise_level)
    all_settings = [
        EvaluationSettings(
            task=task.name,
            plugin=task.plugin,
            coupling=coupling,  # type: ignore[arg-type]
            episodes=episodes or task.info.evaluation_size,
            noise=noise_config,
            seed=seed,
        )
        for task in resolved
    ]
    for settings in all_settings:
        open_evaluation(layout, settings, config.env.offset, force)

    shas: dict[tuple[int, str, int], str] = {}
    missing = 0
    for learner, condition in runs.iter_chains(config.learners, config.conditions):
        for unit in range(config.first_unit, config.units + 1):
            try:
                card = snapshots.read_card(layout.snapshot_stem(learner, condition, unit))
            except ConbotsError:
                missing += 1
                continue
            shas[learner, condition, unit] = card["weights"]["sha256"]

    jobs, evaluated, skipped = [], 0, 0
    data = manifest["config"]
    for learner, condition in runs.iter_chains(config.learners, config.conditions):
        work = []
        for settings in all_settings:
            digest = settings.digest()
            units = []
            for unit in range(config.first_unit, config.units + 1):
                sha = shas.get((learner, condition, unit))
                if sha is None:
                    continue
                part = layout.part_path(settings.task, settings.coupling, learner, condition, unit)
                if not force and part_is_current(part, sha, digest):
                    skipped += 1
                else:
                    units.append(unit)
            if units:
                work.append((settings.model_dump(mode="json"), tuple(units)))
                evaluated += len(units)
        if work:
            jobs.append(EvalJob(str(layout.root), data, teacher_spec, learner, condition, tuple(work)))
    if on_plan is not None:
        on_plan(evaluated)
    runs.run_jobs(evaluate_chain, jobs, workers, on_event)
    tables, means = assemble_scores(layout, config, manifest)
    return EvaluateSummary(layout.root, evaluated, skipped, missing, tables, means)


# --------------------------------------------------------------------------------------------
# The tidy table


SCORE_COLUMNS: tuple[str, ...] = (
    "learner", "seed", "condition", "modality", "unit", "steps", "task", "episode",
    "similarity", "distance", "coupling", "noise", "noise_level",
)
"""Columns of ``scores.parquet`` / ``scores.csv``, one row per (learner, condition, unit, task,
coupling, episode); ``seed`` is the learner's initialisation seed, ``steps`` the environment steps
it had trained, ``distance`` the raw discrete Fréchet distance (board units, after the task's
alignment), ``noise``/``noise_level`` the learner's view during evaluation."""


def assemble_scores(
    layout: runs.RunLayout, config: Any, manifest: Mapping[str, Any]
) -> tuple[list[Path], dict[tuple[str, str, str, int], tuple[float, float, int]]]:
    """Gather every current part of every evaluation in the run's scope into ``scores.parquet``,
    ``scores.csv`` and one ``paths/<task>-<coupling>.npz`` per evaluation (float64, NaN-padded
    ``paths`` ``(R, T_max, 2)`` with ``learner``, ``condition``, ``unit``, ``episode`` and
    ``lengths`` per row, the ``targets`` ``(E, T_max, 2)`` and ``target_lengths``).
    Returns the files written and the per-unit means."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv
    import pyarrow.parquet as pq

    from conbots_cli.learners.training import derive_seed

    columns: dict[str, list[Any]] = {name: [] for name in SCORE_COLUMNS}
    written: list[Path] = []
    directories = sorted(p for p in layout.evaluations_dir.glob("*") if (p / SETTINGS_FILE).is_file()) if layout.evaluations_dir.is_dir() else []
    for directory in directories:
        try:
            recorded = json.loads((directory / SETTINGS_FILE).read_text(encoding="utf-8"))
            settings = EvaluationSettings.model_validate(recorded["settings"])
        except (OSError, ValueError, KeyError, TypeError):
            raise ConbotsError(f"{directory / SETTINGS_FILE}: unreadable; rerun conbots evaluate with --force") from None
        digest = settings.digest()
        targets = load_episodes(directory)
        rows: dict[str, list[Any]] = {"learner": [], "condition": [], "unit": [], "episode": [], "lengths": [], "paths": []}
        for learner, condition in runs.iter_chains(config.learners, config.conditions):
            chain_seed = derive_seed(config.seed, learner, condition, 0, "init", config.paired_seeds)
            for unit in range(config.first_unit, config.units + 1):
                try:
                    sha = snapshots.read_card(layout.snapshot_stem(learner, condition, unit))["weights"]["sha256"]
                except ConbotsError:
                    continue
                part = read_part(layout.part_path(settings.task, settings.coupling, learner, condition, unit))
                if part is None or str(part["snapshot_sha"]) != sha or str(part["settings_digest"]) != digest:
                    continue
                bounds = np.concatenate([[0], np.cumsum(part["lengths"])])
                for episode in range(len(part["similarity"])):
                    columns["learner"].append(learner)
                    columns["seed"].append(chain_seed)
                    columns["condition"].append(condition)
                    columns["modality"].append(config.modality_label)
                    columns["unit"].append(unit)
                    columns["steps"].append(int(part["steps"]))
                    columns["task"].append(settings.task)
                    columns["episode"].append(episode)
                    columns["similarity"].append(float(part["similarity"][episode]))
                    columns["distance"].append(float(part["distance"][episode]))
                    columns["coupling"].append(settings.coupling)
                    columns["noise"].append(settings.noise.kind)
                    columns["noise_level"].append(float(settings.noise.effective_level))
                    rows["learner"].append(learner)
                    rows["condition"].append(condition)
                    rows["unit"].append(unit)
                    rows["episode"].append(episode)
                    rows["lengths"].append(int(part["lengths"][episode]))
                    rows["paths"].append(part["points"][bounds[episode] : bounds[episode + 1]])
        width = max([len(t) for t in targets.episodes] + rows["lengths"])
        padded = np.full((len(rows["paths"]), width, 2), np.nan)
        for index, path in enumerate(rows["paths"]):
            padded[index, : len(path)] = path
        target_array = np.full((len(targets.episodes), width, 2), np.nan)
        for index, target in enumerate(targets.episodes):
            target_array[index, : len(target)] = target
        destination = layout.paths_dir / f"{settings.task}-{settings.coupling}.npz"
        _write_part(
            destination,
            {
                "learner": np.asarray(rows["learner"], dtype=np.int64),
                "condition": np.asarray(rows["condition"], dtype="<U16"),
                "unit": np.asarray(rows["unit"], dtype=np.int64),
                "episode": np.asarray(rows["episode"], dtype=np.int64),
                "lengths": np.asarray(rows["lengths"], dtype=np.int64),
                "paths": padded,
                "targets": target_array,
                "target_lengths": np.asarray([len(t) for t in targets.episodes], dtype=np.int64),
            },
        )
        written.append(destination)
    types = {
        "learner": pa.int32(), "seed": pa.int64(), "condition": pa.string(), "modality": pa.string(),
        "unit": pa.int32(), "steps": pa.int64(), "task": pa.string(), "episode": pa.int32(),
        "similarity": pa.float64(), "distance": pa.float64(), "coupling": pa.string(),
        "noise": pa.string(), "noise_level": pa.float64(),
    }
    table = pa.table({name: pa.array(columns[name], type=types[name]) for name in SCORE_COLUMNS})
    with atomic_path(layout.scores_parquet, suffix=".parquet") as temporary:
        pq.write_table(table, str(temporary))
    with atomic_path(layout.scores_csv, suffix=".csv") as temporary:
        pa_csv.write_csv(table, str(temporary))
    written[:0] = [layout.scores_parquet, layout.scores_csv]
    return written, unit_means(columns)


def unit_means(columns: Mapping[str, Sequence[Any]]) -> dict[tuple[str, str, str, int], tuple[float, float, int]]:
    """Per (task, coupling, condition, unit): mean similarity and mean distance over all rows, and
    the number of learners they come from."""
    sums: dict[tuple[str, str, str, int], list[Any]] = {}
    for index in range(len(columns["learner"])):
        key = (columns["task"][index], columns["coupling"][index], columns["condition"][index], int(columns["unit"][index]))
        entry = sums.setdefault(key, [0.0, 0.0, 0, set()])
        entry[0] += columns["similarity"][index]
        entry[1] += columns["distance"][index]
        entry[2] += 1
        entry[3].add(columns["learner"][index])
    return {key: (s / n, d / n, len(learners)) for key, (s, d, n, learners) in sorted(sums.items())}


__all__ = [
    "COUPLINGS",
    "EvalJob",
    "EvaluateSummary",
    "EvaluationSet",
    "EvaluationSettings",
    "MeanPolicy",
    "SCORE_COLUMNS",
    "assemble_scores",
    "episode_seed",
    "evaluate_chain",
    "evaluate_run",
    "evaluation_set",
    "load_episodes",
    "open_evaluation",
    "rollout",
    "rollout_episodes",
    "run_teacher_spec",
    "sequential_paths",
    "unit_means",
]
