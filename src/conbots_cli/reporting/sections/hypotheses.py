"""The hypothesis sections: the summary of verdicts, per-unit tables and the other hypotheses' rows.

Every registered hypothesis (:mod:`conbots_cli.analysis.hypotheses`) is shown: a column of the
summary table; a per-unit table when it tests each unit (H1), else a row of the table of the
others (H2–H4 and any a plugin adds).
"""

from __future__ import annotations

import math

from conbots_cli.analysis import paper_numbers
from conbots_cli.analysis.hypotheses import HypothesisRegistry, get_hypotheses
from conbots_cli.analysis.results import TestResult
from conbots_cli.reporting.document import Block, Bullets, Code, Para, Table
from conbots_cli.reporting.task_analysis import TaskAnalysis
from conbots_cli.runtime.text import format_number as num
from conbots_cli.runtime.text import format_p

ALPHA = 0.05


def verdict(result: TestResult) -> str:
    """Whether a test result supports its hypothesis at :data:`ALPHA` (two-sided p, right sign)."""
    t, p = float(result.statistic), float(result.p_value)
    if math.isnan(t) or math.isnan(p):
        return "not testable"
    better = t > 0 if result.alternative == "greater" else t < 0
    if better and p < ALPHA:
        return "supported"
    if better:
        return "same direction, not significant"
    return "opposite direction" + (" (significant)" if p < ALPHA else "")


def _ci(result: TestResult) -> str:
    return f"[{num(result.ci_low)}, {num(result.ci_high)}]"


def summary_table(analyses: list[TaskAnalysis], registry: HypothesisRegistry | None = None) -> Table:
    """One row per (task, modality), one column per hypothesis: its verdict (or units supported)."""
    hypotheses = list(registry or get_hypotheses())
    rows = []
    for a in analyses:
        h = a.hypotheses
        if h is None:
            rows.append((a.task.upper(), a.modality, "not testable", *["—"] * (len(hypotheses) - 1)))
            continue
        cells = []
        for hyp in hypotheses:
            tests = h.results[hyp.name].tests()
            if hyp.per_unit:
                supported = sum(verdict(r) == "supported" for r in tests)
                cells.append(f"{supported} / {len(tests)} units supported")
            else:
                cells.append(f"{verdict(tests[0])} (p {format_p(tests[0].p_value)})")
        rows.append((a.task.upper(), a.modality, *cells))
    return Table(("task", "modality", *(hyp.name for hyp in hypotheses)), tuple(rows),
                 f"Verdicts at α = {ALPHA}: 'supported' = connected better and two-sided p < α.")


def _unit_tests(a: TaskAnalysis, name: str) -> dict[int, TestResult]:
    if a.hypotheses is None or name not in a.hypotheses.results:
        return {}
    return {r.unit: r for r in a.hypotheses.results[name].tests() if r.unit is not None}


def _median(a: TaskAnalysis, condition: str, j: int, value: str = "similarity", spec: str = ".3f") -> str:
    present = a.similarity if value == "similarity" else a.distance
    return num(a.median(condition, j, value), spec) if condition in present else "—"


def per_unit_table(a: TaskAnalysis, name: str = "H1") -> Table:
    """The per-unit table of hypothesis ``name`` (H1: the paper's Tables 2–3 form)."""
    tests = _unit_tests(a, name)
    rows = []
    if a.baseline:
        rows.append((
            "0 (untrained)", num(a.baseline.get("alone")), num(a.baseline.get("connected")), "—", "—", "—", "—",
            num(a.baseline_distance.get("alone"), ".2f"), num(a.baseline_distance.get("connected"), ".2f"),
        ))
    for j, unit in enumerate(a.units):
        r = tests.get(j + 1)
        rows.append((
            str(unit), _median(a, "alone", j), _median(a, "connected", j),
            format_p(r.p_value) if r else "—", num(r.statistic, ".2f") if r else "—",
            num(r.cohens_d, ".2f") if r else "—", _ci(r) if r else "—",
            _median(a, "alone", j, "distance", ".2f"), _median(a, "connected", j, "distance", ".2f"),
        ))
    number = paper_numbers.table_number(name, a.task)
    form = f"in the form of the paper's Table {number}" if number else "in the form of the paper's Tables 2–3"
    options = a.hypotheses.options if a.hypotheses else None
    test = options.test if options else "t-test"
    outl = options.outliers if options else "none"
    return Table(
        ("game unit", "median not connected", "median connected", "p (two-sided)", "t", "Cohen's d",
         "95% CI of diff.", "median d_F not conn.", "median d_F conn."),
        tuple(rows),
        f"{name} on {a.task.upper()} ({a.modality}), {form}: median over learners of the per-learner mean "
        f"similarity (0–1, conbots scale) per game unit; {test}, outliers: {outl}; differences are "
        "connected − not connected; d_F = median raw Fréchet distance in board units.",
    )


