"""Evaluating a learner run (``conbots evaluate``): every snapshot, every task asked for.

For every snapshot of a run and every task asked for, the learner plays the task's evaluation
episodes (FC 50, WESL 26 by default: ``task.info.evaluation_size``) and every path is scored by the
task's rule (:meth:`conbots_cli.tasks.Task.score`), through the shared loop
:func:`conbots_cli.evaluation.rollout.score_rollouts`. The learner acts by its algorithm's
deterministic batch policy (SB3 A2C: :class:`~conbots_cli.learners.mlp_policy.MeanPolicy`), all
the snapshots of one chain together.

Every snapshot is evaluated in three views by default (:mod:`conbots_cli.evaluation.views`), on
the same episodes and noise draws: **skill-alone** (no spring for any learner, the teacher not in
the learner's observation: :func:`conbots_cli.board.observation.learner_observation`; the primary
view), **with-demonstration** (no spring, the teacher moves and is seen: the paper's alone
condition) and **under-guidance** (the board the learner was trained on, the run's teacher attached
*as in training*: the spring acts on connected learners; alone learners have no forces but still
see the teacher move). For an alone learner with-demonstration and under-guidance are the same
computation, done once and stored under both. ``views`` picks some of them; the deprecated
``coupling``/``retention`` spellings still work (:func:`conbots_cli.evaluation.views.legacy_views`).
The teacher's path is stored beside each learner's. The learner sees the noisy target as in
training (the run's noise unless overridden); the teacher sees the true target. Each evaluation
also gets its reference lines (:mod:`conbots_cli.evaluation.references`).

Every snapshot plays the same episodes through the same noise
(:mod:`conbots_cli.evaluation.episodes`); results are one part per (evaluation, snapshot)
(:mod:`conbots_cli.evaluation.parts`), kept and skipped on a rerun, then gathered into the score
table (:mod:`conbots_cli.evaluation.scores`).
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from conbots_cli.conditions.registry import get_condition
from conbots_cli.conditions.rows import ConditionRows
from conbots_cli.errors import ConbotsError
from conbots_cli.evaluation.episodes import (
    EPISODES_FILE,
    EvaluationSettings,
    evaluation_noise,
    evaluation_set,
    load_episodes,
    save_episodes,
)
from conbots_cli.evaluation.parts import part_is_current, read_part, write_part
from conbots_cli.evaluation.references import ensure_references
from conbots_cli.evaluation.rollout import score_rollouts
from conbots_cli.evaluation.scores import SETTINGS_FILE, assemble_scores
from conbots_cli.evaluation.views import legacy_views, parse_views
from conbots_cli.learners import snapshots
from conbots_cli.learners.chains import guidance_rows, iter_chains
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.protocol import LearnerState
from conbots_cli.learners.seeds import torch_threads
from conbots_cli.runtime import runs
from conbots_cli.runtime.executors import Executor, run_ordered
from conbots_cli.runtime.io import write_json_atomic
from conbots_cli.runtime.versions import entry_point_version
from conbots_cli.tasks import ENTRY_POINT_GROUP, get_task
from conbots_cli.teachers import resolve_teacher, teacher_checksum
from conbots_cli.teachers.torch_threads import blas_threads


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


GROUP_CHAINS = 64
"""Most chains whose snapshots roll out in one batch (:func:`group_jobs`)."""


@dataclass(frozen=True)
class EvalGroup:
    """Chains of one condition with the same evaluations to do, evaluated together: per
    evaluation, every snapshot still to score of every chain rolls out in one batch; picklable."""

    jobs: tuple[EvalJob, ...]


def group_jobs(jobs: Sequence[EvalJob], workers: int, largest: int = GROUP_CHAINS) -> list[EvalGroup]:
    """``jobs`` in groups of one condition and the same evaluations (in the order of ``jobs``):
    each such kind split into ``workers`` groups or more (when it has that many chains; the
    conditions' costs differ, so every worker gets a share of each), of at most ``largest`` chains.
    A snapshot's numbers do not depend on its group: the batch policy and the board are
    batch-invariant (``docs/learners.md``, "Evaluation"; tested)."""
    kinds: dict[tuple[Any, ...], list[EvalJob]] = {}
    for job in jobs:
        key = (job.run_dir, job.teacher_spec, job.condition, tuple(json.dumps(data, sort_keys=True) for data, _ in job.work))
        kinds.setdefault(key, []).append(job)
    groups = []
    for members in kinds.values():
        size = max(1, min(int(largest), -(-len(members) // max(1, int(workers)))))
        groups += [EvalGroup(tuple(members[start:start + size])) for start in range(0, len(members), size)]
    return groups


def evaluate_chain(job: EvalJob, report: runs.Report, should_stop: runs.ShouldStop) -> list[tuple[str, str, int]]:
    """Evaluate one chain (:func:`evaluate_group` of a group of one)."""
    return evaluate_group(EvalGroup((job,)), report, should_stop)


def evaluate_group(group: EvalGroup, report: runs.Report, should_stop: runs.ShouldStop) -> list[tuple[str, str, int]]:
    """Evaluate the snapshots of ``group``'s chains under each evaluation of their ``work``; write
    one part per (evaluation, snapshot). Returns (task, evaluation key, snapshots evaluated) per
    chain and evaluation done.

    Evaluations whose rollouts are the same computation share them: an alone learner has no spring
    in either coupling, so its guided and retention (teacher visible) parts are one rollout, written
    twice (:func:`rollout_key`), also when the other coupling was evaluated by an earlier call
    (:func:`stored_twin`).
    """
    first = group.jobs[0]
    config = LearnerRunConfig.model_validate(first.config)
    layout = runs.RunLayout(Path(first.run_dir))
    stiffness = config.env.coupling.resolve()
    done = []
    shared: dict[int, dict[tuple[Any, ...], dict[int, dict[str, np.ndarray]]]] = {job.learner: {} for job in group.jobs}
    with torch_threads(1), blas_threads(1):
        teacher = resolve_teacher(first.teacher_spec)
        loaded: dict[tuple[int, int], LearnerState] = {}
        for index, (data, _) in enumerate(first.work):
            if should_stop():
                break
            settings = EvaluationSettings.model_validate(data)
            connected = spring_acts(config, first.condition, settings.coupling)
            key = rollout_key(settings, connected)
            todo: dict[tuple[int, int], LearnerState] = {}
            for job in group.jobs:
                results = shared[job.learner].setdefault(key, {})
                for unit in job.work[index][1]:
                    if unit not in results:
                        twin = stored_twin(layout, job, settings, connected, unit, config)
                        if twin is not None:
                            results[unit] = twin
                    if unit not in results:
                        if (job.learner, unit) not in loaded:
                            loaded[job.learner, unit] = snapshots.load_state(layout.snapshot_stem(job.learner, job.condition, unit))
                        todo[job.learner, unit] = loaded[job.learner, unit]
            if todo:
                for (learner, unit), arrays in _rollout_units(config, layout, first.condition, settings, teacher, stiffness,
                                                              connected, todo).items():
                    shared[learner][key][unit] = arrays
            digest = settings.digest()
            for job in group.jobs:
                units = job.work[index][1]
                for unit in units:
                    write_part(
                        layout.part_path(settings.task, settings.key, job.learner, job.condition, unit),
                        {**shared[job.learner][key][unit], "settings_digest": np.asarray(digest)},
                    )
                report(runs.Event("eval_done", job.learner, job.condition, -1, float(len(units)), settings.task))
                done.append((settings.task, settings.key, len(units)))
    return done


def stored_twin(
    layout: runs.RunLayout, job: EvalJob, settings: EvaluationSettings, connected: bool, unit: int,
    config: LearnerRunConfig | None = None,
) -> dict[str, np.ndarray] | None:
    """The arrays of a current part of the *other* coupling that is the same computation (an alone
    learner, teacher visible, evaluated earlier with the other ``--coupling``), without its
    ``settings_digest``; ``None`` when there is none. ``config``: the job's, when already validated."""
    if settings.teacher_view != "visible":
        return None
    twin = settings.model_copy(update={"coupling": "none" if settings.coupling == "teacher" else "teacher"})
    path = layout.part_path(twin.task, twin.key, job.learner, job.condition, unit)
    if not path.is_file():  # nothing stored: no need to ask the condition or read the card
        return None
    if spring_acts(config or LearnerRunConfig.model_validate(job.config), job.condition, twin.coupling) != connected:
        return None
    data = read_part(path)
    if data is None:
        return None
    try:
        sha = snapshots.read_card(layout.snapshot_stem(job.learner, job.condition, unit))["weights"]["sha256"]
    except ConbotsError:
        return None
    if (data is None or "teacher_points" not in data or str(data.get("snapshot_sha", "")) != sha
            or str(data.get("settings_digest", "")) != twin.digest()):
        return None
    data.pop("settings_digest")
    return data


def spring_acts(config: LearnerRunConfig, condition: str, coupling: str) -> bool:
    """Whether the evaluation ``coupling`` of a ``condition`` learner is a guided rollout: coupling
    ``teacher`` (under guidance, as trained) of a condition that guides at all. A static condition
    that never has a spring and always shows the teacher (the paper's ``alone``) is not: its
    under-guidance rollout is its with-demonstration one. Remembered per config, condition and
    coupling (asking the condition registry builds its plugin manager)."""
    if coupling != "teacher":
        return False
    key = (config.model_dump_json(), condition)
    if key not in _SPRING_ACTS:
        _SPRING_ACTS[key] = _guides(config, condition)
    return _SPRING_ACTS[key]


_SPRING_ACTS: dict[tuple[str, str], bool] = {}


def _guides(config: LearnerRunConfig, condition: str) -> bool:
    """Whether ``condition`` ever puts a spring on, or hides the teacher from, its learners."""
    condition_object = get_condition(condition)
    if not getattr(condition_object, "static", False):
        return True
    rows = guidance_rows(config, [condition] * (config.units + 1), list(range(config.units + 1)))
    zeros = np.zeros((rows.count, 2))
    decided = rows(np.zeros(rows.count, dtype=np.int64), zeros, zeros, zeros, zeros)
    return bool((decided.stiffness != 0).any() or not decided.teacher_visible.all())


def rollout_key(settings: EvaluationSettings, connected: bool) -> tuple[Any, ...]:
    """What a snapshot's rollout depends on besides its weights: the settings without the coupling,
    and whether the spring acts. Equal keys are one computation."""
    data = settings.model_dump(mode="json")
    data.pop("coupling")
    return (json.dumps(data, sort_keys=True), connected)


def _rollout_units(
    config: LearnerRunConfig, layout: runs.RunLayout, condition: str, settings: EvaluationSettings, teacher: Any,
    stiffness: Any, connected: bool, states: Mapping[tuple[int, int], LearnerState],
) -> dict[tuple[int, int], dict[str, np.ndarray]]:
    """Roll the ``condition`` snapshots ``states`` (by learner and unit) out together on the
    evaluation's episodes; per (learner, unit), the arrays of its part (all but ``settings_digest``)."""
    keys = list(states)
    try:
        policy = config.algorithm.batch_policy([states[key].tensors for key in keys])
    except ValueError as exc:
        chains = sorted({layout.chain_dir(learner, condition) for learner, _ in keys})
        raise ConbotsError(f"learner snapshots of {', '.join(map(str, chains))}: {exc}") from None
    task = get_task(settings.task)
    episodes = load_episodes(layout.evaluation_dir(settings.task, settings.key))
    units = [unit for _, unit in keys]

    def condition_rows(count: int) -> ConditionRows:
        """The condition's guidance at each snapshot's unit, as trained (policy-major rows)."""
        return guidance_rows(config, [condition] * (len(units) * count), [int(u) for u in np.repeat(units, count)])

    guidance = condition_rows if connected else None
    scored = score_rollouts(
        policy, teacher, task, episodes, stiffness=stiffness, connected=False,
        step_scale=config.env.step_scale, teacher_view=settings.teacher_view, guidance=guidance,
    )
    assert scored.teacher_paths is not None
    lengths = np.asarray([len(episode) for episode in episodes.episodes], dtype=np.int64)
    results = {}
    for position, key in enumerate(keys):
        card = states[key].card
        results[key] = {
            "similarity": scored.similarity[position],
            "distance": scored.distance[position],
            "lengths": lengths,
            "points": np.concatenate([episode_paths[position] for episode_paths in scored.paths]),
            "teacher_points": np.concatenate([episode_paths[position] for episode_paths in scored.teacher_paths]),
            "steps": np.asarray(int(card.get("steps", 0))),
            "snapshot_sha": np.asarray(card["weights"]["sha256"]),
        }
    return results


def run_teacher_spec(layout: runs.RunLayout, manifest: Mapping[str, Any], override: str | None) -> str:
    """The teacher to attach: ``override`` (e.g. the run's teacher file after a move) or the
    manifest's spec; its checksum must match the manifest's."""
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
    directory = layout.evaluation_dir(settings.task, settings.key)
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
    task = get_task(settings.task)
    save_episodes(directory, evaluation_set(task, settings, offset))
    write_json_atomic(
        settings_path,
        {
            "settings": settings.model_dump(mode="json"),
            "digest": settings.digest(),
            "distribution": entry_point_version(ENTRY_POINT_GROUP, settings.plugin),
            "created": runs.now_iso(),
        },
    )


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
    damaged: list[str] = field(default_factory=list)
    """Cards of snapshots that exist but are damaged (skipped; train-learner rewrites them)."""
    medians: dict[tuple[str, str, str, int], tuple[float, float, int]] = field(default_factory=dict)
    """(task, coupling, condition, unit) → (median over learners of the learner's mean similarity,
    the same of the distance, number of learners): what the report's learning-curve tables show."""


def snapshot_checksums(
    layout: runs.RunLayout, config: LearnerRunConfig, damaged: list[str] | None = None, units: Sequence[int] | None = None
) -> tuple[dict[tuple[int, str, int], str], int]:
    """The weights' SHA-256 of every complete snapshot in the run's scope (of ``units`` only, when
    given), by (learner, condition, unit), and how many snapshots of the scope are missing. A snapshot that exists but is damaged
    (unreadable card, weights not matching it) is skipped too, but counted apart: its card's path
    goes into ``damaged`` (:attr:`EvaluateSummary.damaged`), so it is not reported as missing."""
    shas: dict[tuple[int, str, int], str] = {}
    missing = 0
    scope = [u for u in range(config.first_unit, config.units + 1) if units is None or u in units]
    for learner, condition in iter_chains(config.learners, config.conditions):
        for unit in scope:
            stem = layout.snapshot_stem(learner, condition, unit)
            if not snapshots.snapshot_files(stem)[0].exists():
                missing += 1
                continue
            try:
                card = snapshots.read_card(stem)
            except ConbotsError:
                if damaged is not None:
                    damaged.append(str(snapshots.snapshot_files(stem)[0]))
                continue
            shas[learner, condition, unit] = card["weights"]["sha256"]
    return shas, missing


def plan_jobs(
    layout: runs.RunLayout,
    manifest: Mapping[str, Any],
    config: LearnerRunConfig,
    all_settings: Sequence[EvaluationSettings],
    shas: Mapping[tuple[int, str, int], str],
    teacher_spec: str,
    force: bool,
) -> tuple[list[EvalJob], int, int]:
    """One :class:`EvalJob` per chain with snapshots whose part is not current (all of them with
    ``force``); returns the jobs, the snapshot evaluations to do and those skipped."""
    jobs, evaluated, skipped = [], 0, 0
    for learner, condition in iter_chains(config.learners, config.conditions):
        work = []
        for settings in all_settings:
            digest = settings.digest()
            units = []
            for unit in range(config.first_unit, config.units + 1):
                sha = shas.get((learner, condition, unit))
                if sha is None:
                    continue
                part = layout.part_path(settings.task, settings.key, learner, condition, unit)
                if not force and part_is_current(part, sha, digest):
                    skipped += 1
                else:
                    units.append(unit)
            if units:
                work.append((settings.model_dump(mode="json"), tuple(units)))
                evaluated += len(units)
        if work:
            jobs.append(EvalJob(str(layout.root), dict(manifest["config"]), teacher_spec, learner, condition, tuple(work)))
    return jobs, evaluated, skipped


def run_config(layout: runs.RunLayout, manifest: Mapping[str, Any]) -> LearnerRunConfig:
    """The run's config from its manifest; :class:`ConbotsError` when it is not a valid one."""
    try:
        return LearnerRunConfig.model_validate(manifest["config"])
    except Exception as exc:  # pydantic's ValidationError: the manifest was edited or is foreign
        raise ConbotsError(f"{layout.manifest}: field config is not a valid learner-run config ({str(exc).splitlines()[0]})") from None


def evaluate_run(
    run_dir: str | Path,
    tasks: Sequence[str],
    *,
    views: Sequence[str] | None = None,
    coupling: str | None = None,
    retention: str | None = None,
    episodes: int | Mapping[str, int] | None = None,
    noise: str | None = None,
    noise_level: float | None = None,
    seed: int = 0,
    workers: int = 1,
    force: bool = False,
    teacher: str | None = None,
    on_event: runs.Report | None = None,
    on_plan: Any = None,
    executor: Executor | None = None,
    task_options: Mapping[str, Mapping[str, Any]] | None = None,
    units: Sequence[int] | None = None,
) -> EvaluateSummary:
    """Score every snapshot of the run at ``run_dir`` on each of ``tasks`` (see module docstring).

    ``views`` names the evaluation views (``skill-alone``, ``with-demonstration``,
    ``under-guidance``; comma lists allowed; default all three). The deprecated ``coupling``
    (``teacher``, ``none``, ``both``) and ``retention`` (``teacher-visible``, ``teacher-hidden``)
    ask for the views they used to run (:func:`~conbots_cli.evaluation.views.legacy_views`); they
    cannot be combined with ``views``. ``episodes`` defaults to each task's evaluation size;
    ``noise``/``noise_level`` override the run's noise for the learner's view; ``seed`` is the
    evaluation seed. Finished parts are kept and skipped on a rerun; ``force`` redoes the named
    tasks' evaluations. Writes ``scores.parquet``, ``scores.csv``, ``references.csv`` and
    ``paths/<task>-<key>.npz`` (key: :attr:`EvaluationSettings.key`), and each evaluation's
    reference lines (:mod:`conbots_cli.evaluation.references`). ``on_plan(total)`` is called with
    the number of (snapshot, task) evaluations to do. ``task_options`` (per task name) override the
    run's ``env.task_options`` for the evaluation episodes. ``units``: score only the snapshots of
    these game units (default: every snapshot); scores of other units already there are kept.
    """
    if coupling is not None or retention is not None:
        if views:
            raise ConbotsError("--view cannot be combined with the deprecated --coupling/--retention: use --view only")
        chosen = legacy_views(coupling, retention)
    else:
        chosen = parse_views(views)
    if not tasks:
        raise ConbotsError("no task to evaluate: pass --task NAME (e.g. --task fc --task wesl)")
    counts = dict(episodes) if isinstance(episodes, Mapping) else {}
    for count in ([episodes] if isinstance(episodes, int) else counts.values()):
        if count is None or count < 1:
            raise ConbotsError(f"--episodes {count}: expected a whole number >= 1")
    layout = runs.RunLayout(Path(run_dir))
    manifest = runs.require_manifest(layout)
    config = run_config(layout, manifest)
    resolved = [get_task(name) for name in dict.fromkeys(name.lower() for name in tasks)]
    unknown = sorted(set(counts) - {task.name for task in resolved})
    if unknown:
        raise ConbotsError(f"--episodes: given for {', '.join(unknown)}, which is not evaluated here "
                           f"(--task {','.join(task.name for task in resolved)})")
    if units is not None:
        scope = range(config.first_unit, config.units + 1)
        outside = [u for u in units if u not in scope]
        if outside:
            raise ConbotsError(f"units to score {','.join(map(str, units))}: {layout.root} has snapshots of game units "
                               f"{scope.start}..{scope.stop - 1} only, not {','.join(map(str, outside))}")
    teacher_spec = run_teacher_spec(layout, manifest, teacher)
    attached = resolve_teacher(teacher_spec)  # a corrupt teacher fails here, before any work starts

    noise_config = evaluation_noise(config.env.noise, noise, noise_level)
    all_settings = [
        EvaluationSettings(
            task=task.name,
            plugin=task.plugin,
            coupling=view.coupling,  # type: ignore[arg-type]
            teacher_view=view.teacher_view,  # type: ignore[arg-type]
            episodes=(counts.get(task.name) if isinstance(episodes, Mapping) else episodes) or task.info.evaluation_size,
            noise=noise_config,
            seed=seed,
            options={**config.env.task_options.get(task.name, {}), **(task_options or {}).get(task.name, {})},
        )
        for task in resolved
        for view in chosen
    ]
    checksum = str((manifest.get("teacher") or {}).get("checksum", ""))
    for settings in all_settings:
        open_evaluation(layout, settings, config.env.offset, force)
        directory = layout.evaluation_dir(settings.task, settings.key)
        with torch_threads(1), blas_threads(1):
            ensure_references(
                directory, get_task(settings.task), load_episodes(directory), attached, settings, checksum,
                stiffness=config.env.coupling.resolve(), step_scale=config.env.step_scale, offset=config.env.offset,
            )

    damaged: list[str] = []
    shas, missing = snapshot_checksums(layout, config, damaged, units)
    jobs, evaluated, skipped = plan_jobs(layout, manifest, config, all_settings, shas, teacher_spec, force)
    if on_plan is not None:
        on_plan(evaluated)
    groups = group_jobs(jobs, int(getattr(executor, "workers", None) or 1) if executor is not None else workers)
    if executor is not None:
        run_ordered(executor, evaluate_group, groups, on_event)
    else:
        runs.run_jobs(evaluate_group, groups, workers, on_event)
    tables, means, medians = assemble_scores(layout, config, manifest)
    return EvaluateSummary(layout.root, evaluated, skipped, missing, tables, means, damaged, medians)


__all__ = ["EvalGroup", "EvalJob", "EvaluateSummary", "evaluate_chain", "evaluate_group", "group_jobs", "evaluate_run", "open_evaluation", "run_teacher_spec"]
