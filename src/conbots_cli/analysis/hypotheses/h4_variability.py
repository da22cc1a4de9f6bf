"""H4: after convergence, connected learners vary less across learners, and less and less."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from conbots_cli.analysis import stats
from conbots_cli.analysis.results import H4Result
from conbots_cli.analysis.hypotheses.protocol import HypothesisOptions, HypothesisResult
from conbots_cli.runtime.text import format_number


class H4Variability:
    """t-test between the per-unit SD series after ``options.convergence_unit`` (better = lower),
    plus each condition's SD trend over units."""

    name = "H4"
    convention = ("sd across learners (ddof 1) at units > convergence_unit, better = lower; "
                  "trend = linregress of sd on unit")
    per_unit = False

    def run(self, conn: NDArray[np.float64], alone: NDArray[np.float64], options: HypothesisOptions) -> H4Result:
        """:func:`conbots_cli.analysis.stats.h4_variability` with ``options.convergence_unit``."""
        return stats.h4_variability(conn, alone, options.convergence_unit, **options.test_kwargs())

    def value_text(self, options: HypothesisOptions) -> str:
        """The per-unit value tested."""
        return f"SD across learners at units > {options.convergence_unit}"

    def details(self, result: HypothesisResult) -> str:
        """The units tested and the two SD slopes."""
        assert isinstance(result, H4Result)
        units = f"units {result.units[0]}–{result.units[-1]}; " if result.units else "no unit; "
        return units + (f"slope+ {format_number(result.trend_conn.slope, '.3g')}, "
                        f"slope− {format_number(result.trend_alone.slope, '.3g')}")


HYPOTHESIS = H4Variability()
