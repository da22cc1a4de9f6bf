"""The paper's hypothesis tests H1–H4 on per-learner, per-unit scores.

Input convention
----------------
For one task and one condition, ``scores`` is a 2-D array of shape ``(n_learners, n_units)``:
row ``i`` is learner ``i`` (one seed), column ``j`` is game unit ``j + 1`` (units are numbered
``1..U``), and the value is the mean similarity over that unit's evaluation episodes (higher is
better, on the project's ``[0, 1]`` scale). The two conditions are passed as ``conn`` (learners
connected to the virtual teacher, the paper's "+") and ``alone`` (not connected, "−"). They must
have the same number of units; their numbers of learners may differ. Values must be finite.

Sign and direction conventions
------------------------------
* Every difference, t statistic, confidence interval and Cohen's d is **connected minus not
  connected** (``conn − alone``). The paper prints positive t for H3 and H4, where the connected
  mean is the lower one; it reports magnitudes. Here those t values are negative.
* ``p_value`` is two-sided. ``p_one_sided`` tests the paper's direction "connected is better":
  ``conn > alone`` for H1 (scores) and H2 (AUC); ``conn < alone`` for H3 (first crossing unit:
  earlier is better) and H4 (spread across learners: lower is better). ``TestResult.alternative``
  names the direction ("greater" or "less", in scipy's vocabulary for ``conn`` versus ``alone``).

The t-test
----------
``scipy.stats.ttest_ind(conn, alone, equal_var=...)``: Welch's t-test by default (unequal
variances, Welch–Satterthwaite degrees of freedom), Student's t-test with ``equal_var=True``
(pooled variance, ``n+ + n− − 2`` degrees of freedom). The name of the test used is stored in
every result. The confidence interval of the mean difference is scipy's
``TtestResult.confidence_interval(confidence)`` of the two-sided test, so it uses the same
degrees of freedom as the test.

Cohen's d
---------
``d = (mean+ − mean−) / s_p`` with the pooled standard deviation
``s_p = sqrt(((n+ − 1) s+² + (n− − 1) s−²) / (n+ + n− − 2))`` and ``s`` the sample standard
deviations (ddof = 1). This pooled-sd d is reported whichever t-test is used. When ``s_p = 0``
(both groups constant): ``d = nan`` if the means are equal, ``±inf`` if they differ.

Outlier rules (``outliers=``)
-----------------------------
* ``"none"`` (default): every value is used.
* ``"tukey"``: in each group separately, and for each test separately (each unit of H1, the AUC
  values of H2, the first-crossing units of H3, the SD series of H4), values outside
  ``[Q1 − 1.5·IQR, Q3 + 1.5·IQR]`` are dropped before the test and before the group descriptives
  are computed. Quartiles are ``numpy.percentile`` with its default linear interpolation. The
  numbers dropped are reported (``n_dropped_conn``, ``n_dropped_alone``).

Degenerate inputs (never an exception; ``nan`` plus a note in ``notes``)
-----------------------------------------------------------------------
* Fewer than 2 values in a group (e.g. one learner per condition): the t-test is not computed;
  statistic, df, p-values, CI and d are ``nan``. The same rule is used for Student's test.
* Both groups constant and equal: ``t = 0/0`` is undefined; statistic, p-values, CI and d are
  ``nan``. Constancy is detected exactly (all values identical), not through a computed variance,
  because the mean of identical floats can be off by an ulp: scipy 1.17 gives
  ``ttest_ind([0.1]*10, [0.1]*7)`` a finite t ≈ 2.97 (p ≈ 0.01) from round-off, and scipy's
  handling of zero-variance samples has changed between versions.
* Both groups constant with different values: zero standard error and non-zero difference;
  reported as complete separation: ``t = ±inf``, two-sided ``p = 0``, one-sided ``p`` 0 or 1,
  ``d = ±inf``, CI ``[diff, diff]``; Welch's df is ``nan`` (0/0), Student's is ``n+ + n− − 2``.
* One group constant, the other not: the test is well defined and computed by scipy; a note says
  which group has zero variance.

JSON
----
``to_dict()`` returns only ``str``, ``int``, ``float``, ``bool``, ``None``, lists and dicts. Non-finite
floats are written as the strings ``"nan"``, ``"inf"`` and ``"-inf"``, so ``json.dumps(...,
allow_nan=False)`` succeeds and ``float(value)`` reads every numeric field back. ``None`` means
"not applicable" (e.g. ``unit`` outside H1), never "not a number".
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate
from scipy import stats as sps

from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.jsonsafe import json_float
from conbots_cli.runtime.text import format_number

OutlierRule = Literal["none", "tukey"]
Alternative = Literal["greater", "less"]

OUTLIER_RULES: tuple[str, ...] = ("none", "tukey")
TUKEY_K: float = 1.5
DEFAULT_CONFIDENCE: float = 0.95
REPORT_FORMAT: str = "conbots.hypotheses/1"

__all__ = [
    "DEFAULT_CONFIDENCE",
    "H4Result",
    "OUTLIER_RULES",
    "REPORT_FORMAT",
    "StatsInputError",
    "TestResult",
    "Trend",
    "compare",
    "first_crossing",
    "h1_per_unit",
    "h2_auc",
    "h3_first_crossing",
    "h4_variability",
    "check_outliers",
    "check_pair",
    "learner_auc",
    "ttest_name",
    "tukey_filter",
    "unit_sd",
]


class StatsInputError(ConbotsError, ValueError):
    """Bad input to a statistics function (wrong shape, non-finite value, unknown option).

    A :class:`ValueError` for library callers and a :class:`ConbotsError` for the CLI (one line,
    exit code 2).
    """


# --------------------------------------------------------------------------------------------
# results


def _json_opt_float(x: float | None) -> float | str | None:
    return None if x is None else json_float(x)


def _fmt(x: float, spec: str) -> str:
    """A float for a summary line (:func:`conbots_cli.runtime.text.format_number`)."""
    return format_number(x, spec)


@dataclass(frozen=True)
class TestResult:
    """One two-sample t-test between the connected (+) and not connected (−) groups.

    All differences are ``conn − alone``. Descriptives (means, medians, sds with ddof = 1, n) are
    those of the samples the test saw, i.e. after the outlier rule. ``p_value`` is two-sided;
    ``p_one_sided`` is for ``alternative`` ("greater": conn > alone; "less": conn < alone), the
    direction in which the connected learners are better for this hypothesis.
    """

    __test__: ClassVar[bool] = False  # not a pytest test class despite the name

    hypothesis: str
    test: str
    alternative: str
    statistic: float
    df: float
    p_value: float
    p_one_sided: float
    mean_conn: float
    mean_alone: float
    median_conn: float
    median_alone: float
    sd_conn: float
    sd_alone: float
    n_conn: int
    n_alone: int
    mean_diff: float
    cohens_d: float
    ci_low: float
    ci_high: float
    confidence: float
    outliers: str
    n_dropped_conn: int
    n_dropped_alone: int
    notes: tuple[str, ...] = ()
    unit: int | None = None
    """H1: the game unit (1-based) tested; ``None`` otherwise."""
    threshold: float | None = None
    """H3: the threshold θ (a unit counts when its score is strictly greater)."""
    censored_value: int | None = None
    """H3: the value given to a learner that never exceeds θ (``U + 1``)."""
    n_censored_conn: int | None = None
    """H3: connected learners that never exceed θ (counted over all learners, before outliers)."""
    n_censored_alone: int | None = None
    """H3: not connected learners that never exceed θ (over all learners, before outliers)."""

    @property
    def label(self) -> str:
        """``"H1 unit 3"`` for a per-unit test, else the hypothesis name."""
        return self.hypothesis if self.unit is None else f"{self.hypothesis} unit {self.unit}"

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict of every field (non-finite floats as strings, see module)."""
        return {
            "hypothesis": self.hypothesis,
            "label": self.label,
            "test": self.test,
            "alternative": self.alternative,
            "statistic": json_float(self.statistic),
            "df": json_float(self.df),
            "p_value": json_float(self.p_value),
            "p_one_sided": json_float(self.p_one_sided),
            "mean_conn": json_float(self.mean_conn),
            "mean_alone": json_float(self.mean_alone),
            "median_conn": json_float(self.median_conn),
            "median_alone": json_float(self.median_alone),
            "sd_conn": json_float(self.sd_conn),
            "sd_alone": json_float(self.sd_alone),
            "n_conn": int(self.n_conn),
            "n_alone": int(self.n_alone),
            "mean_diff": json_float(self.mean_diff),
            "cohens_d": json_float(self.cohens_d),
            "ci_low": json_float(self.ci_low),
            "ci_high": json_float(self.ci_high),
            "confidence": float(self.confidence),
            "outliers": self.outliers,
            "n_dropped_conn": int(self.n_dropped_conn),
            "n_dropped_alone": int(self.n_dropped_alone),
            "notes": list(self.notes),
            "unit": self.unit,
            "threshold": _json_opt_float(self.threshold),
            "censored_value": self.censored_value,
            "n_censored_conn": self.n_censored_conn,
            "n_censored_alone": self.n_censored_alone,
        }

    def summary(self) -> str:
        """One line in the paper's style, e.g. ``H2: t=6.58, μ+=4.971, μ−=2.975, p=3.1e-06 (…)``."""
        extra = f"{self.test}, n+={self.n_conn}, n−={self.n_alone}"
        if self.n_censored_conn is not None:
            extra += f", censored+={self.n_censored_conn}, censored−={self.n_censored_alone}"
        if self.n_dropped_conn or self.n_dropped_alone:
            extra += f", dropped+={self.n_dropped_conn}, dropped−={self.n_dropped_alone}"
        line = (
            f"{self.label}: t={_fmt(self.statistic, '.2f')}, μ+={_fmt(self.mean_conn, '.3f')}, "
            f"μ−={_fmt(self.mean_alone, '.3f')}, p={_fmt(self.p_value, '.3g')} ({extra})"
        )
        if self.notes:
            line += " [" + "; ".join(self.notes) + "]"
        return line

    # the hypothesis-result protocol (:class:`conbots_cli.analysis.hypotheses.HypothesisResult`)
    def tests(self) -> tuple[TestResult, ...]:
        """This test alone."""
        return (self,)

    def to_json(self) -> dict[str, Any]:
        """:meth:`to_dict`."""
        return self.to_dict()

    def summary_lines(self) -> list[str]:
        """:meth:`summary` as a one-line list."""
        return [self.summary()]


