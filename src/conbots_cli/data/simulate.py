"""Simulated human teacher–learner pairs: the project's embedded default recordings.

Real recordings of human pairs are not redistributable with the project, so this module writes
*synthetic* recordings in the recording format (:mod:`conbots_cli.data.recording_format`), in board units
(identity calibration), labelled ``synthetic = true``. They let every later stage run on a fresh
machine; they are no substitute for human data.

The model, per trial (30 s, sampled every 0.12 s: 251 samples, i.e. exactly the 250 steps that
``record-import`` resamples to, so the import's interpolation is the identity on this data):

* the target is the follow-the-cursor curve :func:`fc_cursor.fc_target` at formula step
  ``k · target_speed`` (k the sample index) with an offset α drawn uniformly from [0, 10) per
  trial; ``target_speed`` is calibrated so the target moves as fast as in the human recordings
  (≈ 1.2 board units per sample, about 2.4 times the environments' FC pace);
* each subject is a delayed, low-passed proportional tracker (:class:`MotorModel`): it sees the
  target ``reaction_delay`` samples late, wants to close ``gain`` of the perceived error per
  sample (extrapolating the target's last motion by ``anticipation`` samples), adds ``haptic_gain`` times the spring force it feels (active compliance), low-passes
  that intention (``v ← v + smoothing · (v* − v)``), adds motor noise and moves at most
  ``max_speed`` per sample;
* the teacher sees the true target; the learner sees it through normal visual noise (the "noisy
  cursors" of the experiment, :func:`physics.apply_noise` of N(0, ``visual_noise``²) offsets),
  which it averages over time (``perception``), and tracks with its own, worse, motor model;
* the pair is coupled by the modality's spring (:func:`physics.spring_forces`); positions move by
  spring force plus the subject's own motion and are clipped and rounded like the environments'
  (:func:`physics.clip_round_agents`). The subjects' own motion is not clipped to the
  environments' action box: humans move up to ~5 units per sample in the recordings.

Subjects differ: each subject draws multiplicative, log-normal factors (spread
``subject_spread``) on gain, noise and smoothing, kept across both roles. Pairs swap roles between
their two sessions (``<pair>-a``: the pair's first subject teaches; ``<pair>-b``: the second).

Everything is deterministic given the seed: subject traits and each trial's random draws come from
their own :class:`numpy.random.SeedSequence` child keyed by (pair, subject) and (pair, session,
trial), so pair 1's data do not change when more pairs are simulated.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from conbots_cli import __version__
from conbots_cli.board import physics
from conbots_cli.tasks import fc_cursor
from conbots_cli.errors import ConbotsError
from conbots_cli.data.sax import load_archive_expert_dataset, modality_from_name
from conbots_cli.data.board_mapping import Calibration, build_expert_datasets
from conbots_cli.data.recording_format import RecordingTable, write_recording
from conbots_cli.data.trials import split_trials

FloatArray = NDArray[np.float64]

TRIAL_SECONDS = 30.0
SAMPLES_PER_TRIAL = fc_cursor.FC_EPISODE_STEPS + 1
SAMPLE_PERIOD = TRIAL_SECONDS / fc_cursor.FC_EPISODE_STEPS
"""Seconds between samples (0.12 s): 251 samples span exactly 30 s."""
SIMULATION_MODALITIES: tuple[str, ...] = ("HH", "LL", "HL", "LH")


@dataclass(frozen=True)
class MotorModel:
    """How one subject moves its cursor (units: board units and samples of 0.12 s)."""

    reaction_delay: int
    """Samples between the target's position and the subject's perception of it."""
    gain: float
    """Fraction of the perceived error the subject means to close per sample."""
    smoothing: float
    """Low-pass coefficient on the velocity, in (0, 1]; 1 means no smoothing."""
    max_speed: float
    """Largest displacement per sample (board units)."""
    motor_noise: float
    """Standard deviation of the velocity noise per axis (board units per sample)."""
    haptic_gain: float
    """The subject adds this multiple of the spring force it feels to its intended motion."""
    anticipation: float = 0.0
    """Samples by which the subject extrapolates the perceived target along its last motion."""


@dataclass(frozen=True)
class PairModel:
    """Parameters of the simulated pairs (defaults: calibrated against the published archives,
    see ``docs/recordings.md``)."""

    teacher: MotorModel = field(
        default_factory=lambda: MotorModel(
            reaction_delay=1,
            gain=0.57,
            smoothing=0.53,
            max_speed=5.0,
            motor_noise=0.05,
            haptic_gain=5.2,
            anticipation=1.5,
        )
    )
    learner: MotorModel = field(
        default_factory=lambda: MotorModel(
            reaction_delay=1,
            gain=0.7,
            smoothing=0.29,
            max_speed=5.0,
            motor_noise=0.46,
            haptic_gain=8.0,
            anticipation=1.2,
        )
    )
    visual_noise: float = 1.6
    """Standard deviation of the learner's noisy view of the target (board units)."""
    perception: float = 0.8
    """Weight of each fresh noisy view in the learner's running estimate of the target, (0, 1]."""
    target_speed: float = 1.78
    """FC formula steps per sample: the target's pace relative to the environments' FC."""
    subject_spread: float = 0.15
    """Log-normal spread of the per-subject factors on gain, motor noise and smoothing."""
    offset_range: tuple[float, float] = (0.0, 10.0)
    """The FC offset α of each trial is drawn uniformly from this range."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


DEFAULT_MODEL = PairModel()


@dataclass(frozen=True)
class _Trial:
    pair: int
    session: str
    trial: int
    modality: str
    teacher_subject: int
    learner_subject: int


def _subject_name(index: int) -> str:
    return f"sim-{index:03d}"


def _subject_factors(seed: int, pair: int, subject: int, spread: float) -> FloatArray:
    """Multiplicative factors (gain, noise, smoothing) ``(3,)`` of one subject."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(0, pair, subject)))
    return np.exp(rng.normal(0.0, spread, size=3))


