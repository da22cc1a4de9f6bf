"""Benchmark: ``conbots_cli.tasks.scoring.frechet_distance`` (numba) vs ``similaritymeasures.frechet_dist``.

Times both on the same random 250 × 250 curves (the length of an FC episode), after warming up
numba's compiled kernel, over several repeats; prints the median of each, the speed-up and whether
the two agree. Also times the two full task rules (``score_absolute``, ``score_shape``), which are
what evaluation calls per episode. Record the printed figures in ``benchmarks/README.md``.

Run: ``.venv/bin/python benchmarks/bench_frechet.py [--repeats 15] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import time
from collections.abc import Callable
from datetime import date

import numba
import numpy as np
import similaritymeasures

from conbots_cli.tasks import scoring


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo (or the platform's processor string)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as stream:
            for line in stream:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def median_seconds(fn: Callable[[], object], repeats: int, inner: int = 1) -> float:
    """Median over ``repeats`` of the mean wall time of ``inner`` calls of ``fn``, in seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(inner):
            fn()
        times.append((time.perf_counter() - start) / inner)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--length", type=int, default=250)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    p = rng.uniform(4.0, 56.0, size=(args.length, 2))
    q = rng.uniform(4.0, 56.0, size=(args.length, 2))

    ours = scoring.frechet_distance(p, q)  # warm-up: compiles (or loads the cached) kernel
    theirs = similaritymeasures.frechet_dist(p, q)
    agree = abs(ours - theirs) <= 1e-9 * max(1.0, abs(theirs))

    t_ours = median_seconds(lambda: scoring.frechet_distance(p, q), args.repeats, inner=20)
    t_theirs = median_seconds(lambda: similaritymeasures.frechet_dist(p, q), args.repeats)
    scoring.score_absolute(p, q)
    scoring.score_shape(p, q)
    t_abs = median_seconds(lambda: scoring.score_absolute(p, q), args.repeats, inner=20)
    t_shape = median_seconds(lambda: scoring.score_shape(p, q), args.repeats, inner=20)

    print(f"date {date.today().isoformat()}; nproc {os.cpu_count()}; CPU {cpu_model()}")
    print(f"Python {platform.python_version()}, numpy {np.__version__}, numba {numba.__version__}, "
          f"similaritymeasures {getattr(similaritymeasures, '__version__', '?')}")
    print(f"curves {args.length} x {args.length}, {args.repeats} repeats, medians")
    print(f"d_F: conbots {ours:.12f}, similaritymeasures {theirs:.12f}, agree within 1e-9: {agree}")
    print(f"conbots_cli.tasks.scoring.frechet_distance   {t_ours * 1e6:10.1f} µs")
    print(f"similaritymeasures.frechet_dist        {t_theirs * 1e6:10.1f} µs")
    print(f"speed-up                               {t_theirs / t_ours:10.0f} x")
    print(f"score_absolute (FC rule)               {t_abs * 1e6:10.1f} µs")
    print(f"score_shape (WESL rule)                {t_shape * 1e6:10.1f} µs")
    if not agree:
        raise SystemExit("the two implementations disagree")


if __name__ == "__main__":
    main()
