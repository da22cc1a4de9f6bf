"""The dry run's cost estimate: training and evaluation, each from a cost measured here and now.

Both costs are measured on this machine at this moment (its load included; the load is printed
beside them), in a temporary folder, with the study's first cell's config:

* **training** (:func:`measure_step_cost`): one population of the cell's algorithm and engine, as
  wide as the cell's populations will be, trains one short game unit (after a tiny warm-up unit,
  so the compiled kernels' first-call cost is not counted). Cost = seconds per learner-step; the
  estimate is the grid's learner-steps times it.
* **evaluation** (:func:`measure_evaluation_cost`): ``conbots evaluate`` itself (one process, as a
  study runs it) on two probe runs of the cell's config with the cell's units (each unit a few steps:
  a snapshot's evaluation cost does not depend on how long it trained), one with one chain per
  condition and one with two, on each evaluated task in the study's views: the first probe on
  :data:`PROBE_EPISODES` ``[0]`` and ``[1]`` episodes, the second on ``[1]``, each evaluation in a
  fresh copy. The three timings give, per task and view, a fixed cost (start-up), a cost per
  episode that does not depend on the learners (the episode set, the reference lines: motionless,
  heuristic, the scripted chaser, the teacher's path) and a cost per snapshot-episode (the
  learners' rollouts and their scoring). A cell costs, per task, ``views × (fixed + episodes ×
  (per episode + snapshots × per snapshot-episode))`` (:meth:`EvaluationCost.seconds`).

Both run as ``conbots study`` runs them: cells in parallel on the workers, each evaluation in one
process. The teachers to train come on top (not estimated).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.training import train_run

MEASURE_STEPS = 300
"""Steps of the measured unit (the cost per step of a longer unit is the same: no per-unit setup is counted)."""
PROBE_EPISODES: tuple[int, int] = (2, 12)
"""Evaluation episodes of the measured evaluations (enough apart for the difference to stand above the timing noise)."""
PROBE_STEPS = 2
"""Steps per unit of the evaluation probe's snapshots."""


@dataclass(frozen=True)
class StepCost:
    """The measured cost of one learner-step of a config."""

    seconds_per_step: float
    chains: int
    steps: int
    load: float
    """The one-minute load average while measured."""

    def text(self) -> str:
        return (f"{self.seconds_per_step * 1e6:.1f} µs per learner-step (measured now: a population of {self.chains} "
                f"chains, {self.steps} steps, load {self.load:.1f})")


@dataclass(frozen=True)
class EvaluationCost:
    """The measured cost of ``conbots evaluate`` on one task, in seconds of one process, per view:
    a fixed part, a part per episode (the references) and a part per snapshot × episode."""

    task: str
    seconds_fixed: float
    """Per (cell, view): start-up and everything that depends on neither the episodes nor the learners."""
    seconds_per_episode: float
    """Per episode and view, whatever the learners: the episode set and the reference lines."""
    seconds_per_snapshot_episode: float
    """Per snapshot, episode and view: the learner's rollout and its scoring."""
    snapshots: tuple[int, int]
    """Snapshots of the two probe runs."""
    views: int
    """Views of the probe's evaluations."""
    load: float

    def seconds(self, snapshots: int, episodes: int, views: int) -> float:
        """Estimated seconds to evaluate ``snapshots`` snapshots on ``episodes`` episodes in ``views`` views."""
        return views * (self.seconds_fixed + episodes * (self.seconds_per_episode + snapshots * self.seconds_per_snapshot_episode))

    def text(self) -> str:
        return (f"{self.task}: {self.seconds_per_snapshot_episode * 1e3:.2f} ms per snapshot-episode-view + "
                f"{self.seconds_per_episode * 1e3:.0f} ms per episode-view (references) + {self.seconds_fixed:.1f} s per cell "
                f"and view (measured now: {' and '.join(map(str, self.snapshots))} snapshots, "
                f"{' and '.join(map(str, PROBE_EPISODES))} episodes, {self.views} views, load {self.load:.1f})")


def _probe(config: LearnerRunConfig, learners: int, steps: int, units: int = 1, save_untrained: bool = False) -> LearnerRunConfig:
    data = config.to_data()
    data.update({"learners": learners, "units": units, "steps_per_unit": steps, "save_untrained": save_untrained})
    return LearnerRunConfig.model_validate(data)