@dataclass(frozen=True)
class Trend:
    """Least-squares line of a per-unit series against the unit number (``scipy.stats.linregress``).

    ``p_value`` is two-sided (slope ≠ 0); ``p_decreasing`` is one-sided (slope < 0). With 2 points
    the fit is exact and has no residual degrees of freedom, so both p-values are ``nan`` (scipy
    would report 0); with fewer than 2 points everything is ``nan``.
    """

    slope: float
    intercept: float
    rvalue: float
    p_value: float
    p_decreasing: float
    stderr: float
    n_units: int
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict (non-finite floats as strings)."""
        return {
            "slope": json_float(self.slope),
            "intercept": json_float(self.intercept),
            "rvalue": json_float(self.rvalue),
            "p_value": json_float(self.p_value),
            "p_decreasing": json_float(self.p_decreasing),
            "stderr": json_float(self.stderr),
            "n_units": int(self.n_units),
            "notes": list(self.notes),
        }


@dataclass(frozen=True)
class H4Result:
    """H4: spread across learners after the convergence unit, and its trend over units.

    ``units`` are the game units ``> convergence_unit`` (1-based). ``sd_conn[k]`` /
    ``sd_alone[k]`` is the sample standard deviation (ddof = 1) across that condition's learners
    of the scores at ``units[k]`` (all learners; the outlier rule, if any, applies to the SD series
    in ``test`` only). ``test`` is the t-test between the two SD series (better = lower, so
    ``alternative == "less"``); its ``mean_conn`` / ``mean_alone`` are the paper's μSD+ / μSD−.
    ``trend_conn`` / ``trend_alone`` regress each full SD series on the unit number.
    """

    convergence_unit: int
    units: tuple[int, ...]
    ddof: int
    sd_conn: tuple[float, ...]
    sd_alone: tuple[float, ...]
    test: TestResult
    trend_conn: Trend
    trend_alone: Trend
    notes: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-serialisable dict (non-finite floats as strings)."""
        return {
            "hypothesis": "H4",
            "convergence_unit": int(self.convergence_unit),
            "units": [int(u) for u in self.units],
            "ddof": int(self.ddof),
            "sd_conn": [json_float(v) for v in self.sd_conn],
            "sd_alone": [json_float(v) for v in self.sd_alone],
            "test": self.test.to_dict(),
            "trend_conn": self.trend_conn.to_dict(),
            "trend_alone": self.trend_alone.to_dict(),
            "notes": list(self.notes),
        }

    def summary(self) -> str:
        """One line: ``H4: t=…, μSD+=…, μSD−=…, p=…; slope+=… (p=…), slope−=… (p=…)``."""
        t = self.test
        notes = list(self.notes) + [n for n in t.notes if n not in self.notes]
        return (
            f"H4 (units {_units_text(self.units)}): t={_fmt(t.statistic, '.2f')}, "
            f"μSD+={_fmt(t.mean_conn, '.3f')}, μSD−={_fmt(t.mean_alone, '.3f')}, "
            f"p={_fmt(t.p_value, '.3g')} ({t.test}); "
            f"slope+={_fmt(self.trend_conn.slope, '.3g')} (p={_fmt(self.trend_conn.p_value, '.3g')}), "
            f"slope−={_fmt(self.trend_alone.slope, '.3g')} (p={_fmt(self.trend_alone.p_value, '.3g')})"
            + (" [" + "; ".join(notes) + "]" if notes else "")
        )

    # the hypothesis-result protocol (:class:`conbots_cli.analysis.hypotheses.HypothesisResult`)
    def tests(self) -> tuple[TestResult, ...]:
        """The t-test between the two SD series."""
        return (self.test,)

    def to_json(self) -> dict[str, Any]:
        """:meth:`to_dict`."""
        return self.to_dict()

    def summary_lines(self) -> list[str]:
        """:meth:`summary` as a one-line list."""
        return [self.summary()]


