"""``conbots robustness`` on several commits' code, one after the other in one run: wall and CPU
time, and whether the grid's tables are the same bytes.

Usage::

    nice -n 10 .venv/bin/python benchmarks/bench_robustness.py --out DIR
        [--ref sweep=3a6471f^ --ref before=0955b6d --ref candidate=HEAD] [--workers 2] [-- GRID FLAGS…]

Each ``--ref NAME=COMMIT`` has its ``src/`` taken from git (``git archive``) into ``DIR/NAME-src``
and runs ``conbots robustness --out DIR/NAME --workers N GRID FLAGS`` in its own process
(``PYTHONPATH`` = that ``src``; the task plugins are the installed ones), from an empty folder.
The defaults: the last release with its own sweep (``3a6471f^``), the study engine before this
round (``0955b6d``) and the checkout's committed code (``HEAD``). Without grid flags it is the
paper's grid (8 noise settings × 2 conditions × 10 learners, 5 units × 1500 steps, FC 50 + WESL
26 episodes at units 4 and 5). CPU time is the process and its finished workers
(``RUSAGE_CHILDREN``). The tables (``robustness.{json,csv,md,png}``, ``scores.{parquet,csv}``;
``OUT/`` for the sweep, ``OUT/robustness/`` for a study) of every ref are compared byte for byte
with the first ref's. The last line reads ``robustness: NAME wall s / CPU s, … ; tables identical: yes|no``.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import time
from pathlib import Path

from git_source import source_of  # noqa: E402  (benchmarks/: the scripts' own folder is on sys.path)

TABLES = ("robustness.json", "robustness.csv", "robustness.md", "robustness.png", "scores.parquet", "scores.csv")
DEFAULT_REFS = ("sweep=3a6471f^", "before=0955b6d", "candidate=HEAD")


def cpu_of_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run_ref(name: str, ref: str, out: Path, workers: int, grid: list[str]) -> tuple[float, float, Path]:
    """Run the grid on ``ref``'s code; returns wall s, CPU s and the folder holding the tables."""
    src = source_of(ref, out / f"{name}-src")
    folder = out / name
    if folder.exists():
        shutil.rmtree(folder)
    env = {**os.environ, "PYTHONPATH": str(src)}
    command = [sys.executable, "-c", "from conbots_cli.cli import main; main()", "-q", "robustness", "--out", str(folder),
               "--workers", str(workers), *grid]
    load = os.getloadavg()[0]
    cpu, started = cpu_of_children(), time.perf_counter()
    subprocess.run(command, check=True, env=env, stdout=subprocess.DEVNULL)
    wall, used = time.perf_counter() - started, cpu_of_children() - cpu
    print(f"{name} ({ref}): {wall:.1f} s wall, {used:.1f} CPU s (load {load:.1f} -> {os.getloadavg()[0]:.1f})", flush=True)
    tables = folder / "robustness" if (folder / "study.json").is_file() else folder
    return wall, used, tables


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--ref", action="append", default=None, metavar="NAME=COMMIT")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("grid", nargs="*", help="conbots robustness flags after --")
    args = parser.parse_args()
    refs = [item.split("=", 1) for item in (args.ref or DEFAULT_REFS)]
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"machine: {os.cpu_count()} CPUs, {os.uname().machine}; grid flags: {' '.join(args.grid) or '(the paper grid)'}")
    results = [(name, *run_ref(name, ref, args.out, args.workers, args.grid)) for name, ref in refs]
    first = results[0][3]
    same = True
    for name, _, _, tables in results[1:]:
        for table in TABLES:
            equal = (first / table).read_bytes() == (tables / table).read_bytes()
            same &= equal
            if not equal:
                print(f"{name}: {table} differs from {results[0][0]}'s")
    print("robustness: " + ", ".join(f"{name} {wall:.1f} s / {cpu:.1f} CPU s" for name, wall, cpu, _ in results)
          + f"; tables identical: {'yes' if same else 'no'}")


if __name__ == "__main__":
    main()
