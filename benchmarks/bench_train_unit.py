"""Time one game unit (1500 steps) of A2C training, as ``conbots train-learner`` runs it.

Usage::

    .venv/bin/python benchmarks/bench_train_unit.py [--teacher oracle|PATH] [--units 3] [--steps 1500]

One learner (LH, connected, normal noise 16, SB3's A2C defaults, one torch thread) trains
``--units`` consecutive units; prints the seconds of each unit, the median, the steps per second,
the CPU time (what the unit costs without other jobs competing), and the time to write one snapshot (policy + RMSprop state, safetensors + card). The teacher
defaults to the published HH archive when present, else the oracle.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import torch

from conbots_cli.learners import snapshots
from conbots_cli.learners.a2c import build_model, model_state, train_unit
from conbots_cli.learners.chains import make_env
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.seeds import derive_seed
from conbots_cli.teachers import resolve_teacher

HH = Path(__file__).resolve().parents[2] / "shared/reference/sax-eaai24/HH_teacher.zip"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--teacher", default=str(HH) if HH.is_file() else "oracle")
    parser.add_argument("--units", type=int, default=3)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--condition", default="connected", choices=("connected", "alone"))
    args = parser.parse_args()
    torch.set_num_threads(1)

    config = LearnerRunConfig(steps_per_unit=args.steps)
    model = build_model(config.a2c, make_env(config, args.condition, resolve_teacher(args.teacher)), derive_seed(0, 0, args.condition, 0, "init"))
    seconds, cpu = [], []
    for unit in range(1, args.units + 1):
        started, started_cpu = time.perf_counter(), time.process_time()
        train_unit(model, args.steps, derive_seed(0, 0, args.condition, unit, "torch"), derive_seed(0, 0, args.condition, unit, "env"))
        seconds.append(time.perf_counter() - started)
        cpu.append(time.process_time() - started_cpu)
    with tempfile.TemporaryDirectory() as directory:
        started = time.perf_counter()
        snapshots.save_snapshot(Path(directory) / "unit-01", model_state(model), {"unit": 1})
        save = time.perf_counter() - started
    middle = statistics.median(seconds)
    print(f"teacher {args.teacher}; {args.condition}; {args.steps} steps per unit")
    print("units             : " + ", ".join(f"{s:.2f} s" for s in seconds))
    print(f"median            : {middle:.2f} s per unit, {args.steps / middle:.0f} steps/s")
    print(f"CPU time          : {statistics.median(cpu):.2f} s per unit (median; wall time minus waiting on a shared machine)")
    print(f"snapshot write    : {save * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
