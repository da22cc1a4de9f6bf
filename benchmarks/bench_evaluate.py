"""Batched evaluation vs the plain loop, on one learner snapshot and 50 FC episodes.

Usage::

    .venv/bin/python benchmarks/bench_evaluate.py [--teacher oracle|PATH] [--episodes 50] [--repeats 5]

The snapshot is a learner trained for one game unit (1500 steps, seed 0, LH, connected, normal
noise 16) with the teacher attached; the teacher defaults to the published HH archive when
``../shared/reference/sax-eaai24/HH_teacher.zip`` exists, else the oracle. Both timings include
drawing nothing: the evaluation episodes and their noise are made once, before timing.

* batched: :func:`conbots_cli.evaluation.rollout.rollout_episodes` — all episodes in one batch, one policy
  evaluation and one ``teacher.act`` per step;
* plain loop: for each episode ``env.reset(seed, options={"target": episode})`` then, per step,
  ``model.predict(obs, deterministic=True)`` and ``env.step`` on ``conbots/Learner-v0``.

Prints the median times, the ratio, the per-episode scoring time, and how many of the plain loop's
paths are bit-identical to the batched ones (SB3's float32 forward pass differs from the evaluator's
by float32 ulps, which can flip a rounding to 2 decimals now and then; see ``docs/learners.md``).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from conbots_cli.board import physics
from conbots_cli.tasks import get_task
from conbots_cli.board.config import NoiseConfig
from conbots_cli.evaluation.episodes import EvaluationSettings, evaluation_set
from conbots_cli.evaluation.rollout import rollout_episodes, sequential_paths
from conbots_cli.learners.a2c import build_model, train_unit
from conbots_cli.learners.chains import make_env
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.mlp_policy import MeanPolicy
from conbots_cli.teachers import resolve_teacher

HH = Path(__file__).resolve().parents[2] / "shared/reference/sax-eaai24/HH_teacher.zip"


class SB3Policy:
    """``model.predict(obs, deterministic=True)`` as a per-observation callable."""

    def __init__(self, model) -> None:
        self.model = model

    def __call__(self, observation):
        return self.model.predict(observation, deterministic=True)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teacher", default=str(HH) if HH.is_file() else "oracle")
    parser.add_argument("--episodes", type=int, default=50)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)

    config = LearnerRunConfig()
    teacher = resolve_teacher(args.teacher)
    env = make_env(config, "connected", teacher)
    model = build_model(config.a2c, env, 0)
    train_unit(model, 1500, 1, 2)
    state = {name: tensor.detach().numpy() for name, tensor in model.policy.state_dict().items()}

    task = get_task("fc")
    settings = EvaluationSettings(task="fc", plugin=task.plugin, episodes=args.episodes, noise=NoiseConfig(kind="normal", level=16.0))
    evaluation = evaluation_set(task, settings, "constant")
    board = dict(stiffness=physics.MODALITIES["LH"], connected=True, step_scale=1.0)

    batched_times, batched_cpu = [], []
    for _ in range(args.repeats):
        started, started_cpu = time.perf_counter(), time.process_time()
        policy = MeanPolicy.from_state_dicts([state])
        batched = rollout_episodes(policy, teacher, evaluation.episodes, evaluation.offsets, **board)
        batched_times.append(time.perf_counter() - started)
        batched_cpu.append(time.process_time() - started_cpu)

    plain_times, plain_cpu = [], []
    plain_env = make_env(config, "connected", teacher)
    for _ in range(max(1, args.repeats // 2)):
        started, started_cpu = time.perf_counter(), time.process_time()
        plain = sequential_paths(plain_env, SB3Policy(model), evaluation.episodes, evaluation.seeds)
        plain_times.append(time.perf_counter() - started)
        plain_cpu.append(time.process_time() - started_cpu)

    task.score(batched[0][0], evaluation.episodes[0])  # numba: load the compiled kernel first
    started = time.perf_counter()
    scores = [task.score(batched[i][0], evaluation.episodes[i]) for i in range(args.episodes)]
    scoring = (time.perf_counter() - started) / args.episodes
    plain_scores = [task.score(plain[i], evaluation.episodes[i]) for i in range(args.episodes)]
    identical = sum(np.array_equal(batched[i][0], plain[i]) for i in range(args.episodes))
    largest = max(float(np.abs(batched[i][0] - plain[i]).max()) for i in range(args.episodes))
    similarity_gap = max(abs(a.similarity - b.similarity) for a, b in zip(scores, plain_scores))

    b, p = statistics.median(batched_times), statistics.median(plain_times)
    print(f"teacher {args.teacher}; {args.episodes} FC episodes x 250 steps, LH connected, normal noise 16")
    print(f"batched rollout   : {b * 1e3:8.1f} ms (median of {len(batched_times)})")
    print(f"plain loop        : {p * 1e3:8.1f} ms (median of {len(plain_times)}; model.predict + env.step per step)")
    print(f"ratio             : {p / b:8.1f}x (CPU time: {statistics.median(plain_cpu) / statistics.median(batched_cpu):.1f}x)")
    print(f"scoring           : {scoring * 1e6:8.1f} us per episode (both ways the same)")
    print(f"with scoring      : {(p + scoring * args.episodes) / (b + scoring * args.episodes):8.1f}x")
    print(f"identical paths   : {identical}/{args.episodes}; largest position difference {largest:.2f}; "
          f"largest similarity difference {similarity_gap:.2e}")


if __name__ == "__main__":
    main()
