""""Did they learn?": per condition, the learners' last game unit against their own untrained unit 0.

Per learner i the value at unit u is its mean similarity over the unit's evaluation episodes
(0–1, conbots scale). The main test is a **paired t-test** (two-sided, ``scipy.stats.ttest_rel``)
of the per-learner values at the last unit U against unit 0 (the same learner's untrained
network): "learned" when the mean change is positive and p < α, "got worse" when it is negative
and p < α, else "no significant change". The second line is the **per-learner slope**: each
learner's least-squares slope of its values over units 0..U (similarity per game unit), tested
against 0 with a one-sample t-test (two-sided). Both are computed as they come out; nothing here
is tuned to the data. When a test cannot be run (no unit 0, fewer than 2 learners, every learner
changing by exactly the same amount) the line says why instead of printing a number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from conbots_cli.runtime.text import format_p

ALPHA = 0.05
SPREAD_TOLERANCE = 1e-12
"""Per-learner differences (similarity) spread less than this are treated as identical."""
TEST_NAME = "paired t-test (two-sided) of per-learner mean similarity, last unit vs unit 0"
SLOPE_NAME = "one-sample t-test (two-sided) of per-learner least-squares slopes over units 0..U"


@dataclass(frozen=True)
class LearningVerdict:
    """The "did they learn?" result of one condition (similarity in 0–1, slopes per game unit)."""

    condition: str
    n: int
    last_unit: int
    median_unit0: float | None
    median_last: float | None
    mean_change: float | None
    improved: int
    p_paired: float | None
    median_slope: float | None
    p_slope: float | None
    verdict: str
    """``learned``, ``got worse``, ``no significant change`` or ``cannot be tested``."""
    reason: str = ""
    """Why the test cannot be run (empty when it ran)."""

    def line(self, label: str) -> str:
        """The one-line verdict, e.g. ``alone: learned — median 0.11 → 0.25 …``."""
        if self.verdict == "cannot be tested":
            return f"{label}: cannot be tested — {self.reason}."
        text = (f"{label}: **{self.verdict}** — median similarity {self.median_unit0:.3f} at unit 0 → "
                f"{self.median_last:.3f} at unit {self.last_unit}; mean per-learner change {self.mean_change:+.3f}, "
                f"{self.improved} of {self.n} learners improved; paired t-test p = {format_p(self.p_paired)}")
        return text + "."

    def against_motionless(self, motionless: float | None) -> str:
        """Where the learners' median at the last unit stands against the motionless path's
        similarity on the same episodes: improving on an untrained network that sits in a corner is
        not yet tracking the target. Empty when either number is missing."""
        if motionless is None or self.median_last is None:
            return ""
        side = "above" if self.median_last > motionless else "not above"
        return (f" At unit {self.last_unit} the median ({self.median_last:.3f}) is {side} the motionless "
                f"path's similarity ({motionless:.3f}).")

    def slope_line(self, label: str) -> str:
        """The second line: the per-learner slopes."""
        if self.p_slope is None or self.median_slope is None:
            return f"{label}, slope: cannot be tested — {self.reason or 'the slopes have no spread'}."
        return (f"{label}, slope: median per-learner slope {self.median_slope:+.4f} similarity per game unit "
                f"over units 0..{self.last_unit}; one-sample t-test p = {format_p(self.p_slope)}.")


def _untestable(condition: str, n: int, last_unit: int, reason: str, matrix: NDArray[np.float64] | None = None) -> LearningVerdict:
    first = last = change = None
    if matrix is not None and matrix.shape[0]:
        first, last = float(np.median(matrix[:, 0])), float(np.median(matrix[:, -1]))
        change = float(np.mean(matrix[:, -1] - matrix[:, 0]))
    improved = 0 if matrix is None else int(np.sum(matrix[:, -1] > matrix[:, 0]))
    return LearningVerdict(condition, n, last_unit, first, last, change, improved, None, None, None,
                           "cannot be tested", reason)


def learning_verdict(condition: str, units: list[int], matrix: NDArray[np.float64]) -> LearningVerdict:
    """The verdict of one condition from its per-learner matrix ``(n_learners, len(units))`` over
    ``units`` (which must start with 0 for a test; see the module docstring)."""
    matrix = np.asarray(matrix, dtype=np.float64)
    last_unit = units[-1] if units else 0
    n = matrix.shape[0]
    if not units or units[0] != 0:
        return _untestable(condition, n, last_unit, "the run has no unit-0 (untrained) snapshot to compare with")
    if len(units) < 2:
        return _untestable(condition, n, last_unit, "the run has no trained game unit")
    if n < 2:
        return _untestable(condition, n, last_unit, f"{n} learner(s) with every unit: a paired test needs at least 2",
                           matrix)
    change = matrix[:, -1] - matrix[:, 0]
    if np.ptp(change) <= SPREAD_TOLERANCE:  # rounding noise is no spread: t would be meaningless
        return _untestable(condition, n, last_unit, f"every learner changed by exactly {change[0]:+.3f}: "
                           "the paired differences have no spread", matrix)
    p_paired = float(stats.ttest_rel(matrix[:, -1], matrix[:, 0]).pvalue)
    x = np.asarray(units, dtype=np.float64)
    slopes = np.polyfit(x, matrix.T, 1)[0]
    p_slope = float(stats.ttest_1samp(slopes, 0.0).pvalue) if np.ptp(slopes) > SPREAD_TOLERANCE else None
    mean_change = float(np.mean(change))
    if math.isfinite(p_paired) and p_paired < ALPHA:
        verdict = "learned" if mean_change > 0 else "got worse"
    else:
        verdict = "no significant change"
    return LearningVerdict(
        condition, n, last_unit, float(np.median(matrix[:, 0])), float(np.median(matrix[:, -1])), mean_change,
        int(np.sum(change > 0)), p_paired, float(np.median(slopes)), p_slope, verdict,
        "" if p_slope is not None else "every learner has the same slope",
    )


__all__ = ["ALPHA", "SLOPE_NAME", "TEST_NAME", "LearningVerdict", "learning_verdict"]
