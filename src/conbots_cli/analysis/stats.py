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
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import integrate
from scipy import stats as sps

from conbots_cli.analysis.results import H4Result, TestResult, Trend
from conbots_cli.analysis.ttest import (
    DEFAULT_CONFIDENCE,
    OutlierRule,
    StatsInputError,
    check_pair,
    compare,
    is_constant,
    scores_matrix,
)

REPORT_FORMAT: str = "conbots.hypotheses/1"

__all__ = [
    "REPORT_FORMAT",
    "first_crossing",
    "h1_per_unit",
    "h2_auc",
    "h3_first_crossing",
    "h4_variability",
    "learner_auc",
    "unit_sd",
]


# --------------------------------------------------------------------------------------------
# per-learner reductions


def learner_auc(scores: ArrayLike) -> NDArray[np.float64]:
    """Area under each learner's score curve, shape ``(n_learners,)``.

    Trapezoid rule over the units with unit spacing 1 (``scipy.integrate.trapezoid(scores,
    dx=1, axis=1)``): the curve runs from unit 1 to unit U, so the maximum area of a perfect
    learner (score 1 everywhere) is ``U − 1``. A single unit gives area 0.
    """
    s = scores_matrix("scores", scores)
    return np.asarray(integrate.trapezoid(s, dx=1.0, axis=1), dtype=np.float64)


def first_crossing(scores: ArrayLike, threshold: float) -> NDArray[np.int64]:
    """First game unit (1-based) whose score is strictly greater than ``threshold``, per learner.

    Returns shape ``(n_learners,)``; a learner whose score never exceeds the threshold gets
    ``U + 1`` (censored: "not within the run").
    """
    s = scores_matrix("scores", scores)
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
    s = scores_matrix("scores", scores)
    if s.shape[0] <= ddof:
        return np.full(s.shape[1], np.nan)
    with np.errstate(invalid="ignore"):
        sd = np.std(s, axis=0, ddof=ddof)
    sd[np.all(s == s[0], axis=0)] = 0.0
    return sd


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
    never: str = "U+1",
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

    ``never`` is the code of a learner that never exceeds θ: ``"U+1"`` (default) or ``"U"`` (the
    paper's arithmetic: its H3 means are reached by coding "never" as the run's last unit, which
    also counts a learner first above θ at unit U as never). The t-test's answer depends on this
    code (issue 15); the log-rank test of :mod:`conbots_cli.analysis.valid_tests` does not.
    """
    c, a = check_pair(conn, alone)
    u = c.shape[1]
    if never not in ("U+1", "U"):
        raise StatsInputError(f"never: expected 'U+1' or 'U', got {never!r}")
    code = u + 1 if never == "U+1" else u
    fc, fa = first_crossing(c, threshold), first_crossing(a, threshold)
    cens_c = int(np.count_nonzero(fc == u + 1))
    cens_a = int(np.count_nonzero(fa == u + 1))
    fc, fa = np.minimum(fc, code), np.minimum(fa, code)
    notes: list[str] = []
    if cens_c == fc.size and cens_a == fa.size:
        notes.append(
            f"no learner in either group exceeds θ={float(threshold):g} within {u} units "
            f"(all censored at {code}): no difference"
        )
    elif cens_c or cens_a:
        notes.append(
            f"censored at {never}={code}: {cens_c}/{fc.size} connected, {cens_a}/{fa.size} not "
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
        censored_value=code,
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
    elif is_constant(sd):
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
