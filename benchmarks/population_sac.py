"""Batched SAC vs stable-baselines3's SAC one by one: cost per learner-step, and stacked
``baddbmm`` vs ``torch.func.vmap`` for the critic update.

Usage::

    .venv/bin/python benchmarks/population_sac.py [--learners 20] [--steps 1500] [--sb3-learners 2]
        [--config sac --config sac-fast --config sac-64 --config sac-greedy]   # default: all four
    .venv/bin/python benchmarks/population_sac.py --vmap   # only the baddbmm vs vmap comparison

For each configuration — ``sac`` (SB3's defaults: 256-256, batch 256, one gradient step per
step), ``sac-fast`` and ``sac-greedy`` (the named entries' defaults; ``sac-greedy`` is the
recommended learner) and ``sac-64`` (SB3's defaults with 64-64 networks and batches of 64) — trains a game unit of ``--steps`` steps (LH, FC, normal noise 16,
oracle teacher unless ``--teacher``, one torch thread, seeds as ``conbots train-learner --seed 0``
derives them, half connected and half alone) twice, after an untimed first unit of
``learning_starts`` steps (the random warm-up, no gradient step), so the timed unit is SAC's steady
state as in every unit of a run but the first: ``--sb3-learners`` learners through SB3 one
after the other (SB3's cost per learner-step does not depend on how many run one by one, so a few
stand for 20), and all ``--learners`` learners in one :class:`BatchedSAC` population on one
:class:`~conbots_cli.board.population.PopulationBoard`. Prints CPU and wall time per
learner-step of each and the largest weight difference between the SB3 and the batched learners
they share (float rounding only: both draw the same random numbers).

``benchmarks/bench_population.py`` imports :func:`bench_sac` for its SAC half; its return value is
the recommended configuration's name and CPU speedup.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from conbots_cli.board.population import PopulationBoard
from conbots_cli.learners.chains import make_env
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.population.sac import BatchedSAC
from conbots_cli.learners.recommended import SAC_FAST, SAC_GREEDY
from conbots_cli.learners.sac import SAC_ALGORITHM, SACConfig
from conbots_cli.learners.seeds import derive_seed
from conbots_cli.tasks.environments import task_episodes
from conbots_cli.teachers import resolve_teacher

CONFIGS: dict[str, SACConfig] = {
    "sac": SACConfig(),
    SAC_FAST.name: SAC_FAST.hyperparameters(),  # type: ignore[dict-item]
    "sac-64": SACConfig(net_arch=[64, 64], batch_size=64),
    SAC_GREEDY.name: SAC_GREEDY.hyperparameters(),  # type: ignore[dict-item]
}
RECOMMENDED = SAC_GREEDY.name
"""The recommended learner (``learners/recommended.py``, the quick preset's): its speedup is
:func:`bench_sac`'s result."""


def chains(learners: int) -> list[tuple[int, str]]:
    """``learners`` (learner, condition) chains: learner i // 2, connected for even i."""
    return [(index // 2, "connected" if index % 2 == 0 else "alone") for index in range(learners)]


def seed_of(chain: tuple[int, str], purpose: str, unit: int) -> int:
    return derive_seed(0, chain[0], chain[1], unit, purpose)


def run_sb3(params: SACConfig, teacher: Any, members: Sequence[tuple[int, str]], steps: int) -> tuple[float, float, list[Any]]:
    """CPU and wall seconds of the timed unit (module docstring) of each member through SB3, one
    after the other, and the states."""
    config = LearnerRunConfig(steps_per_unit=steps)
    cpu = wall = 0.0
    states = []
    for chain in members:
        learner = SAC_ALGORITHM.build(make_env(config, chain[1], teacher), params, seed_of(chain, "init", 0))
        learner.train_unit(params.learning_starts, seed_of(chain, "torch", 1), seed_of(chain, "env", 1))
        started, started_cpu = time.perf_counter(), time.process_time()
        learner.train_unit(steps, seed_of(chain, "torch", 2), seed_of(chain, "env", 2))
        wall += time.perf_counter() - started
        cpu += time.process_time() - started_cpu
        states.append(learner.state())
    return cpu, wall, states


def run_batched(params: SACConfig, teacher: Any, members: Sequence[tuple[int, str]], steps: int) -> tuple[float, float, BatchedSAC]:
    """CPU and wall seconds of the timed unit of all members in one batched population."""
    population = BatchedSAC(params, [seed_of(chain, "init", 0) for chain in members])
    board = PopulationBoard(
        connected=[chain[1] == "connected" for chain in members],
        episode_source=task_episodes("fc", "constant"),
        teacher=teacher,
        modality="LH",
    )

    def unit(steps: int, number: int) -> None:
        population.train_unit(board, steps, [seed_of(c, "torch", number) for c in members], [seed_of(c, "env", number) for c in members])

    unit(params.learning_starts, 1)
    started, started_cpu = time.perf_counter(), time.process_time()
    unit(steps, 2)
    return time.process_time() - started_cpu, time.perf_counter() - started, population


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def bench_sac(learners: int = 20, steps: int = 1500, teacher: str = "oracle", sb3_learners: int = 2, configs: Sequence[str] | None = None) -> tuple[str, float]:
    """Print one block per configuration (module docstring); return ``(RECOMMENDED, its CPU speedup)``
    (the last measured configuration's when the recommended one is not among ``configs``)."""
    torch.set_num_threads(1)
    policy = resolve_teacher(teacher)
    members = chains(learners)
    names = list(configs or CONFIGS)
    run_batched(CONFIGS["sac-64"], policy, members[:2], 120)  # warm-up: imports, first calls
    result = ("", 0.0)
    for name in names:
        params = CONFIGS[name]
        print(f"{name}: net {params.net_arch or [256, 256]}, batch {params.batch_size}, train_freq {params.train_freq}, "
              f"gradient_steps {params.gradient_steps}; load before {load()}", flush=True)
        sb3_cpu, sb3_wall, sb3_states = run_sb3(params, policy, members[:sb3_learners], steps)
        batched_cpu, batched_wall, population = run_batched(params, policy, members, steps)
        sb3_steps, batched_steps = sb3_learners * steps, learners * steps
        largest = max(
            float((state.tensors[key].double() - population.state(index).tensors[key].double()).abs().max())
            for index, state in enumerate(sb3_states)
            for key in state.tensors
            if key.startswith("policy.")
        )
        speedup = (sb3_cpu / sb3_steps) / (batched_cpu / batched_steps)
        print(f"  SB3 one by one ({sb3_learners}): {sb3_cpu / sb3_steps * 1e3:7.3f} ms CPU, {sb3_wall / sb3_steps * 1e3:7.3f} ms wall per learner-step")
        print(f"  batched ({learners})      : {batched_cpu / batched_steps * 1e3:7.3f} ms CPU, {batched_wall / batched_steps * 1e3:7.3f} ms wall per learner-step")
        print(f"  speedup {speedup:.1f}x CPU, {(sb3_wall / sb3_steps) / (batched_wall / batched_steps):.1f}x wall; "
              f"largest weight difference to SB3 after the unit {largest:.1e}; load after {load()}", flush=True)
        if name == RECOMMENDED or not result[0]:
            result = (name, speedup)
    return result


def bench_vmap(learners: int = 20, repeats: int = 20) -> None:
    """The critic update (forward, loss, gradients of both twin critics) of ``learners`` SAC
    learners: stacked ``baddbmm`` (:class:`BatchedSAC`) vs ``torch.func`` (``stack_module_state``
    over SB3's own critic modules, ``vmap`` of ``grad`` of a ``functional_call``)."""
    from torch.func import functional_call, grad, stack_module_state, vmap

    from conbots_cli.learners.population.sac_state import _sb3_policy

    torch.set_num_threads(1)
    for arch, batch in (([64, 64], 64), ([256, 256], 256)):
        params = SACConfig(net_arch=arch, batch_size=batch)
        population = BatchedSAC(params, list(range(learners)))
        critics = [_sb3_policy(params, seed).critic for seed in range(learners)]
        weights, buffers = stack_module_state(critics)
        base = critics[0]
        generator = torch.Generator().manual_seed(0)
        obs = torch.rand(learners, batch, 6, generator=generator)
        actions = torch.rand(learners, batch, 2, generator=generator) * 2 - 1
        target = torch.randn(learners, batch, 1, generator=generator)

        def loss(w: Any, b: Any, o: Any, a: Any, t: Any) -> Any:
            q1, q2 = functional_call(base, (w, b), (o, a))
            return 0.5 * (((q1 - t) ** 2).mean() + ((q2 - t) ** 2).mean())

        vmapped = vmap(grad(loss), in_dims=(0, 0, 0, 0, 0))

        def stacked() -> Any:
            critic = [p.requires_grad_(True) for p in population.critic]
            q = population._critic(critic, obs, actions)
            value = 0.5 * (((q[:, 0] - target) ** 2).mean(dim=(1, 2)) + ((q[:, 1] - target) ** 2).mean(dim=(1, 2)))
            return torch.autograd.grad(value.sum(), critic)

        timings = {}
        for label, call in (("stacked baddbmm", stacked), ("torch.func vmap", lambda: vmapped(weights, buffers, obs, actions, target))):
            call()
            started = time.process_time()
            for _ in range(repeats):
                call()
            timings[label] = (time.process_time() - started) / repeats / learners * 1e6
        print(f"critic update, {learners} learners, net {arch}, batch {batch}: "
              + ", ".join(f"{label} {value:.0f} us CPU per learner" for label, value in timings.items())
              + f"; load {load()}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--learners", type=int, default=20)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--sb3-learners", type=int, default=2)
    parser.add_argument("--teacher", default="oracle")
    parser.add_argument("--config", action="append", choices=sorted(CONFIGS))
    parser.add_argument("--vmap", action="store_true", help="only compare stacked baddbmm with torch.func.vmap")
    args = parser.parse_args()
    print(f"{os.cpu_count()} CPUs, numpy {np.__version__}, torch {torch.__version__}")
    if args.vmap:
        bench_vmap(args.learners)
        return
    name, speedup = bench_sac(args.learners, args.steps, args.teacher, args.sb3_learners, args.config)
    print(f"speedup {name}: {speedup:.1f}x")


if __name__ == "__main__":
    main()
