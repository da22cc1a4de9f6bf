"""Throughput of ``conbots study`` (learner-steps per second) against the same cells run one by one.

Usage::

    nice -n 10 .venv/bin/python benchmarks/bench_study.py [--out out/bench-study] [--workers 2]
        [--seeds 5] [--units 5] [--steps 1500] [--episodes 10] [--modes one-by-one,local,ray,ray-node]

The grid is ``examples/studies/modalities.toml`` (4 modalities × 2 conditions × ``--seeds`` seeds ×
``--units`` units of ``--steps`` steps, oracle teacher), evaluated on ``--episodes`` FC episodes in
the three views. Three ways to get the same cells, in one run, each from an empty folder and each
through the command line a user would type:

* ``one-by-one`` — per cell, ``conbots train-learner --config CELL.json --workers W`` then
  ``conbots evaluate CELL --task fc --episodes E --workers W`` (the hand-made loop the study replaces);
* ``local`` — ``conbots study STUDY --workers W`` (local processes);
* ``ray`` — ``conbots study STUDY --executor ray --workers W`` (a private Ray instance of W CPUs
  on this node, started by the study: its start-up is in the time);
* ``ray-node`` — ``conbots study STUDY --executor ray --address ADDR`` on a one-node Ray cluster of
  W CPUs started before the clock starts (``ray start --head``, ``tests/experiments/ray_cluster.py``),
  as a study on a running cluster is: the cluster's own start is not the study's cost.

Throughput = learner-steps trained (cells × learners × conditions × units × steps) / wall seconds of
the whole thing (training and evaluation, start-up included). The script checks that every cell's
``scores.parquet`` is the same bytes in all three, prints the machine, the load average before and
after each mode and one table. Targets (issue 24): local study ≥ one-by-one; Ray ≤ 15 % slower than
local (both Ray modes are compared with local processes).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "studies" / "modalities.toml"


def conbots(*args: str) -> None:
    """Run one conbots command (this interpreter, this checkout's package first); raise on failure."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), *[p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p]])
    done = subprocess.run([sys.executable, "-m", "conbots_cli.cli", "--quiet", *args], env=env, capture_output=True, text=True)
    if done.returncode != 0:
        raise SystemExit(f"conbots {' '.join(args)} failed:\n{done.stdout}\n{done.stderr}")


def study_text(seeds: int, units: int, steps: int, episodes: int) -> str:
    text = EXAMPLE.read_text(encoding="utf-8")
    text = text.replace("seeds = 5 ", f"seeds = {seeds} ").replace("units = 5", f"units = {units}")
    text = text.replace("steps_per_unit = 1500", f"steps_per_unit = {steps}")
    return text.replace('tasks = ["fc"]', f'tasks = ["fc"]\nepisodes = {episodes}')


def cell_digests(folder: Path) -> dict[str, str]:
    return {p.parent.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.glob("*/scores.parquet"))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "bench-study")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--units", type=int, default=5)
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--modes", default="one-by-one,local,ray,ray-node")
    args = parser.parse_args()

    sys.path.insert(0, str(ROOT / "src"))
    from conbots_cli.experiments.study import cell_config, read_study, study_cells

    out = args.out.resolve()
    if out.exists():
        raise SystemExit(f"{out} exists: give an empty --out (every mode starts from an empty folder)")
    out.mkdir(parents=True)
    study_file = out / "study.toml"
    study_file.write_text(study_text(args.seeds, args.units, args.steps, args.episodes), encoding="utf-8")
    study, base = read_study(study_file)
    cells = study_cells(study)
    configs = {cell.label: cell_config(study, cell, base, out / "one") for cell in cells}
    steps = sum(c.learners * len(c.conditions) * c.units * c.steps_per_unit for c in configs.values())
    print(f"machine: {platform.node()}, {os.cpu_count()} CPUs, {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}")
    print(f"grid: {len(cells)} cells × {args.seeds} seeds × 2 conditions × {args.units} units × {args.steps} steps = "
          f"{steps:,} learner-steps; evaluation: fc, {args.episodes} episodes, 3 views; workers {args.workers}")
    results: dict[str, dict[str, float]] = {}
    digests: dict[str, dict[str, str]] = {}
    for mode in [m.strip() for m in args.modes.split(",") if m.strip()]:
        cluster = None
        if mode == "ray-node":
            sys.path.insert(0, str(ROOT / "tests" / "experiments"))
            from ray_cluster import Cluster

            cluster = Cluster(out / "cluster", cpus=args.workers, nodes=1).start()
        load_before = os.getloadavg()[0]
        started = time.perf_counter()
        if mode == "one-by-one":
            for cell in cells:
                config_file = out / "one-configs" / f"{cell.label}.json"
                config_file.parent.mkdir(parents=True, exist_ok=True)
                config_file.write_text(json.dumps(configs[cell.label].to_data()), encoding="utf-8")
                run = out / "one" / cell.label
                conbots("train-learner", "--config", str(config_file), "--out", str(run), "--workers", str(args.workers))
                conbots("evaluate", str(run), "--task", "fc", "--episodes", str(args.episodes), "--workers", str(args.workers))
            digests[mode] = cell_digests(out / "one")
        elif mode in ("local", "ray"):
            conbots("study", str(study_file), "--out", str(out / mode), "--executor", mode, "--workers", str(args.workers))
            digests[mode] = cell_digests(out / mode / "cells")
        elif mode == "ray-node" and cluster is not None:
            try:
                conbots("study", str(study_file), "--out", str(out / mode), "--executor", "ray", "--address", cluster.address)
            finally:
                seconds = time.perf_counter() - started
                cluster.stop()
            digests[mode] = cell_digests(out / mode / "cells")
        else:
            raise SystemExit(f"--modes {mode!r}: expected one-by-one, local, ray or ray-node")
        if cluster is None:
            seconds = time.perf_counter() - started
        results[mode] = {"seconds": seconds, "rate": steps / seconds, "load_before": load_before, "load_after": os.getloadavg()[0]}
        print(f"{mode}: {seconds:.1f} s, {steps / seconds:,.0f} learner-steps/s (load {load_before:.1f} → {results[mode]['load_after']:.1f})",
              flush=True)
    reference = next(iter(digests.values()))
    same = all(d == reference for d in digests.values()) and len(reference) == len(cells)
    print(f"cells' scores.parquet identical in every mode: {same}")
    print("\n| mode | wall s | learner-steps/s | vs one-by-one | load before → after |\n|---|---|---|---|---|")
    base_rate = results.get("one-by-one", {}).get("rate")
    for mode, r in results.items():
        ratio = f"{r['rate'] / base_rate:.2f}×" if base_rate else "—"
        print(f"| {mode} | {r['seconds']:.1f} | {r['rate']:,.0f} | {ratio} | {r['load_before']:.1f} → {r['load_after']:.1f} |")
    for ray_mode, words in (("ray", "a private Ray instance (its start-up included)"), ("ray-node", "a running one-node Ray cluster")):
        if "local" in results and ray_mode in results:
            print(f"\nRay vs local processes, {words}: "
                  f"{100 * (results[ray_mode]['seconds'] / results['local']['seconds'] - 1):+.1f} % wall time")
    if not same:
        raise SystemExit("the modes' cells differ")


if __name__ == "__main__":
    main()
