"""The hypothesis registry: H1–H4 and those of plugins, one protocol (:mod:`.protocol`).

Where to add a hypothesis: a module in this package with a ``HYPOTHESIS`` object and one line in
:data:`conbots_cli.analysis.hypotheses.registry.BUILTINS`; a third party implements the hook
``conbots_hypotheses`` (:mod:`conbots_cli.analysis.hookspecs`).
"""

from conbots_cli.analysis.hypotheses.protocol import (
    Hypothesis,
    HypothesisOptions,
    HypothesisResult,
    PerUnitResult,
    stats_options,
)
from conbots_cli.analysis.hypotheses.registry import BUILTINS, HypothesisRegistry, get_hypotheses
from conbots_cli.analysis.hypotheses.report import HypothesesReport, hypotheses_report, run_hypotheses

__all__ = [
    "BUILTINS",
    "HypothesesReport",
    "Hypothesis",
    "HypothesisOptions",
    "HypothesisRegistry",
    "HypothesisResult",
    "PerUnitResult",
    "get_hypotheses",
    "hypotheses_report",
    "run_hypotheses",
    "stats_options",
]
