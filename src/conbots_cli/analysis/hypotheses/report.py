"""Every registered hypothesis on one task: a typed :class:`HypothesesReport` (JSON at the edge)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from numpy.typing import ArrayLike

from conbots_cli.analysis import stats, ttest
from conbots_cli.analysis.hypotheses.protocol import HypothesisOptions, HypothesisResult
from conbots_cli.analysis.hypotheses.registry import HypothesisRegistry, get_hypotheses

REPORT_FORMAT = stats.REPORT_FORMAT

GENERAL_CONVENTIONS: dict[str, str] = {
    "difference": "connected minus not connected (t, mean_diff, CI, Cohen's d)",
    "p_value": "two-sided; p_one_sided is for 'connected better' (alternative)",
    "cohens_d": "mean difference / pooled sd (ddof 1)",
}
NON_FINITE_CONVENTION = "nan/inf written as the strings 'nan', 'inf', '-inf'"


@dataclass(frozen=True)
class HypothesesReport:
    """The registered hypotheses on one task: ``results[name]`` per hypothesis, in report order.

    ``n_units`` is U (the columns of the score matrices), ``n_conn`` / ``n_alone`` the learners
    per condition; ``conventions`` says, per hypothesis name, what it tests.
    """

    task: str | None
    n_units: int
    n_conn: int
    n_alone: int
    options: HypothesisOptions
    results: Mapping[str, HypothesisResult]
    conventions: Mapping[str, str]

    def summary(self) -> list[str]:
        """Every hypothesis's summary lines, in report order."""
        return [line for result in self.results.values() for line in result.summary_lines()]

    def to_json(self) -> dict[str, Any]:
        """The ``conbots.hypotheses/1`` dict: ``format``, ``task``, ``n_units``, ``n_learners``,
        ``options``, ``conventions``, one entry per hypothesis name, ``summary``."""
        return {
            "format": REPORT_FORMAT,
            "task": self.task,
            "n_units": self.n_units,
            "n_learners": {"conn": self.n_conn, "alone": self.n_alone},
            "options": self.options.to_json(),
            "conventions": {**GENERAL_CONVENTIONS, **self.conventions, "non_finite": NON_FINITE_CONVENTION},
            **{name: result.to_json() for name, result in self.results.items()},
            "summary": self.summary(),
        }


def run_hypotheses(
    conn: ArrayLike,
    alone: ArrayLike,
    options: HypothesisOptions,
    *,
    task: str | None = None,
    registry: HypothesisRegistry | None = None,
) -> HypothesesReport:
    """Every hypothesis of ``registry`` (default :func:`get_hypotheses`) on the score matrices
    ``conn`` and ``alone`` (``(n_learners, n_units)``, the same U; checked by
    :class:`~conbots_cli.analysis.ttest.StatsInputError`)."""
    c, a = ttest.check_pair(conn, alone)
    ttest.check_outliers(options.outliers)
    registry = registry or get_hypotheses()
    results = {h.name: h.run(c, a, options) for h in registry}
    return HypothesesReport(task, int(c.shape[1]), int(c.shape[0]), int(a.shape[0]), options, results,
                            {h.name: h.convention for h in registry})


def hypotheses_report(
    conn: ArrayLike,
    alone: ArrayLike,
    *,
    threshold: float,
    convergence_unit: int,
    equal_var: bool = False,
    outliers: ttest.OutlierRule = "none",
    confidence: float = ttest.DEFAULT_CONFIDENCE,
    task: str | None = None,
) -> dict[str, Any]:
    """:func:`run_hypotheses` as one JSON-serialisable dict (:meth:`HypothesesReport.to_json`);
    ``json.dumps(report, allow_nan=False)`` always succeeds."""
    options = HypothesisOptions(float(threshold), int(convergence_unit), equal_var, outliers, confidence)
    return run_hypotheses(conn, alone, options, task=task).to_json()


__all__ = ["HypothesesReport", "hypotheses_report", "run_hypotheses"]