def measure_step_cost(config: LearnerRunConfig, chains: int, steps: int = MEASURE_STEPS) -> StepCost:
    """Seconds per learner-step of ``config`` in a population of about ``chains`` chains (module docstring)."""
    learners = max(1, -(-int(chains) // max(1, len(config.conditions))))
    with tempfile.TemporaryDirectory(prefix="conbots-estimate-") as folder:
        train_run(Path(folder) / "warm-up", _probe(config, 1, 10), workers=1)
        probe = _probe(config, learners, steps)
        started = time.perf_counter()
        train_run(Path(folder) / "probe", probe, workers=1)
        seconds = time.perf_counter() - started
    width = learners * len(config.conditions)
    return StepCost(seconds / (width * steps), width, steps, os.getloadavg()[0])


def snapshots_of(config: LearnerRunConfig, units: Sequence[int] | None = None) -> int:
    """Snapshots of a run of ``config`` that ``conbots evaluate`` scores: chains × its units (unit 0
    included when saved), or × those of ``units`` it has (an evaluation with ``--score-units``)."""
    scope = range(config.first_unit, config.units + 1)
    return config.learners * len(config.conditions) * len([u for u in scope if units is None or u in units])


def measure_evaluation_cost(
    config: LearnerRunConfig, tasks: Sequence[str], views: Sequence[str], *, seed: int = 0,
    task_options: Mapping[str, Mapping[str, object]] | None = None,
) -> dict[str, EvaluationCost]:
    """Per task of ``tasks``: the cost of evaluating a run of ``config`` in ``views`` (module docstring)."""
    from conbots_cli.evaluation.run_evaluation import evaluate_run

    options = {k: dict(v) for k, v in (task_options or {}).items()} or None
    probes = [_probe(config, learners, PROBE_STEPS, config.units, config.save_untrained) for learners in (1, 2)]
    few, many = PROBE_EPISODES
    costs: dict[str, EvaluationCost] = {}
    with tempfile.TemporaryDirectory(prefix="conbots-estimate-") as folder:
        trained = [Path(folder) / f"probe-{index}" for index in range(len(probes))]
        for path, probe in zip(trained, probes):
            train_run(path, probe, workers=1)

        def timed(index: int, task: str, episodes: int) -> float:
            copy = Path(folder) / f"{task}-{index}-{episodes}"
            shutil.copytree(trained[index], copy)
            started = time.perf_counter()
            evaluate_run(copy, [task], views=list(views), episodes=episodes, seed=seed, workers=1, task_options=options)
            return (time.perf_counter() - started) / len(views)

        for task in tasks:
            one_few, one_many, two_many = timed(0, task, few), timed(0, task, many), timed(1, task, many)
            small, large = snapshots_of(probes[0]), snapshots_of(probes[1])
            per_snapshot_episode = max(0.0, (two_many - one_many) / (many * (large - small)))
            per_episode = max(0.0, (one_many - one_few) / (many - few) - small * per_snapshot_episode)
            fixed = max(0.0, one_few - few * (per_episode + small * per_snapshot_episode))
            costs[task] = EvaluationCost(task, fixed, per_episode, per_snapshot_episode, (small, large), len(views),
                                         os.getloadavg()[0])
    return costs


def evaluation_seconds(costs: Mapping[str, EvaluationCost], snapshots: int, episodes: Mapping[str, int], views: int) -> float:
    """Seconds of one process to evaluate a run of ``snapshots`` snapshots on every task of
    ``episodes`` (task → its evaluation episodes) in ``views`` views."""
    return sum(costs[task].seconds(snapshots, count, views) for task, count in episodes.items())


def parallel_seconds(seconds: Sequence[float], workers: int) -> float:
    """Wall seconds of independent pieces of work of ``seconds`` each on ``workers`` processes
    (largest first, each to the least busy worker: the executors' queue)."""
    lanes = [0.0] * max(1, int(workers))
    for piece in sorted(seconds, reverse=True):
        lanes[lanes.index(min(lanes))] += piece
    return max(lanes)


__all__ = ["EvaluationCost", "MEASURE_STEPS", "PROBE_EPISODES", "StepCost", "evaluation_seconds", "measure_evaluation_cost",
           "measure_step_cost", "parallel_seconds", "snapshots_of"]
