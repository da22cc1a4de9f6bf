"""H3: connected learners exceed the task's threshold θ earlier."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from conbots_cli.analysis import stats
from conbots_cli.analysis.results import TestResult
from conbots_cli.analysis.hypotheses.protocol import HypothesisOptions, HypothesisResult


class H3FirstCrossing:
    """t-test on the first unit whose score is strictly above θ (never = U + 1; better = lower)."""

    name = "H3"
    convention = "first unit with score > threshold (strict), never = U+1, better = lower"
    per_unit = False

    def run(self, conn: NDArray[np.float64], alone: NDArray[np.float64], options: HypothesisOptions) -> TestResult:
        """:func:`conbots_cli.analysis.stats.h3_first_crossing` with ``options.threshold``."""
        return stats.h3_first_crossing(conn, alone, options.threshold, **options.test_kwargs())

    def value_text(self, options: HypothesisOptions) -> str:
        """The per-learner value tested."""
        return f"first unit with similarity > θ = {options.threshold:g} (never = U+1)"

    def details(self, result: HypothesisResult) -> str:
        """How many learners never crossed θ, per condition."""
        test = result.tests()[0]
        return f"never crossed: {test.n_censored_conn}+ / {test.n_censored_alone}−"


HYPOTHESIS = H3FirstCrossing()
