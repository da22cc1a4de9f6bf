"""Learner candidates compared on the paper's FC protocol: do learners trained alone learn?

Every candidate is a stable-baselines3 algorithm with settings (:data:`CANDIDATES`), trained as the
paper trains its learners — ``conbots/Learner-v0`` (:class:`~conbots_cli.board.envs.LearnerEnv`),
FC, LH, normal noise σ = 16, the paper's reward, game units of 1500 steps — on one core. After
every unit (and before the first: unit 0, the untrained network) the learner's deterministic policy
is scored on the 50 FC evaluation episodes of ``conbots evaluate`` (seed 0, the run's noise) with
the scoring of the FC task, **without the spring** (the retention test; for learners trained alone
it is their training condition). For connected-trained learners the guided score (spring attached,
as trained) is recorded beside it.

Per learner and unit the score is the mean discrete Fréchet distance d_F over the 50 episodes (board
units; lower is better). Per candidate and condition the summary gives the median over learners at
unit 0 and at the last unit, the motionless path's d_F on the same episodes, the per-learner paired
last-vs-unit-0 test (Wilcoxon signed-rank, two-sided) and a one-sample t-test of the per-learner
least-squares slopes of d_F over units 0…U, and the training cost (CPU ms per step, one torch
thread, evaluation excluded).

Usage::

    .venv/bin/python benchmarks/bench_learners.py --algo sac-fast --learners 10 --units 10 \
        --teacher /work/runs/base_quick/teacher/teacher --conditions alone,connected --workers 2 \
        --out results.jsonl

One JSON line per (candidate, condition, learner) is written to ``--out`` (resumable: lines already
there are not recomputed), then one summary line per (candidate, condition) is printed.
``--from-run RUN [--coupling none|teacher]`` computes the same summary from a run trained by
``conbots train-learner`` and scored by ``conbots evaluate`` (its ``scores.csv`` and
``references.csv``), with no training.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

STEPS_PER_UNIT = 1500
SMALL = {"policy_kwargs": {"net_arch": [64, 64]}}
SMALL_FAST = {**SMALL, "batch_size": 64, "learning_starts": 500, "train_freq": 4, "gradient_steps": 1}
CANDIDATES: dict[str, tuple[Any, ...]] = {
    "a2c": ("A2C", {}),
    "a2c-tuned": ("A2C", {"normalize_advantage": True, "use_rms_prop": False, "learning_rate": 3e-4, "n_steps": 32}),
    "ppo": ("PPO", {}),
    "ppo-g0.9": ("PPO", {"gamma": 0.9}),
    "ppo-tuned": ("PPO", {"n_steps": 512, "batch_size": 64, "learning_rate": 3e-4, "policy_kwargs": {"log_std_init": -0.5}}),
    "sac": ("SAC", {}),
    "sac-fast": ("SAC", {"train_freq": 4, "gradient_steps": 1, "gamma": 0.9}),
    "sac-small": ("SAC", {**SMALL, "batch_size": 64, "learning_starts": 500}),
    "sac-small-f4": ("SAC", SMALL_FAST),
    "sac-small-f8": ("SAC", {**SMALL_FAST, "train_freq": 8}),
    "sac-small-f4-g0.9": ("SAC", {**SMALL_FAST, "gamma": 0.9}),
    "sac-small-f4-g0.5": ("SAC", {**SMALL_FAST, "gamma": 0.5}),
    "sac-small-f4-g0": ("SAC", {**SMALL_FAST, "gamma": 0.0}),
    "sac-small-f4-b256-g0.9": ("SAC", {**SMALL_FAST, "batch_size": 256, "gamma": 0.9}),
    # learner-side reward transforms (conbots_cli.learners.reward_transforms; third element)
    "sac-small-f4-g0-clip1": ("SAC", {**SMALL_FAST, "gamma": 0.0}, "clip1"),
    "sac-small-f4-g0.9-clip1": ("SAC", {**SMALL_FAST, "gamma": 0.9}, "clip1"),
    "a2c-g0-clip1": ("A2C", {"gamma": 0.0}, "clip1"),
    "sac-small-f4-g0-inverse": ("SAC", {**SMALL_FAST, "gamma": 0.0}, "inverse"),
    "a2c-g0-inverse": ("A2C", {"gamma": 0.0}, "inverse"),
    "sac-small-f4-g0-negdist": ("SAC", {**SMALL_FAST, "gamma": 0.0}, "negative-distance"),
    "sac-f4-g0-negdist": ("SAC", {"train_freq": 4, "gamma": 0.0}, "negative-distance"),
    "sac-small-f4-g0-a0.01": ("SAC", {**SMALL_FAST, "gamma": 0.0, "ent_coef": "auto_0.01"}),
    "sac-small-f4-g0-negdist-e0.001": ("SAC", {**SMALL_FAST, "gamma": 0.0, "ent_coef": 0.001}, "negative-distance"),
    "sac-greedy": ("SAC", {**SMALL_FAST, "gamma": 0.0, "ent_coef": "auto_0.01"}, "negative-distance"),
    "td3": ("TD3", {}),
    "td3-small-f4": ("TD3", SMALL_FAST),
    "td3-small-f4-g0": ("TD3", {**SMALL_FAST, "gamma": 0.0}),
}
"""Candidate name → (SB3 class, keyword arguments over SB3's defaults[, reward transform]): the
transform is what the learner learns from (the environment's reward stays the paper's):
``negative-distance`` −1/(60 r) (conbots' ``reward_transform``), ``inverse`` −1/r (the same
unscaled), ``clip1`` min(r, 1). ``sac-greedy`` is the registry entry of that name."""


def learned_reward(env: Any, transform: str | None) -> Any:
    """``env`` wrapped so the learner learns from ``transform`` of the paper's reward."""
    import gymnasium as gym

    from conbots_cli.learners.reward_transforms import wrap_env

    if transform is None:
        return env
    if transform == "inverse":
        return gym.wrappers.TransformReward(env, lambda r: -1.0 / max(float(r), 1e-12))
    if transform == "clip1":
        return gym.wrappers.TransformReward(env, lambda r: min(float(r), 1.0))
    return wrap_env(env, transform)


class SB3Policy:
    """A :class:`~conbots_cli.learners.protocol.BatchPolicy` of one SB3 model (deterministic)."""

    count = 1

    def __init__(self, model: Any) -> None:
        self.model = model

    def act(self, observations: np.ndarray) -> np.ndarray:
        """``(1, n, 6)`` observations → ``(1, n, 2)`` actions in board units per step."""
        actions, _ = self.model.predict(np.asarray(observations[0], dtype=np.float32), deterministic=True)
        return np.clip(np.asarray(actions, dtype=np.float64), -2.0, 2.0)[None]


class Motionless:
    """The motionless reference path (zero actions)."""

    count = 1

    def act(self, observations: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(observations)[:-1] + (2,))


def board(teacher_spec: str) -> dict[str, Any]:
    """The pieces every job needs: teacher, FC task, its 50 evaluation episodes, LH stiffness."""
    from conbots_cli.board import physics
    from conbots_cli.board.config import NoiseConfig
    from conbots_cli.evaluation.episodes import EvaluationSettings, evaluation_set
    from conbots_cli.tasks import get_task
    from conbots_cli.teachers import resolve_teacher

    task = get_task("fc")
    settings = EvaluationSettings(task="fc", plugin=task.plugin, episodes=50, noise=NoiseConfig())
    return {
        "teacher": resolve_teacher(teacher_spec), "task": task,
        "episodes": evaluation_set(task, settings, "constant"), "stiffness": physics.resolve_stiffness("LH", None),
    }


def mean_distance(policy: Any, parts: dict[str, Any], connected: bool) -> float:
    """Mean d_F (board units) of ``policy`` over the evaluation episodes."""
    from conbots_cli.evaluation.rollout import score_rollouts

    scored = score_rollouts(policy, parts["teacher"], parts["task"], parts["episodes"],
                            stiffness=parts["stiffness"], connected=connected)
    return float(np.mean(scored.distance))


def train_learner(job: tuple[str, str, str, int, int]) -> dict[str, Any]:
    """Train one learner of ``candidate`` in ``condition`` for ``units`` units; its d_F per unit."""
    import stable_baselines3
    import torch

    from conbots_cli.tasks.environments import learner_env

    candidate, condition, teacher_spec, learner, units = job
    torch.set_num_threads(1)
    parts = board(teacher_spec)
    connected = condition == "connected"
    env = learner_env(task="fc", modality="LH", connected=connected, noise="normal", teacher=parts["teacher"])
    cls_name, kwargs, *transform = CANDIDATES[candidate]
    env = learned_reward(env, transform[0] if transform else None)
    torch.manual_seed(learner)
    model = getattr(stable_baselines3, cls_name)("MlpPolicy", env, seed=learner, device="cpu", verbose=0, **kwargs)
    retention, guided, cpu = [], [], 0.0
    for unit in range(units + 1):
        if unit:
            clock = time.process_time()
            model.learn(STEPS_PER_UNIT, reset_num_timesteps=False)
            cpu += time.process_time() - clock
        retention.append(mean_distance(SB3Policy(model), parts, False))
        guided.append(mean_distance(SB3Policy(model), parts, True) if connected else None)
    return {"candidate": candidate, "condition": condition, "teacher": teacher_spec, "learner": learner,
            "units": units, "retention_dF": retention, "guided_dF": guided,
            "ms_per_step": 1000 * cpu / max(1, units * STEPS_PER_UNIT)}


def summarise(rows: list[dict[str, Any]], motionless: float) -> list[dict[str, Any]]:
    """One summary per (candidate, condition): medians, tests and cost (module docstring)."""
    out = []
    for key in sorted({(r["candidate"], r["condition"]) for r in rows}):
        sel = [r for r in rows if (r["candidate"], r["condition"]) == key]
        d = np.array([r["retention_dF"] for r in sel])  # (learners, units + 1)
        first, last = d[:, 0], d[:, -1]
        slopes = np.array([np.polyfit(np.arange(d.shape[1]), row, 1)[0] for row in d])
        wilcoxon = stats.wilcoxon(last, first).pvalue if len(sel) > 1 and np.any(last != first) else None
        slope_p = stats.ttest_1samp(slopes, 0.0).pvalue if len(sel) > 1 else None
        out.append({
            "candidate": key[0], "condition": key[1], "learners": len(sel), "units": d.shape[1] - 1,
            "median_unit0": float(np.median(first)), "median_last": float(np.median(last)),
            "median_by_unit": np.median(d, axis=0).round(2).tolist(), "motionless": motionless,
            "improved": int(np.sum(last < first)), "wilcoxon_p": wilcoxon,
            "median_slope": float(np.median(slopes)), "slope_t_p": slope_p,
            "learns": bool(np.median(last) < np.median(first) and np.median(last) < motionless
                           and wilcoxon is not None and wilcoxon < 0.05),
            "ms_per_step": float(np.median([r["ms_per_step"] for r in sel])),
        })
    return out


def run_rows(run: Path, coupling: str) -> tuple[list[dict[str, Any]], float]:
    """Rows as :func:`train_learner` gives them, from a ``conbots evaluate``-d run folder: per
    (condition, learner) the mean FC d_F per unit under ``coupling`` (the score table's key, e.g.
    ``none`` = retention, ``teacher`` = guided), and the motionless reference's mean d_F. Only
    chains scored at every unit 0…U (U the highest unit scored) are kept."""
    import csv

    sums: dict[tuple[str, int, int], list[float]] = {}
    with (run / "scores.csv").open(newline="") as handle:
        for row in csv.DictReader(handle):
            if row["task"] == "fc" and row["coupling"] == coupling:
                sums.setdefault((row["condition"], int(row["learner"]), int(row["unit"])), []).append(float(row["distance"]))
    with (run / "references.csv").open(newline="") as handle:
        still = [float(r["distance"]) for r in csv.DictReader(handle)
                 if r["task"] == "fc" and r["coupling"] == coupling and r["reference"] == "motionless"]
    rows = []
    last = max((u for _, _, u in sums), default=0)
    for condition, learner in sorted({(c, l) for c, l, _ in sums}):
        units = sorted(u for c, l, u in sums if (c, l) == (condition, learner))
        if units != list(range(last + 1)):
            continue  # an unfinished chain (training or evaluation still running): left out
        rows.append({"candidate": run.name, "condition": condition, "learner": learner, "units": units[-1],
                     "retention_dF": [float(np.mean(sums[condition, learner, u])) for u in units], "ms_per_step": float("nan")})
    return rows, float(np.mean(still)) if still else float("nan")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--algo", default="sac-fast", help="comma-separated candidates: " + ", ".join(CANDIDATES))
    parser.add_argument("--learners", type=int, default=10)
    parser.add_argument("--units", type=int, default=10)
    parser.add_argument("--teacher", default="oracle")
    parser.add_argument("--conditions", default="alone,connected")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, help="JSON lines of the trained learners (resumable)")
    parser.add_argument("--from-run", type=Path, help="summarise an evaluated conbots run folder instead of training")
    parser.add_argument("--coupling", default="none", help="with --from-run: the score table's coupling key")
    args = parser.parse_args(argv)
    if args.from_run is not None:
        rows, motionless = run_rows(args.from_run, args.coupling)
        for line in summarise(rows, motionless):
            print(json.dumps({**line, "coupling": args.coupling}))
        return
    if args.out is None:
        parser.error("--out is required unless --from-run is given")
    done = [json.loads(line) for line in args.out.read_text().splitlines()] if args.out.exists() else []
    have = {(r["candidate"], r["condition"], r["teacher"], r["learner"], r["units"]) for r in done}
    jobs = [(c, cond, args.teacher, i, args.units) for c in args.algo.split(",") for cond in args.conditions.split(",")
            for i in range(args.learners) if (c, cond, args.teacher, i, args.units) not in have]
    with multiprocessing.get_context("spawn").Pool(args.workers) as pool, args.out.open("a") as handle:
        for row in pool.imap_unordered(train_learner, jobs):
            handle.write(json.dumps(row) + "\n")
            handle.flush()
            print(row["candidate"], row["condition"], row["learner"], [round(x, 1) for x in row["retention_dF"]], flush=True)
    rows = [json.loads(line) for line in args.out.read_text().splitlines()]
    rows = [r for r in rows if r["teacher"] == args.teacher and r["units"] == args.units]
    motionless = mean_distance(Motionless(), board(args.teacher), False)
    for line in summarise(rows, motionless):
        print(json.dumps(line))


if __name__ == "__main__":
    main(sys.argv[1:])
