"""The section "The paper's published numbers beside this run's" (:mod:`conbots_cli.analysis.paper_numbers`)."""

from __future__ import annotations

from conbots_cli.analysis import paper_numbers
from conbots_cli.analysis.results import TestResult
from conbots_cli.reporting.document import Block, Heading, Para, Table
from conbots_cli.reporting.task_analysis import TaskAnalysis
from conbots_cli.runtime.text import format_number as num
from conbots_cli.runtime.text import format_p


def _run_median(a: TaskAnalysis, condition: str, j: int | None) -> str:
    """The run's mean over learners at unit position ``j``: the paper's table columns are means
    (the paper's μAUC is rebuilt from them, 4.969 vs 4.971), so means are compared with means."""
    if j is None or condition not in a.similarity or not a.similarity[condition].shape[0]:
        return "—"
    return num(float(a.similarity[condition][:, j].mean()))


def _h1_units(a: TaskAnalysis) -> dict[int, TestResult]:
    if a.hypotheses is None or "H1" not in a.hypotheses.results:
        return {}
    return {r.unit: r for r in a.hypotheses.results["H1"].tests() if r.unit is not None}


def h1_beside_paper(a: TaskAnalysis) -> Table:
    """The paper's Table 2 or 3 beside this run's H1 medians and p-values (run units past the
    paper's are appended)."""
    paper_rows = paper_numbers.H1_TABLES[a.task]
    h1 = _h1_units(a)
    run_units = {u: j for j, u in enumerate(a.units)}
    rows = []
    for pr in paper_rows:
        j = run_units.get(pr.unit)
        r = h1.get(j + 1) if j is not None else None
        rows.append((str(pr.unit), num(pr.not_connected), num(pr.connected), pr.p.text,
                     _run_median(a, "alone", j), _run_median(a, "connected", j), format_p(r.p_value) if r else "—"))
    for u, j in run_units.items():
        if u > len(paper_rows):
            r = h1.get(j + 1)
            rows.append((str(u), "—", "—", "—", _run_median(a, "alone", j), _run_median(a, "connected", j),
                         format_p(r.p_value) if r else "—"))
    return Table(
        ("game unit", "paper: not connected", "paper: connected", "paper: p", "run: not connected (mean)",
         "run: connected (mean)", "run: p"),
        tuple(rows),
        f"{a.task.upper()} H1: the paper's Table {paper_numbers.table_number('H1', a.task)} (paper's scale) beside "
        "this run (conbots scale): means over learners beside the paper's columns, which are means (its μAUC "
        "is their trapezoid area); run: p is the paper-compatible t-test's.",
    )


def lines_beside_paper(a: TaskAnalysis) -> Table:
    """The paper's H2–H4 lines beside this run's main test of each."""
    rows = []
    for name, table in paper_numbers.HYPOTHESIS_LINES.items():
        paper = table[a.task]
        result = a.hypotheses.results.get(name) if a.hypotheses else None
        r = result.tests()[0] if result is not None else None
        rows.append((
            name, paper.detail, num(paper.t, ".2f"), num(paper.mean_conn), num(paper.mean_alone), paper.p.text,
            num(r.statistic, ".2f") if r else "—", num(r.mean_conn) if r else "—",
            num(r.mean_alone) if r else "—", format_p(r.p_value) if r else "—",
        ))
    return Table(
        ("", "what", "paper: |t|", "paper: μ+", "paper: μ−", "paper: p", "run: t", "run: μ+", "run: μ−", "run: p"),
        tuple(rows),
        f"{a.task.upper()} H2–H4: the paper's lines (paper's scale, θ and t as printed) beside this run "
        f"(conbots scale, θ = {a.threshold:g}, t signed connected − not connected). The two θ differ on purpose: "
        "the paper's H3 threshold is on its own similarity scale, conbots' is on conbots' 0–1 scale "
        "(docs/scoring.md), where the task sets its own threshold (`conbots tasks` lists it; "
        "`conbots report --threshold TASK=θ` overrides it); the numbers compare in direction, not in value.",
    )


def paper_section(analyses: list[TaskAnalysis], run_modality: str | None) -> list[Block]:
    """The heading, the source and, per task the paper has numbers for (in the run's modality), the
    two comparison tables."""
    blocks: list[Block] = [
        Heading(2, "The paper's published numbers beside this run's"),
        Para(f"Source: {paper_numbers.CITATION}. {paper_numbers.SCALE_NOTE} The paper's Table 2 header "
             "says 'Mean' while its caption says median; its H3 and H4 t values are magnitudes."),
    ]
    for a in analyses:
        if a.task in paper_numbers.H1_TABLES and a.modality == (run_modality or a.modality):
            blocks.append(Heading(3, f"{a.task.upper()} ({a.modality}; the paper: LH)"))
            blocks += [h1_beside_paper(a), lines_beside_paper(a)]
    return blocks


__all__ = ["h1_beside_paper", "lines_beside_paper", "paper_section"]
