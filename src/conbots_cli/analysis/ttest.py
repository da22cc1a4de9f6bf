"""The two-sample t-test between the connected and the not connected learners, with its input
checks and outlier rule (conventions: :mod:`conbots_cli.analysis.stats`)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats as sps

from conbots_cli.analysis.results import TestResult
from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.text import format_number

OutlierRule = Literal["none", "tukey"]
Alternative = Literal["greater", "less"]

OUTLIER_RULES: tuple[str, ...] = ("none", "tukey")
TUKEY_K: float = 1.5
DEFAULT_CONFIDENCE: float = 0.95


class StatsInputError(ConbotsError, ValueError):
    """Bad input to a statistics function (wrong shape, non-finite value, unknown option).

    A :class:`ValueError` for library callers and a :class:`ConbotsError` for the CLI (one line,
    exit code 2).
    """


# --------------------------------------------------------------------------------------------
# input checks and per-learner reductions


def ttest_name(equal_var: bool) -> str:
    """``"Student's t-test"`` if ``equal_var`` else ``"Welch's t-test"``."""
    return "Student's t-test" if equal_var else "Welch's t-test"


def scores_matrix(name: str, x: ArrayLike) -> NDArray[np.float64]:
    """``x`` as a finite float array of shape ``(n_learners >= 1, n_units >= 1)``."""
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise StatsInputError(f"{name}: expected a numeric 2-D array (n_learners, n_units): {exc}")
    if a.ndim != 2:
        raise StatsInputError(
            f"{name}: expected a 2-D array (n_learners, n_units), got shape {a.shape}"
        )
    if a.shape[0] < 1 or a.shape[1] < 1:
        raise StatsInputError(
            f"{name}: expected at least one learner and one unit, got shape {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise StatsInputError(
            f"{name}: non-finite score at learner {int(bad[0])}, unit {int(bad[1]) + 1} "
            f"(shape {a.shape}); scores must be finite"
        )
    return a


def check_pair(conn: ArrayLike, alone: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``conn`` and ``alone`` as finite ``(n_learners, U)`` arrays with the same U."""
    c = scores_matrix("conn", conn)
    a = scores_matrix("alone", alone)
    if c.shape[1] != a.shape[1]:
        raise StatsInputError(
            f"conn and alone must have the same number of units: conn has shape {c.shape}, "
            f"alone has shape {a.shape} (n_learners, n_units)"
        )
    return c, a