def _plan(pairs: int, trials_per_modality: int, seed: int, modalities: tuple[str, ...]) -> list[_Trial]:
    """Which trials exist, in recording order: per pair, session a then b, trials shuffled."""
    plan: list[_Trial] = []
    for pair in range(1, pairs + 1):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(2, pair)))
        first, second = 2 * pair - 1, 2 * pair
        for half, (teacher, learner) in enumerate(((first, second), (second, first))):
            items = [(m, r) for m in modalities for r in range(trials_per_modality) if r % 2 == half]
            if not items:
                continue
            order = rng.permutation(len(items))
            for number, position in enumerate(order, start=1):
                modality, _ = items[position]
                session = f"sim-p{pair:02d}-{'ab'[half]}"
                plan.append(_Trial(pair, session, number, modality, teacher, learner))
    return plan


def _simulate_batch(
    trials: list[_Trial], model: PairModel, seed: int, stiffness: physics.Stiffness
) -> dict[str, FloatArray]:
    """Simulate trials of one modality at once; arrays ``(samples, n, 2)`` in board units.

    Kept in one piece (≈ 60 lines): one vectorised time loop of the simulated pair.
    """
    n = len(trials)
    steps = SAMPLES_PER_TRIAL - 1
    t_model, l_model = model.teacher, model.learner
    # per-trial random draws (each trial its own generator: independent of the batch)
    offsets = np.empty(n)
    teacher_noise = np.empty((steps, n, 2))
    learner_noise = np.empty((steps, n, 2))
    visual = np.empty((SAMPLES_PER_TRIAL, n, 2))
    factors_t = np.empty((n, 3))
    factors_l = np.empty((n, 3))
    for i, trial in enumerate(trials):
        session_index = 0 if trial.session.endswith("-a") else 1
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(1, trial.pair, session_index, trial.trial)))
        offsets[i] = rng.uniform(*model.offset_range)
        teacher_noise[:, i] = rng.normal(0.0, 1.0, size=(steps, 2))
        learner_noise[:, i] = rng.normal(0.0, 1.0, size=(steps, 2))
        visual[:, i] = physics.noise_offsets("normal", model.visual_noise, rng, SAMPLES_PER_TRIAL)
        factors_t[i] = _subject_factors(seed, trial.pair, trial.teacher_subject, model.subject_spread)
        factors_l[i] = _subject_factors(seed, trial.pair, trial.learner_subject, model.subject_spread)

    k = np.arange(SAMPLES_PER_TRIAL)
    target = physics.clip_round_targets(
        fc_cursor.fc_target(k[:, None] * model.target_speed, offsets[None, :]).reshape(-1, 2)
    ).reshape(SAMPLES_PER_TRIAL, n, 2)
    seen = physics.apply_noise(target.reshape(-1, 2), visual.reshape(-1, 2)).reshape(SAMPLES_PER_TRIAL, n, 2)

    def params(base: MotorModel, factors: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        gain = base.gain * factors[:, 0:1]
        noise = base.motor_noise * factors[:, 1:2]
        smoothing = np.clip(base.smoothing * factors[:, 2:3], 0.05, 1.0)
        return gain, noise, smoothing

    t_gain, t_noise, t_smooth = params(t_model, factors_t)
    l_gain, l_noise, l_smooth = params(l_model, factors_l)

    teacher = np.empty((SAMPLES_PER_TRIAL, n, 2))
    learner = np.empty((SAMPLES_PER_TRIAL, n, 2))
    force_t = np.empty((SAMPLES_PER_TRIAL, n, 2))
    force_l = np.empty((SAMPLES_PER_TRIAL, n, 2))
    teacher[0], learner[0] = physics.initial_positions(n)
    v_t = np.zeros((n, 2))
    v_l = np.zeros((n, 2))
    estimate = seen[0].copy()
    for step in range(steps):
        f_t, f_l = physics.spring_forces(teacher[step], learner[step], stiffness)
        force_t[step], force_l[step] = f_t, f_l
        now_t = max(step - t_model.reaction_delay, 0)
        perceived = target[now_t] + t_model.anticipation * (target[now_t] - target[max(now_t - 1, 0)])
        view = seen[max(step - l_model.reaction_delay, 0)]
        previous = estimate
        estimate = estimate + model.perception * (view - estimate)
        predicted = estimate + l_model.anticipation * (estimate - previous)
        want_t = t_gain * (perceived - teacher[step]) + t_model.haptic_gain * f_t
        want_l = l_gain * (predicted - learner[step]) + l_model.haptic_gain * f_l
        v_t = _bound(v_t + t_smooth * (want_t - v_t) + t_noise * teacher_noise[step], t_model.max_speed)
        v_l = _bound(v_l + l_smooth * (want_l - v_l) + l_noise * learner_noise[step], l_model.max_speed)
        teacher[step + 1] = physics.clip_round_agents(teacher[step] + f_t + v_t)
        learner[step + 1] = physics.clip_round_agents(learner[step] + f_l + v_l)
    force_t[-1], force_l[-1] = physics.spring_forces(teacher[-1], learner[-1], stiffness)
    return {"teacher": teacher, "learner": learner, "target": target, "force_teacher": force_t, "force_learner": force_l}


def _bound(velocity: FloatArray, limit: float) -> FloatArray:
    """Scale rows of ``velocity`` ``(n, 2)`` down to a norm of at most ``limit``."""
    norm = np.linalg.norm(velocity, axis=1, keepdims=True)
    return velocity * np.minimum(1.0, limit / np.maximum(norm, 1e-12))


def simulate_recordings(
    pairs: int = 4,
    trials_per_modality: int = 5,
    seed: int = 0,
    model: PairModel = DEFAULT_MODEL,
    modalities: tuple[str, ...] = SIMULATION_MODALITIES,
) -> dict[str, NDArray[Any]]:
    """Simulate ``pairs`` pairs, each doing ``trials_per_modality`` trials per modality.

    Returns the recording's columns (one entry per column name, arrays of ``rows``): the format
    of :mod:`conbots_cli.data.recording_format`, board units, ``synthetic`` true. Each trial has 251 samples
    (30 s at 0.12 s); ``pairs · trials_per_modality · len(modalities)`` trials in all.
    """
    if pairs < 1:
        raise ConbotsError(f"--pairs {pairs}: expected at least 1")
    if trials_per_modality < 1:
        raise ConbotsError(f"--trials-per-modality {trials_per_modality}: expected at least 1")
    unknown = [m for m in modalities if m not in physics.MODALITIES]
    if unknown:
        raise ConbotsError(f"modality {unknown[0]!r}: expected one of {', '.join(physics.MODALITIES)}")
    plan = _plan(pairs, trials_per_modality, seed, tuple(modalities))
    results: dict[int, dict[str, FloatArray]] = {}
    for modality in modalities:
        members = [i for i, trial in enumerate(plan) if trial.modality == modality]
        batch = _simulate_batch([plan[i] for i in members], model, seed, physics.MODALITIES[modality])
        for j, i in enumerate(members):
            results[i] = {name: values[:, j] for name, values in batch.items()}
    s = SAMPLES_PER_TRIAL
    rows = len(plan) * s
    time = np.round(np.arange(s) * SAMPLE_PERIOD, 6)
    columns: dict[str, Any] = {
        "session": np.repeat([t.session for t in plan], s).astype(object),
        "trial": np.repeat([t.trial for t in plan], s).astype(np.int64),
        "time": np.tile(time, len(plan)),
    }
    for name, key in (("teacher", "teacher"), ("learner", "learner"), ("target", "target")):
        stacked = np.concatenate([results[i][key] for i in range(len(plan))])
        columns[f"{name}_x"], columns[f"{name}_y"] = stacked[:, 0], stacked[:, 1]
    for name in ("force_teacher", "force_learner"):
        stacked = np.round(np.concatenate([results[i][name] for i in range(len(plan))]), 6) + 0.0  # no -0
        columns[f"{name}_x"], columns[f"{name}_y"] = stacked[:, 0], stacked[:, 1]
    columns["modality"] = np.repeat([t.modality for t in plan], s).astype(object)
    columns["teacher_subject"] = np.repeat([_subject_name(t.teacher_subject) for t in plan], s).astype(object)
    columns["learner_subject"] = np.repeat([_subject_name(t.learner_subject) for t in plan], s).astype(object)
    columns["synthetic"] = np.ones(rows, dtype=bool)
    return columns


def write_simulated_recording(
    path: str | Path,
    pairs: int = 4,
    trials_per_modality: int = 5,
    seed: int = 0,
    model: PairModel = DEFAULT_MODEL,
) -> dict[str, Any]:
    """Simulate and write a recording (``.csv`` or ``.parquet``); returns a description of it
    (also stored in a Parquet file's schema metadata)."""
    columns = simulate_recordings(pairs, trials_per_modality, seed, model)
    info = {
        "synthetic": True,
        "source": "simulated",
        "generator": f"conbots {__version__} conbots_cli.data.simulate",
        "seed": seed,
        "pairs": pairs,
        "trials_per_modality": trials_per_modality,
        "trials": int(len(columns["time"]) // SAMPLES_PER_TRIAL),
        "rows": int(len(columns["time"])),
        "sample_period_s": SAMPLE_PERIOD,
        "units": "board units (identity calibration)",
        "model": model.to_dict(),
    }
    write_recording(path, columns, metadata={"conbots": json.dumps(info)})
    return info


# --------------------------------------------------------------------------------------------
# Calibration against the published archives

COMPARISON_KEYS: tuple[tuple[str, str], ...] = (
    ("trajectories", "traj."),
    ("trajectory_length_mean", "length"),
    ("teacher_target_distance_mean", "‖Υ−Ψ‖"),
    ("learner_target_distance_mean", "‖Λ−Ψ‖"),
    ("teacher_learner_distance_mean", "‖Υ−Λ‖"),
    ("action_magnitude_mean", "‖a‖ mean"),
    ("action_magnitude_sd", "‖a‖ sd"),
    ("action_magnitude_max", "‖a‖ max"),
    ("action_change_mean", "‖Δa‖ mean"),
)


def simulated_summaries(
    pairs: int = 10,
    trials_per_modality: int = 10,
    seed: int = 0,
    model: PairModel = DEFAULT_MODEL,
    decimals: int = 0,
    drop_still: bool = True,
    modalities: tuple[str, ...] = SIMULATION_MODALITIES,
) -> dict[str, dict[str, float | int]]:
    """Summary statistics (:meth:`ExpertDataset.summary`) of simulated data per modality, after
    the same import as real recordings (identity calibration). The defaults (whole units, still
    steps dropped) reproduce how the published archives' demonstrations were prepared."""
    columns = simulate_recordings(pairs, trials_per_modality, seed, model, modalities)
    table = RecordingTable(Path("<simulated>"), "memory", columns)
    datasets = build_expert_datasets(
        split_trials(table), Calibration.identity(), decimals=decimals, drop_still=drop_still, source="simulated"
    )
    return {modality: dataset.summary() for modality, dataset in datasets.items()}


def archive_summaries(archive_dir: str | Path) -> dict[str, dict[str, float | int]]:
    """Summary statistics of the human demonstrations in ``archive_dir/*_teacher.zip``."""
    archive_dir = Path(archive_dir)
    found = sorted(p for p in archive_dir.glob("*.zip") if modality_from_name(p))
    if not found:
        raise ConbotsError(f"archive folder {archive_dir}: no HH/HL/LH/LL *.zip archives found")
    return {modality_from_name(p) or p.stem: load_archive_expert_dataset(p).summary() for p in found}


def comparison_rows(
    real: Mapping[str, Mapping[str, float | int]],
    simulated: Mapping[str, Mapping[str, float | int]],
) -> list[tuple[str, str, Mapping[str, float | int]]]:
    """Rows ``(data, modality, summary)``: the real modalities first, then the simulated ones."""
    rows: list[tuple[str, str, Mapping[str, float | int]]] = []
    rows += [("real", m, real[m]) for m in sorted(real)]
    rows += [("simulated", m, simulated[m]) for m in sorted(simulated)]
    return rows


def format_comparison(rows: list[tuple[str, str, Mapping[str, float | int]]]) -> str:
    """A Markdown table of :func:`comparison_rows` (distances and actions in board units)."""
    header = "| data | modality | " + " | ".join(label for _, label in COMPARISON_KEYS) + " |"
    rule = "|---|---|" + "---:|" * len(COMPARISON_KEYS)
    lines = [header, rule]
    for data, modality, summary in rows:
        cells = []
        for key, _ in COMPARISON_KEYS:
            value = summary[key]
            cells.append(f"{value:d}" if isinstance(value, int) else f"{value:.2f}")
        lines.append(f"| {data} | {modality} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def with_overrides(model: PairModel, **changes: Any) -> PairModel:
    """A copy of ``model`` with top-level fields or ``teacher__gain``-style nested fields changed."""
    top: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {"teacher": {}, "learner": {}}
    for key, value in changes.items():
        role, _, name = key.partition("__")
        if name:
            if role not in nested:
                raise ConbotsError(f"simulation parameter {key!r}: expected teacher__… or learner__…")
            nested[role][name] = value
        else:
            top[key] = value
    for role, values in nested.items():
        if values:
            top[role] = replace(getattr(model, role), **values)
    return replace(model, **top)
