"""Calibration of the hypothesis tests: rejection rates under the null and power under alternatives.

Run: ``.venv/bin/python benchmarks/stats_calibration.py [--null 2000] [--alt 400] [--seed 0]``
(not in CI; about two minutes on one core). The last line is exactly
``type I error: H1 <a>, H2 <b>, H3 <c>, H4 <d>`` (H1 family-wise over the units).

Simulated data (learner × unit, like a run of the paper's protocol): ``n`` learners per condition,
``U`` game units; learner ``i``'s score at unit ``u`` is ``expit(b0 + b1·(u − 1) + L_i + e_iu)``, a
bounded score in (0, 1) with

* a persistent learner effect ``L_i ~ N(0, sd_learner)`` (on the logit scale) that pairs share:
  learner ``i`` connected and learner ``i`` alone have effects with correlation ``rho`` (paired
  seeds);
* unit noise ``e_iu ~ N(0, sd_unit)``;
* censoring: H3's threshold θ = 0.75 is not reached within U units by the slower learners.

Null: both conditions from the same model. Alternatives: the connected learners learn faster
(slope ``b1`` larger), start higher (``b0`` larger), or vary less (``sd_learner`` smaller). The
primary tests are those of :mod:`conbots_cli.analysis.valid_tests` with the paired design (the
report's default for paired seeds): H1 paired t per unit, Holm-adjusted (family-wise rejection:
any unit); H2 paired t on the AUC; H3 log-rank; H4 Brown–Forsythe on post-convergence means.
The paper-compatible tests (Welch per unit unadjusted, the t-test on first crossings coded U + 1,
the t-test on the per-unit SD series, and Welch with the within-group Tukey filter) are shown
under the null beside them.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import special
from scipy import stats as sps

from conbots_cli.analysis import stats
from conbots_cli.analysis.ttest import compare
from conbots_cli.analysis.valid_tests import holm, location_lines, spread_lines, survival_lines

ALPHA = 0.05
THRESHOLD = 0.75
CONVERGENCE_UNIT = 4


@dataclass(frozen=True)
class Scenario:
    """One data-generating model (logit scale); ``conn_*`` override the connected condition's."""

    name: str
    b0: float = -2.0
    b1: float = 0.45
    sd_learner: float = 0.8
    sd_unit: float = 0.25
    rho: float = 0.6
    conn_b0: float | None = None
    conn_b1: float | None = None
    conn_sd_learner: float | None = None


SCENARIOS = (
    Scenario("null"),
    Scenario("connected learn faster (slope 0.45 → 0.75)", conn_b1=0.75),
    Scenario("connected start higher (intercept −2 → −1)", conn_b0=-1.0),
    Scenario("connected vary less (learner SD 0.8 → 0.3)", conn_sd_learner=0.3),
)