def _sample(name: str, x: ArrayLike) -> NDArray[np.float64]:
    """``x`` as a finite 1-D float array (may be empty)."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim != 1:
        raise StatsInputError(f"{name}: expected a 1-D sample, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise StatsInputError(f"{name}: sample contains non-finite values")
    return a


def check_outliers(outliers: str) -> str:
    """``outliers`` if it names a rule of :data:`OUTLIER_RULES`, else :class:`StatsInputError`."""
    if outliers not in OUTLIER_RULES:
        raise StatsInputError(f"outliers: expected one of {OUTLIER_RULES}, got {outliers!r}")
    return outliers


def _check_confidence(confidence: float) -> float:
    c = float(confidence)
    if not 0.0 < c < 1.0:
        raise StatsInputError(f"confidence: expected a level strictly between 0 and 1, got {c}")
    return c


def tukey_filter(x: ArrayLike, k: float = TUKEY_K) -> tuple[NDArray[np.float64], int]:
    """Drop values outside ``[Q1 − k·IQR, Q3 + k·IQR]`` (Tukey's fences; default k = 1.5).

    Quartiles by ``numpy.percentile`` (linear interpolation). Returns the kept values (order
    preserved) and how many were dropped. Values on a fence are kept. An empty input is returned
    unchanged.
    """
    a = _sample("x", x)
    if a.size == 0:
        return a, 0
    q1, q3 = np.percentile(a, [25.0, 75.0])
    iqr = q3 - q1
    keep = (a >= q1 - k * iqr) & (a <= q3 + k * iqr)
    return a[keep], int(a.size - np.count_nonzero(keep))


# --------------------------------------------------------------------------------------------
# the two-sample comparison


def is_constant(x: NDArray[np.float64]) -> bool:
    return x.size > 0 and bool(np.all(x == x[0]))


def _var(x: NDArray[np.float64]) -> float:
    """Sample variance (ddof = 1); exactly 0 for identical values; nan for fewer than 2."""
    if x.size < 2:
        return math.nan
    if is_constant(x):
        return 0.0
    return float(np.var(x, ddof=1))


def _cohens_d(c: NDArray[np.float64], a: NDArray[np.float64]) -> float:
    n1, n2 = c.size, a.size
    if n1 < 2 or n2 < 2:
        return math.nan
    diff = _describe(c)[0] - _describe(a)[0]
    sp2 = ((n1 - 1) * _var(c) + (n2 - 1) * _var(a)) / (n1 + n2 - 2)
    if sp2 == 0.0:
        if diff == 0.0:
            return math.nan
        return math.copysign(math.inf, diff)
    return diff / math.sqrt(sp2)


def _describe(x: NDArray[np.float64]) -> tuple[float, float, float]:
    """Mean, median, sd (ddof = 1) with nan where undefined."""
    if x.size == 0:
        return math.nan, math.nan, math.nan
    if is_constant(x):  # exact: the mean of identical floats can be off by an ulp
        return float(x[0]), float(x[0]), math.sqrt(_var(x))
    return float(np.mean(x)), float(np.median(x)), math.sqrt(_var(x))


def compare(
    conn: ArrayLike,
    alone: ArrayLike,
    *,
    hypothesis: str,
    alternative: Alternative = "greater",
    equal_var: bool = False,
    outliers: OutlierRule = "none",
    confidence: float = DEFAULT_CONFIDENCE,
    unit: int | None = None,
    notes: Sequence[str] = (),
) -> TestResult:
    """Two-sample t-test of 1-D samples ``conn`` (+) against ``alone`` (−).

    ``alternative`` is the direction in which the connected group is better ("greater" or
    "less"), used for ``p_one_sided``. Applies the outlier rule to each group, then runs
    ``scipy.stats.ttest_ind(conn, alone, equal_var=equal_var)``; see the module docstring for
    the conventions and the degenerate cases. Extra ``notes`` are prepended to the result's notes.

    Longer than 60 lines on purpose: one linear pass (checks, outlier rule, descriptives, then exactly
    one of the three cases: too few values, both groups constant, scipy's test) that keeps the
    degenerate-case conventions of the module docstring side by side.
    """
    if alternative not in ("greater", "less"):
        raise StatsInputError(f"alternative: expected 'greater' or 'less', got {alternative!r}")
    rule = check_outliers(outliers)
    level = _check_confidence(confidence)
    c0 = _sample("conn", conn)
    a0 = _sample("alone", alone)
    if rule == "tukey":
        c, drop_c = tukey_filter(c0)
        a, drop_a = tukey_filter(a0)
    else:
        c, drop_c, a, drop_a = c0, 0, a0, 0

    name = ttest_name(equal_var)
    out_notes = list(notes)
    n1, n2 = int(c.size), int(a.size)
    m1, med1, s1 = _describe(c)
    m2, med2, s2 = _describe(a)
    diff = m1 - m2
    nan = math.nan
    stat = df = p = p1 = lo = hi = nan
    d = _cohens_d(c, a)

    if n1 < 2 or n2 < 2:
        out_notes.append(
            f"t-test needs at least 2 values per group (connected n={n1}, not connected n={n2})"
        )
    elif is_constant(c) and is_constant(a):
        df = float(n1 + n2 - 2) if equal_var else nan
        if diff == 0.0:
            out_notes.append(
                f"both groups constant and equal (all {format_number(m1, '.6g')}): t is undefined (0/0)"
            )
        else:
            stat = math.copysign(math.inf, diff)
            p = 0.0
            p1 = 0.0 if (diff > 0) == (alternative == "greater") else 1.0
            lo = hi = diff
            out_notes.append(
                f"both groups constant with different values ({format_number(m1, '.6g')} vs "
                f"{format_number(m2, '.6g')}): zero variance, complete separation, t={format_number(stat, '')}"
            )
    else:
        with warnings.catch_warnings():
            # scipy warns about precision loss when a group is (nearly) constant; that case is
            # well defined here (the other group carries the variance) and is noted below.
            warnings.simplefilter("ignore", RuntimeWarning)
            res = sps.ttest_ind(c, a, equal_var=equal_var)
            ci = res.confidence_interval(confidence_level=level)
            res1 = sps.ttest_ind(c, a, equal_var=equal_var, alternative=alternative)
        stat, p, df = float(res.statistic), float(res.pvalue), float(res.df)
        p1 = float(res1.pvalue)
        lo, hi = float(ci.low), float(ci.high)
        for label, grp in (("connected", c), ("not connected", a)):
            if is_constant(grp):
                out_notes.append(f"{label} group is constant (sd 0)")

    return TestResult(
        hypothesis=hypothesis,
        test=name,
        alternative=alternative,
        statistic=stat,
        df=df,
        p_value=p,
        p_one_sided=p1,
        mean_conn=m1,
        mean_alone=m2,
        median_conn=med1,
        median_alone=med2,
        sd_conn=s1,
        sd_alone=s2,
        n_conn=n1,
        n_alone=n2,
        mean_diff=diff,
        cohens_d=d,
        ci_low=lo,
        ci_high=hi,
        confidence=level,
        outliers=rule,
        n_dropped_conn=drop_c,
        n_dropped_alone=drop_a,
        notes=tuple(out_notes),
        unit=unit,
    )


__all__ = [
    "Alternative", "DEFAULT_CONFIDENCE", "OUTLIER_RULES", "OutlierRule", "StatsInputError", "TUKEY_K",
    "check_outliers", "check_pair", "compare", "is_constant", "scores_matrix", "ttest_name", "tukey_filter",
]
