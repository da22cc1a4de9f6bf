"""Typed results of the statistics (:mod:`conbots_cli.analysis.stats`): a two-sample t-test, a
trend over units, and H4's spread result. Conventions (signs, p-values, JSON) are in
:mod:`conbots_cli.analysis.stats`; :meth:`to_dict` is the only place JSON is made.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from conbots_cli.runtime.jsonsafe import json_float
from conbots_cli.runtime.text import format_number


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



__all__ = ["H4Result", "TestResult", "Trend"]