def _units_text(units: Sequence[int]) -> str:
    if not units:
        return "none"
    if len(units) == 1:
        return str(units[0])
    return f"{units[0]}–{units[-1]}"


# --------------------------------------------------------------------------------------------
# input checks and per-learner reductions


def ttest_name(equal_var: bool) -> str:
    """``"Student's t-test"`` if ``equal_var`` else ``"Welch's t-test"``."""
    return "Student's t-test" if equal_var else "Welch's t-test"


def _scores(name: str, x: ArrayLike) -> NDArray[np.float64]:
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
    c = _scores("conn", conn)
    a = _scores("alone", alone)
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


def learner_auc(scores: ArrayLike) -> NDArray[np.float64]:
    """Area under each learner's score curve, shape ``(n_learners,)``.

    Trapezoid rule over the units with unit spacing 1 (``scipy.integrate.trapezoid(scores,
    dx=1, axis=1)``): the curve runs from unit 1 to unit U, so the maximum area of a perfect
    learner (score 1 everywhere) is ``U − 1``. A single unit gives area 0.
    """
    s = _scores("scores", scores)
    return np.asarray(integrate.trapezoid(s, dx=1.0, axis=1), dtype=np.float64)


def first_crossing(scores: ArrayLike, threshold: float) -> NDArray[np.int64]:
    """First game unit (1-based) whose score is strictly greater than ``threshold``, per learner.

    Returns shape ``(n_learners,)``; a learner whose score never exceeds the threshold gets
    ``U + 1`` (censored: "not within the run").
    """
    s = _scores("scores", scores)
    th = float(threshold)
    if not math.isfinite(th):
        raise StatsInputError(f"threshold: expected a finite number, got {threshold!r}")
    above = s > th
    first = np.argmax(above, axis=1) + 1
    return np.where(above.any(axis=1), first, s.shape[1] + 1).astype(np.int64)


