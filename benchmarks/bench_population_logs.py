"""One population's training with its logs, on two commits' code in one run: what the training
logs (CSV and TensorBoard events) cost a batched population.

Usage::

    nice -n 5 .venv/bin/python benchmarks/bench_population_logs.py --out DIR [--ref before=0955b6d --ref candidate=HEAD]

Each ``--ref NAME=COMMIT`` has its ``src/`` taken from git (``git archive``) into ``DIR/NAME-src``;
a process with that ``src`` on ``PYTHONPATH`` trains two settings of the paper's robustness grid
(each 20 chains, 10 learners × 2 conditions, 5 units × 1500 steps, A2C batched, oracle) as the
study does, one population each, into ``DIR/NAME``, and prints each population's CPU seconds
(process time: the TensorBoard writer thread included). The first population of a process pays
the imports; the second is the warm cost. The training logs (``training.csv``) of the two refs
are compared byte for byte. The last line reads ``population logs: NAME first s / warm s, …;
training logs identical: yes|no``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

DEFAULT_REFS = ("before=0955b6d", "candidate=HEAD")

WORKER = r"""
import json, sys, time
from pathlib import Path
from conbots_cli.experiments.robustness.config import RobustnessConfig
from conbots_cli.experiments.study.robustness import robustness_study
from conbots_cli.experiments.study.runner import StudyLayout, plan_study
from conbots_cli.experiments.study.work import run_work
from conbots_cli.learners.training import prepare_run

from git_source import source_of  # noqa: E402  (benchmarks/: the scripts' own folder is on sys.path)

out = Path(sys.argv[1])
study = robustness_study(RobustnessConfig.model_validate({}).resolved())
cells, configs = plan_study(study, Path.cwd(), out)
seconds = []
for cell in cells[:2]:
    population = prepare_run(StudyLayout(out).cell_dir(cell), configs[cell.label]).populations(1)[0]
    started = time.process_time()
    run_work(population, lambda event: None, lambda: False)
    seconds.append(time.process_time() - started)
print(json.dumps(seconds))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--ref", action="append", default=None, metavar="NAME=COMMIT")
    args = parser.parse_args()
    refs = [item.split("=", 1) for item in (args.ref or DEFAULT_REFS)]
    args.out.mkdir(parents=True, exist_ok=True)
    results = []
    for name, ref in refs:
        src = source_of(ref, args.out / f"{name}-src")
        folder = args.out / name
        if folder.exists():
            shutil.rmtree(folder)
        load = os.getloadavg()[0]
        done = subprocess.run([sys.executable, "-c", WORKER, str(folder)], check=True, capture_output=True, text=True,
                              env={**os.environ, "PYTHONPATH": str(src)})
        first, warm = json.loads(done.stdout.strip().splitlines()[-1])
        print(f"{name} ({ref}): first population {first:.2f} CPU s, warm {warm:.2f} CPU s "
              f"(load {load:.1f} -> {os.getloadavg()[0]:.1f})", flush=True)
        results.append((name, first, warm, folder))
    logs = [sorted(folder.rglob("training.csv")) for *_, folder in results]
    same = all(len(found) == len(logs[0]) and all(a.read_bytes() == b.read_bytes() for a, b in zip(logs[0], found))
               for found in logs[1:])
    print("population logs: " + ", ".join(f"{name} {first:.2f} s / {warm:.2f} s" for name, first, warm, _ in results)
          + f"; training logs identical: {'yes' if same else 'no'}")


if __name__ == "__main__":
    main()