def simulate(sc: Scenario, n: int, n_units: int, rng: np.random.Generator) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(conn, alone)`` score matrices of shape ``(n, n_units)``, rows paired by learner id."""
    u = np.arange(n_units, dtype=np.float64)
    shared = rng.standard_normal(n)
    own = rng.standard_normal((2, n))
    z = np.sqrt(sc.rho) * shared + np.sqrt(1.0 - sc.rho) * own
    out = []
    for k, conn in enumerate((True, False)):
        b0 = sc.conn_b0 if conn and sc.conn_b0 is not None else sc.b0
        b1 = sc.conn_b1 if conn and sc.conn_b1 is not None else sc.b1
        sdl = sc.conn_sd_learner if conn and sc.conn_sd_learner is not None else sc.sd_learner
        latent = b0 + b1 * u[None, :] + sdl * z[k][:, None] + sc.sd_unit * rng.standard_normal((n, n_units))
        out.append(special.expit(latent))
    return out[0], out[1]


def primary_rejections(c: NDArray[np.float64], a: NDArray[np.float64]) -> tuple[bool, bool, bool, bool]:
    """Whether each primary test rejects at α (two-sided; H1: any unit after Holm)."""
    h1 = [location_lines(c[:, j], a[:, j], hypothesis="H1", paired=True, unit=j + 1)[0].p_value
          for j in range(c.shape[1])]
    h1_reject = bool(np.nanmin(holm(h1)) < ALPHA) if np.isfinite(h1).any() else False
    h2 = location_lines(stats.learner_auc(c), stats.learner_auc(a), hypothesis="H2", paired=True)[0].p_value
    fc, fa = stats.first_crossing(c, THRESHOLD), stats.first_crossing(a, THRESHOLD)
    h3 = survival_lines(fc, fa, c.shape[1], sensitivity=False)[0].p_value
    h4 = spread_lines(c, a, CONVERGENCE_UNIT, sensitivity=False)[0].p_value
    return h1_reject, bool(h2 < ALPHA), bool(h3 < ALPHA), bool(h4 < ALPHA)


def paper_rejections(c: NDArray[np.float64], a: NDArray[np.float64]) -> tuple[bool, bool, bool, bool, bool]:
    """The paper-compatible tests: H1 any unit unadjusted (Welch), H2 Welch on AUC, H3 Welch on
    first crossings (U + 1), H4 the t-test on the SD series, and H2 with the Tukey filter."""
    with np.errstate(all="ignore"):
        h1 = sps.ttest_ind(c, a, axis=0, equal_var=False).pvalue
    h2 = stats.h2_auc(c, a).p_value
    h3 = stats.h3_first_crossing(c, a, THRESHOLD).p_value
    h4 = stats.h4_variability(c, a, CONVERGENCE_UNIT).test.p_value
    h2_tukey = compare(stats.learner_auc(c), stats.learner_auc(a), hypothesis="H2", outliers="tukey").p_value
    return tuple(bool(p < ALPHA) for p in (np.nanmin(h1), h2, h3, h4, h2_tukey))  # type: ignore[return-value]


def rates(sc: Scenario, reps: int, n: int, n_units: int, seed: int,
          test: Callable[[NDArray[np.float64], NDArray[np.float64]], tuple[bool, ...]]) -> NDArray[np.float64]:
    """Rejection rate of each test of ``test`` over ``reps`` simulated runs."""
    rng = np.random.default_rng(seed)
    hits = np.array([test(*simulate(sc, n, n_units, rng)) for _ in range(reps)], dtype=np.float64)
    return hits.mean(axis=0)


def main() -> None:
    """Print the table, then the last line ``type I error: H1 …, H2 …, H3 …, H4 …``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--null", type=int, default=2000, help="simulated runs under the null")
    parser.add_argument("--alt", type=int, default=400, help="simulated runs per alternative")
    parser.add_argument("--learners", type=int, default=10, help="learners per condition")
    parser.add_argument("--units", type=int, default=10, help="game units")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    start = time.perf_counter()
    print(f"{args.learners} learners per condition (paired), {args.units} units, θ = {THRESHOLD}, "
          f"convergence unit {CONVERGENCE_UNIT}, α = {ALPHA}; null runs {args.null}, alternative runs {args.alt}")
    print("| scenario | H1 (any unit, Holm) | H2 | H3 | H4 |")
    print("|---|---|---|---|---|")
    null = np.zeros(4)
    for k, sc in enumerate(SCENARIOS):
        reps = args.null if sc.name == "null" else args.alt
        r = rates(sc, reps, args.learners, args.units, args.seed + k, primary_rejections)
        if sc.name == "null":
            null = r
        label = "rejection rate under the null" if sc.name == "null" else f"power: {sc.name}"
        print(f"| {label} | " + " | ".join(f"{x:.3f}" for x in r) + " |")
    paper = rates(SCENARIOS[0], args.null, args.learners, args.units, args.seed, paper_rejections)
    print()
    print("paper-compatible tests under the same null:")
    print("| H1 any unit, unadjusted Welch | H2 Welch | H3 Welch (never = U+1) | H4 t-test on SD series | H2 Welch + Tukey filter |")
    print("|---|---|---|---|---|")
    print("| " + " | ".join(f"{x:.3f}" for x in paper) + " |")
    se = float(np.sqrt(ALPHA * (1 - ALPHA) / args.null))
    print(f"(binomial SE of a rate of {ALPHA} over {args.null} runs: {se:.4f}; {time.perf_counter() - start:.0f} s)")
    print(f"type I error: H1 {null[0]:.3f}, H2 {null[1]:.3f}, H3 {null[2]:.3f}, H4 {null[3]:.3f}")


if __name__ == "__main__":
    main()
