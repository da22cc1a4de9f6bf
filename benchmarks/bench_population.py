"""Population-batched training vs stable-baselines3 one by one: cost per learner-step.

Usage::

    .venv/bin/python benchmarks/bench_population.py [--learners 20] [--steps 1500] [--teacher oracle|PATH]
        [--no-sac | --sac-config NAME ...]   # SAC half: default the recommended configuration only

Trains the same ``--learners`` learners (half connected, half alone; LH, FC, normal noise 16, one
torch thread, seeds as ``conbots train-learner --seed 0`` derives them) for one game unit of
``--steps`` steps both ways, in this one process: SB3 A2C one learner after the other, then the
batched A2C engine (:mod:`conbots_cli.learners.population.a2c`) with all learners in one
population on one :class:`~conbots_cli.board.population.PopulationBoard` (``--repeats`` times
from the same initial state: the median is reported, SB3's figure being already the mean over the
learners). Prints the CPU and wall time per learner-step of each, the largest difference between the two engines' weights after the
unit, and the machine's load. The SAC half calls the batched SAC's own benchmark function
(``benchmarks/population_sac.py``, ``bench_sac``) for the recommended configuration (``--sac-config``
adds others, e.g. ``sac`` for SB3's defaults: its batched unit costs minutes of CPU). The last line is
``speedup A2C: <x>x, <algo>: <y>x`` (CPU time; wall time is printed above it).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from conbots_cli.learners import a2c
from conbots_cli.learners.chains import make_env
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.population.a2c import BatchedA2C
from conbots_cli.learners.population.engine import population_board
from conbots_cli.learners.seeds import derive_seed
from conbots_cli.teachers import resolve_teacher

SAC_BENCH = Path(__file__).with_name("population_sac.py")


def chains(learners: int) -> list[tuple[int, str]]:
    """``learners`` (learner, condition) chains: learner i // 2, connected for even i."""
    return [(index // 2, "connected" if index % 2 == 0 else "alone") for index in range(learners)]


def seeds(chain: tuple[int, str], purpose: str, unit: int) -> int:
    return derive_seed(0, chain[0], chain[1], unit, purpose)


def bench_sb3(config: LearnerRunConfig, teacher: Any, members: list[tuple[int, str]], steps: int) -> tuple[float, float, list[Any]]:
    """CPU and wall seconds of one unit of every member trained by SB3 one by one, and the states."""
    cpu = wall = 0.0
    states = []
    for chain in members:
        model = a2c.build_model(config.a2c, make_env(config, chain[1], teacher), seeds(chain, "init", 0))
        started, started_cpu = time.perf_counter(), time.process_time()
        a2c.train_unit(model, steps, seeds(chain, "torch", 1), seeds(chain, "env", 1))
        wall += time.perf_counter() - started
        cpu += time.process_time() - started_cpu
        states.append(a2c.model_state(model))
    return cpu, wall, states


def bench_batched(config: LearnerRunConfig, teacher: Any, members: list[tuple[int, str]], steps: int) -> tuple[float, float, BatchedA2C]:
    """CPU and wall seconds of one unit of all members in one batched population."""
    population = BatchedA2C(config.a2c, [seeds(chain, "init", 0) for chain in members])
    board = population_board([config] * len(members), [chain[1] for chain in members], teacher)
    started, started_cpu = time.perf_counter(), time.process_time()
    population.train_unit(board, steps, [seeds(c, "torch", 1) for c in members], [seeds(c, "env", 1) for c in members])
    return time.process_time() - started_cpu, time.perf_counter() - started, population


def sac_half(learners: int, steps: int, teacher: str, configs: list[str] | None) -> tuple[str, float] | None:
    """The batched SAC's benchmark (``population_sac.bench_sac``), when it is there: its printed
    lines and ``(algorithm name, speedup)``."""
    if not SAC_BENCH.is_file():
        return None
    spec = importlib.util.spec_from_file_location("population_sac", SAC_BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.bench_sac(learners=learners, steps=steps, teacher=teacher, configs=configs or [module.RECOMMENDED])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--learners", type=int, default=20)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--teacher", default="oracle")
    parser.add_argument("--repeats", type=int, default=3, help="batched units timed (the median is reported; default 3)")
    parser.add_argument("--no-sac", action="store_true", help="skip the SAC half")
    parser.add_argument("--sac-config", action="append", help="SAC configurations of population_sac.py (default: the recommended one)")
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = LearnerRunConfig(steps_per_unit=args.steps)
    teacher = resolve_teacher(args.teacher)
    members = chains(args.learners)
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())} ({os.cpu_count()} CPUs)")
    bench_batched(config, teacher, members[:2], 50)  # warm-up: imports, first calls
    sb3_cpu, sb3_wall, sb3_states = bench_sb3(config, teacher, members, args.steps)
    runs = [bench_batched(config, teacher, members, args.steps) for _ in range(max(1, args.repeats))]
    batched_cpu, batched_wall = float(np.median([r[0] for r in runs])), float(np.median([r[1] for r in runs]))
    population = runs[0][2]  # every repeat trains the same unit from the same state: identical weights
    learner_steps = args.learners * population.steps[0]
    largest = max(
        float((state.tensors[name].double() - population.state(index).tensors[name].double()).abs().max())
        for index, state in enumerate(sb3_states)
        for name in state.tensors
    )
    print(f"A2C, {args.learners} learners x {int(population.steps[0])} steps, teacher {args.teacher}")
    print(f"  SB3 one by one : {sb3_cpu / learner_steps * 1e6:8.1f} us CPU, {sb3_wall / learner_steps * 1e6:8.1f} us wall per learner-step")
    each = ", ".join(f"{r[0] / learner_steps * 1e6:.1f}" for r in runs)
    print(f"  batched        : {batched_cpu / learner_steps * 1e6:8.1f} us CPU, {batched_wall / learner_steps * 1e6:8.1f} us wall per learner-step (median of {len(runs)} units: {each} us CPU)")
    print(f"  wall speedup {sb3_wall / batched_wall:.1f}x; largest weight difference after the unit {largest:.2e}")
    speedup = sb3_cpu / batched_cpu
    sac = None if args.no_sac else sac_half(args.learners, args.steps, args.teacher, args.sac_config)
    print(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if sac is None:
        print("(the SAC half: no benchmarks/population_sac.py yet)" if not args.no_sac else "(SAC half skipped)", file=sys.stderr)
        print(f"speedup A2C: {speedup:.1f}x")
    else:
        print(f"speedup A2C: {speedup:.1f}x, {sac[0]}: {sac[1]:.1f}x")


if __name__ == "__main__":
    main()
