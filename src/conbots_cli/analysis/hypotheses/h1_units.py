"""H1: connected learners score higher, tested at every game unit (the paper's Tables 2–3)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from conbots_cli.analysis import stats
from conbots_cli.analysis.hypotheses.protocol import HypothesisOptions, HypothesisResult, PerUnitResult


class H1PerUnit:
    """One t-test per game unit on the learners' scores (better = higher); no multiple-comparison
    correction (the paper applies none)."""

    name = "H1"
    convention = "per-unit scores, better = higher"
    per_unit = True

    def run(self, conn: NDArray[np.float64], alone: NDArray[np.float64], options: HypothesisOptions) -> PerUnitResult:
        """:func:`conbots_cli.analysis.stats.h1_per_unit`."""
        return PerUnitResult(tuple(stats.h1_per_unit(conn, alone, **options.test_kwargs())))

    def value_text(self, options: HypothesisOptions) -> str:
        """The per-learner value tested."""
        return "per-learner mean similarity at each game unit"

    def details(self, result: HypothesisResult) -> str:
        """None: the per-unit table shows everything."""
        return ""


HYPOTHESIS = H1PerUnit()