def unit_sd(scores: ArrayLike, ddof: int = 1) -> NDArray[np.float64]:
    """Standard deviation across learners at each unit, shape ``(n_units,)`` (default ddof = 1).

    A unit where all learners have the same score gets exactly 0. With ``n_learners <= ddof`` the
    result is all ``nan``.
    """
    s = _scores("scores", scores)
    if s.shape[0] <= ddof:
        return np.full(s.shape[1], np.nan)
    with np.errstate(invalid="ignore"):
        sd = np.std(s, axis=0, ddof=ddof)
    sd[np.all(s == s[0], axis=0)] = 0.0
    return sd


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


def _is_constant(x: NDArray[np.float64]) -> bool:
    return x.size > 0 and bool(np.all(x == x[0]))


def _var(x: NDArray[np.float64]) -> float:
    """Sample variance (ddof = 1); exactly 0 for identical values; nan for fewer than 2."""
    if x.size < 2:
        return math.nan
    if _is_constant(x):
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
    if _is_constant(x):  # exact: the mean of identical floats can be off by an ulp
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
    elif _is_constant(c) and _is_constant(a):
        df = float(n1 + n2 - 2) if equal_var else nan
        if diff == 0.0:
            out_notes.append(
                f"both groups constant and equal (all {_fmt(m1, '.6g')}): t is undefined (0/0)"
            )
        else:
            stat = math.copysign(math.inf, diff)
            p = 0.0
            p1 = 0.0 if (diff > 0) == (alternative == "greater") else 1.0
            lo = hi = diff
            out_notes.append(
                f"both groups constant with different values ({_fmt(m1, '.6g')} vs "
                f"{_fmt(m2, '.6g')}): zero variance, complete separation, t={_fmt(stat, '')}"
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
            if _is_constant(grp):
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


# --------------------------------------------------------------------------------------------
# the four hypotheses


def h1_per_unit(
    conn: ArrayLike,
    alone: ArrayLike,
    *,
    equal_var: bool = False,
    outliers: OutlierRule = "none",
    confidence: float = DEFAULT_CONFIDENCE,
) -> list[TestResult]:
    """H1: one t-test per game unit on the learners' scores (better = higher).

    ``conn``, ``alone``: shape ``(n_learners, U)``. Returns ``U`` results, ``results[j].unit ==
    j + 1``. The paper's Tables 2–3 list the per-unit medians (``median_conn``,
    ``median_alone``) and the p-values (``p_value``). No correction for multiple comparisons is
    applied (the paper applies none).
    """
    c, a = check_pair(conn, alone)
    return [
        compare(
            c[:, j],
            a[:, j],
            hypothesis="H1",
            alternative="greater",
            equal_var=equal_var,
            outliers=outliers,
            confidence=confidence,
            unit=j + 1,
        )
        for j in range(c.shape[1])
    ]


def h2_auc(
    conn: ArrayLike,
    alone: ArrayLike,
    *,
    equal_var: bool = False,
    outliers: OutlierRule = "none",
    confidence: float = DEFAULT_CONFIDENCE,
) -> TestResult:
    """H2: t-test on each learner's area under its score curve (better = higher).

    The area is :func:`learner_auc` (trapezoid, unit spacing 1, units 1..U, so at most
    ``U − 1``); the paper's μAUC ≈ 5.0 / 3.0 for 7 FC units and 3.6 / 2.5 for 6 WESL units fit
    this convention.
    """
    c, a = check_pair(conn, alone)
    notes = [] if c.shape[1] >= 2 else ["a single unit has area 0; AUC needs at least 2 units"]
    return compare(
        learner_auc(c),
        learner_auc(a),
        hypothesis="H2",
        alternative="greater",
        equal_var=equal_var,
        outliers=outliers,
        confidence=confidence,
        notes=notes,
    )


def h3_first_crossing(
    conn: ArrayLike,
    alone: ArrayLike,
    threshold: float,
    *,
    equal_var: bool = False,
    outliers: OutlierRule = "none",
    confidence: float = DEFAULT_CONFIDENCE,
) -> TestResult:
    """H3: t-test on the first unit whose score is strictly greater than ``threshold``.

    Per learner :func:`first_crossing`; a learner that never exceeds the threshold is counted at
    ``U + 1`` (censored). Better = lower (earlier), so ``alternative == "less"``. The result
    carries ``threshold``, ``censored_value = U + 1`` and the number of censored learners per group
    (over all learners, before the outlier rule; note that Tukey's rule may drop censored values
    as outliers). If every learner in both groups is censored, both groups equal ``U + 1`` and
    there is no difference to test (t and p are nan, with a note).
    """
    c, a = check_pair(conn, alone)
    u = c.shape[1]
    fc, fa = first_crossing(c, threshold), first_crossing(a, threshold)
    cens_c = int(np.count_nonzero(fc == u + 1))
    cens_a = int(np.count_nonzero(fa == u + 1))
    notes: list[str] = []
    if cens_c == fc.size and cens_a == fa.size:
        notes.append(
            f"no learner in either group exceeds θ={float(threshold):g} within {u} units "
            f"(all censored at {u + 1}): no difference"
        )
    elif cens_c or cens_a:
        notes.append(
            f"censored at U+1={u + 1}: {cens_c}/{fc.size} connected, {cens_a}/{fa.size} not "
            "connected (the mean first crossing is then a lower bound)"
        )
    res = compare(
        fc,
        fa,
        hypothesis="H3",
        alternative="less",
        equal_var=equal_var,
        outliers=outliers,
        confidence=confidence,
        notes=notes,
    )
    return replace(
        res,
        threshold=float(threshold),
        censored_value=u + 1,
        n_censored_conn=cens_c,
        n_censored_alone=cens_a,
    )


def _trend(units: NDArray[np.float64], sd: NDArray[np.float64]) -> Trend:
    n = int(units.size)
    nan = math.nan
    if n < 2 or not np.all(np.isfinite(sd)):
        why = (
            f"trend needs at least 2 units, got {n}"
            if n < 2
            else "SD undefined (fewer than 2 learners)"
        )
        return Trend(nan, nan, nan, nan, nan, nan, n, (why,))
    notes: list[str] = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        res = sps.linregress(units, sd)
        res_less = sps.linregress(units, sd, alternative="less")
    slope, intercept = float(res.slope), float(res.intercept)
    rvalue, p, p_less = float(res.rvalue), float(res.pvalue), float(res_less.pvalue)
    se = float(res.stderr)
    if n == 2:
        p = p_less = se = nan
        notes.append("trend p-value needs at least 3 units (2 points fit exactly)")
    elif _is_constant(sd):
        slope, rvalue, p, p_less, se = 0.0, nan, nan, nan, nan
        notes.append("SD constant over units: slope 0, p undefined")
    return Trend(slope, intercept, rvalue, p, p_less, se, n, tuple(notes))


def h4_variability(
    conn: ArrayLike,
    alone: ArrayLike,
    convergence_unit: int,
    *,
    equal_var: bool = False,
    outliers: OutlierRule = "none",
    confidence: float = DEFAULT_CONFIDENCE,
) -> H4Result:
    """H4: spread across learners after convergence, lower and decreasing when connected.

    For each unit ``u > convergence_unit`` (1-based; ``convergence_unit = 0`` uses all units)
    and each condition, the standard deviation across learners (:func:`unit_sd`, ddof = 1). Then a
    t-test between the two conditions' SD series (the samples are the per-unit SDs; better =
    lower, ``alternative == "less"``; the outlier rule applies to these series), and a
    ``scipy.stats.linregress`` of each condition's SD on the unit number (the "further decreases"
    half of H4: a negative slope; ``Trend.p_decreasing`` is its one-sided p). With fewer than 2
    units after the convergence unit the test and the trends are nan with a note.
    """
    c, a = check_pair(conn, alone)
    u = c.shape[1]
    if isinstance(convergence_unit, bool) or int(convergence_unit) != convergence_unit:
        raise StatsInputError(f"convergence_unit: expected an integer, got {convergence_unit!r}")
    cu = int(convergence_unit)
    if cu < 0:
        raise StatsInputError(f"convergence_unit: expected >= 0 (units are 1..{u}), got {cu}")
    units = np.arange(cu + 1, u + 1)
    sd_c = unit_sd(c)[cu:]
    sd_a = unit_sd(a)[cu:]
    notes: list[str] = []
    if units.size < 2:
        notes.append(
            f"only {units.size} unit(s) after convergence unit {cu} (U={u}); "
            "H4 needs at least 2"
        )
    for label, s in (("connected", c), ("not connected", a)):
        if s.shape[0] < 2:
            notes.append(f"SD across learners needs at least 2 learners ({label} has {s.shape[0]})")
    finite_c = sd_c[np.isfinite(sd_c)]
    finite_a = sd_a[np.isfinite(sd_a)]
    test = compare(
        finite_c,
        finite_a,
        hypothesis="H4",
        alternative="less",
        equal_var=equal_var,
        outliers=outliers,
        confidence=confidence,
    )
    fu = units.astype(np.float64)
    return H4Result(
        convergence_unit=cu,
        units=tuple(int(x) for x in units),
        ddof=1,
        sd_conn=tuple(float(x) for x in sd_c),
        sd_alone=tuple(float(x) for x in sd_a),
        test=test,
        trend_conn=_trend(fu, sd_c),
        trend_alone=_trend(fu, sd_a),
        notes=tuple(notes),
    )