def per_unit_summary(a: TaskAnalysis, name: str = "H1") -> str:
    """One sentence: at how many units hypothesis ``name`` is supported."""
    tests = list(_unit_tests(a, name).values())
    if not tests:
        return f"{name}: not testable."
    supported = [str(a.units[r.unit - 1]) for r in tests if verdict(r) == "supported"]
    return (f"{name}: connected significantly better (two-sided p < {ALPHA}) at {len(supported)} of {len(tests)} game "
            f"units" + (f" ({', '.join(supported)})" if supported else "") + ".")


def hypothesis_rows(a: TaskAnalysis, registry: HypothesisRegistry | None = None) -> Table:
    """One row per hypothesis that is not per-unit (H2–H4, …), from its main test."""
    h = a.hypotheses
    rows = []
    for hyp in registry or get_hypotheses():
        if hyp.per_unit or h is None or hyp.name not in h.results:
            continue
        result = h.results[hyp.name]
        r = result.tests()[0]
        extra = hyp.details(result)
        if r.n_dropped_conn or r.n_dropped_alone:
            extra += f"; dropped {r.n_dropped_conn}+ / {r.n_dropped_alone}−"
        if r.notes:
            extra += "; " + "; ".join(r.notes)
        rows.append((
            hyp.name, hyp.value_text(h.options), r.test, num(r.statistic, ".2f"), num(r.df, ".1f"),
            num(r.mean_conn), num(r.mean_alone), format_p(r.p_value), format_p(r.p_one_sided),
            num(r.cohens_d, ".2f"), _ci(r), f"{r.n_conn} / {r.n_alone}", r.outliers,
            verdict(r), extra.strip("; "),
        ))
    return Table(
        ("", "value per learner", "test", "t", "df", "μ+", "μ−", "p", "p one-sided", "Cohen's d", "95% CI",
         "n+ / n−", "outliers", "verdict (α = 0.05)", "details"),
        tuple(rows),
        f"H2–H4 on {a.task.upper()} ({a.modality}). t, d and CI are connected (+) − not connected (−); for H3 "
        "and H4 lower is better, so a supporting t is negative (the paper prints magnitudes). p is "
        "two-sided; 'p one-sided' tests 'connected is better'.",
    )


def analysis_blocks(a: TaskAnalysis, registry: HypothesisRegistry | None = None) -> list[Block]:
    """The blocks of one (task, modality): settings, per-unit tables, the other hypotheses, notes."""
    registry = registry or get_hypotheses()
    blocks: list[Block] = [Para(
        f"{a.episodes} evaluation episodes per unit; learners: {len(a.learners.get('connected', []))} connected, "
        f"{len(a.learners.get('alone', []))} not connected; H3 threshold θ = {a.threshold:g} and H4 convergence "
        f"unit {a.convergence_unit} from the {a.task} plugin.")]
    for hyp in registry:
        if hyp.per_unit:
            blocks.append(per_unit_table(a, hyp.name))
            blocks.append(Para(per_unit_summary(a, hyp.name)))
    if a.hypotheses:
        blocks.append(hypothesis_rows(a, registry))
        blocks.append(Code("\n".join(a.hypotheses.summary())))
    if a.notes:
        blocks.append(Bullets(tuple(f"note: {n}" for n in a.notes)))
    return blocks


__all__ = ["ALPHA", "analysis_blocks", "hypothesis_rows", "per_unit_summary", "per_unit_table", "summary_table",
           "verdict"]
