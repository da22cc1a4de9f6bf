"""H4: after convergence, connected learners vary less across learners, and less and less."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from conbots_cli.analysis import stats
from conbots_cli.analysis.results import H4Result
from conbots_cli.analysis.hypotheses.protocol import HypothesisOptions, HypothesisResult
from conbots_cli.analysis.valid_results import ValidResult, fmt
from conbots_cli.analysis.valid_tests import design_text, post_convergence_means, spread_lines


class H4Variability:
    """Paper-compatible: a t-test between the per-unit SD series after ``options.convergence_unit``
    (better = lower), plus each condition's SD trend over units (invalid as a test: the SDs of one
    condition come from the same learners). Primary: Brown–Forsythe on the per-learner
    post-convergence means; sensitivity: permutation tests of the log SD and log CV ratios."""

    name = "H4"
    convention = ("sd across learners (ddof 1) at units > convergence_unit, better = lower; "
                  "trend = linregress of sd on unit")
    per_unit = False

    def run(self, conn: NDArray[np.float64], alone: NDArray[np.float64], options: HypothesisOptions) -> H4Result:
        """:func:`conbots_cli.analysis.stats.h4_variability` with ``options.convergence_unit``."""
        return stats.h4_variability(conn, alone, options.convergence_unit, **options.test_kwargs())

    def valid(self, conn: NDArray[np.float64], alone: NDArray[np.float64], options: HypothesisOptions) -> ValidResult:
        """Brown–Forsythe and the permutation tests on per-learner post-convergence means."""
        cu = options.convergence_unit
        lines = spread_lines(conn, alone, cu)
        values = {}
        if cu < conn.shape[1]:
            mc, ma = post_convergence_means(conn, cu), post_convergence_means(alone, cu)
            values = {"mean_conn": float(mc.mean()), "mean_alone": float(ma.mean()),
                      "sd_conn": float(mc.std(ddof=1)) if mc.size > 1 else float("nan"),
                      "sd_alone": float(ma.std(ddof=1)) if ma.size > 1 else float("nan")}
        return ValidResult("H4", design_text(conn, alone, False) + f"; per-learner means over units > {cu}",
                           lines, values=values)

    def value_text(self, options: HypothesisOptions) -> str:
        """The per-unit value tested."""
        return f"SD across learners at units > {options.convergence_unit}"

    def details(self, result: HypothesisResult) -> str:
        """The units tested and the two SD slopes."""
        assert isinstance(result, H4Result)
        if not result.units:
            return "no unit after the convergence unit: no SD series, no slope"
        units = f"units {result.units[0]}–{result.units[-1]}; "
        slopes = [f"slope{sign} {fmt(t.slope, '.3g', 'not computed (' + (t.notes[0] if t.notes else 'too few units') + ')')}"
                  for sign, t in (("+", result.trend_conn), ("−", result.trend_alone))]
        return units + ", ".join(slopes)


HYPOTHESIS = H4Variability()
