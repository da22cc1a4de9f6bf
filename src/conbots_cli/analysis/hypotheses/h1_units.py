"""H1: connected learners score higher, tested at every game unit (the paper's Tables 2–3)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from conbots_cli.analysis import stats
from conbots_cli.analysis.valid_results import TestLine, ValidResult
from conbots_cli.analysis.valid_tests import benjamini_hochberg, design_text, holm, location_lines
from conbots_cli.analysis.hypotheses.protocol import HypothesisOptions, HypothesisResult, PerUnitResult


class H1PerUnit:
    """Paper-compatible: one t-test per game unit (better = higher), no multiple-comparison
    correction (the paper applies none). Primary: per unit a paired t-test (paired design) or
    Welch's t-test, with Holm and Benjamini–Hochberg adjusted p over the U units; the verdict
    uses Holm's (family-wise error). Sensitivity: Wilcoxon signed-rank or Mann–Whitney per unit."""

    name = "H1"
    convention = "per-unit scores, better = higher"
    per_unit = True

    def run(self, conn: NDArray[np.float64], alone: NDArray[np.float64], options: HypothesisOptions) -> PerUnitResult:
        """:func:`conbots_cli.analysis.stats.h1_per_unit`."""
        return PerUnitResult(tuple(stats.h1_per_unit(conn, alone, **options.test_kwargs())))

    def valid(self, conn: NDArray[np.float64], alone: NDArray[np.float64], options: HypothesisOptions) -> ValidResult:
        """Primary and sensitivity test per unit; Holm / BH adjust the primary ones."""
        pairs = [location_lines(conn[:, j], alone[:, j], hypothesis="H1", paired=options.paired, unit=j + 1)
                 for j in range(conn.shape[1])]
        raw = [first.p_value for first, _ in pairs]
        p_holm, p_bh = holm(raw), benjamini_hochberg(raw)
        lines: list[TestLine] = []
        for j, (first, second) in enumerate(pairs):
            lines += [replace(first, p_holm=float(p_holm[j]), p_bh=float(p_bh[j])), second]
        return ValidResult("H1", design_text(conn, alone, options.paired), tuple(lines),
                           notes=("the verdict per unit uses the Holm-adjusted p of the primary test",))

    def value_text(self, options: HypothesisOptions) -> str:
        """The per-learner value tested."""
        return "per-learner mean similarity at each game unit"

    def details(self, result: HypothesisResult) -> str:
        """None: the per-unit table shows everything."""
        return ""


HYPOTHESIS = H1PerUnit()
