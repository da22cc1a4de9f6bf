"""Per-unit median scores of two evaluated learner runs (e.g. the batched and the sb3 engine on the
paper protocol) with bootstrap 95 % confidence intervals, and whether they agree.

Usage::

    .venv/bin/python benchmarks/compare_engines.py RUN_A RUN_B [--units 7] [--resamples 2000]

Both runs must be evaluated (``conbots evaluate``). For every (task, coupling, condition, unit) up
to ``--units``: each learner's mean similarity over the episodes, the median over learners, its
percentile-bootstrap 95 % CI (resampling learners, seed 0), and ``agree`` when each median lies
inside the other run's interval. Prints one line per cell and a summary count.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq


def learner_means(run: Path, units: int) -> dict[tuple[str, str, str, int], np.ndarray]:
    """(task, coupling, condition, unit) → per-learner mean similarity ``(learners,)``."""
    rows = pq.read_table(run / "scores.parquet").to_pylist()
    sums: dict[tuple, dict[int, list[float]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        if row["unit"] <= units:
            key = (row["task"], row.get("coupling", "teacher"), row["condition"], int(row["unit"]))
            sums[key][int(row["learner"])].append(float(row["similarity"]))
    return {key: np.array([np.mean(values[learner]) for learner in sorted(values)]) for key, values in sums.items()}


def median_ci(values: np.ndarray, resamples: int, rng: np.random.Generator) -> tuple[float, float, float]:
    draws = rng.choice(values, size=(resamples, values.size), replace=True)
    medians = np.median(draws, axis=1)
    return float(np.median(values)), float(np.percentile(medians, 2.5)), float(np.percentile(medians, 97.5))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_a", type=Path)
    parser.add_argument("run_b", type=Path)
    parser.add_argument("--units", type=int, default=7)
    parser.add_argument("--resamples", type=int, default=2000)
    args = parser.parse_args()
    a, b = learner_means(args.run_a, args.units), learner_means(args.run_b, args.units)
    agree = total = 0
    for key in sorted(set(a) & set(b)):
        rng = np.random.default_rng(0)
        ma, la, ha = median_ci(a[key], args.resamples, rng)
        mb, lb, hb = median_ci(b[key], args.resamples, rng)
        ok = la <= mb <= ha and lb <= ma <= hb
        agree += ok
        total += 1
        print(f"{key[0]:5s} {key[1]:8s} {key[2]:9s} unit {key[3]:2d}: A {ma:.3f} [{la:.3f}, {ha:.3f}]  B {mb:.3f} [{lb:.3f}, {hb:.3f}]  {'agree' if ok else 'DIFFER'}")
    print(f"{agree} of {total} (task, coupling, condition, unit) cells agree (each median inside the other's 95 % CI)")


if __name__ == "__main__":
    main()
