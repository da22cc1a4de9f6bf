"""The paper's published numbers, as data, so that a report can print them beside a run's.

Source: H. Mulian, S. Shlomov, L. Limonad, A. Noccaro, S. Buscaglione, *Mimicking the Maestro:
Exploring the Efficacy of a Virtual AI Teacher in Fine Motor Skill Acquisition*, EAAI-24 (AAAI
2024). Section "Significance Tests" (H2–H4), section "Model Robustness" (the improvement summary),
appendix Tables 2–5. Every number below is copied from the paper's LaTeX source; nothing is
computed.

Read them with care:

* **A different scale.** The paper maps the Fréchet distance to a similarity in [0, 1] (1 = a
  perfect match) without saying how; it still calls the values "Frechet distance". conbots defines
  its own mapping (``docs/scoring.md``), so the paper's values and a conbots run's values are on
  *different scales*: compare directions, orders and effect sizes, not the values themselves.
* **Table 2's header says "Mean", its caption "median".** Table 3 (and both captions) say median;
  conbots prints medians for both tables and keeps this note.
* **p-values as printed.** Several are bounds (``<0.5·10⁻⁴``); :class:`PaperP` keeps the text, the
  number and whether it is a bound.
* **H3 and H4 t values are magnitudes.** The paper prints positive t where the connected mean is the
  lower one; conbots' t is connected minus not connected (negative there). See
  :mod:`conbots_cli.analysis.stats`.
* **The main experiment** is the LH modality, 10 learners per condition, 1500 steps per game unit,
  "after outlier removal" (the rule is not stated), FC evaluated on 50 episodes and WESL on 26.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

CITATION = (
    "H. Mulian, S. Shlomov, L. Limonad, A. Noccaro, S. Buscaglione: \"Mimicking the Maestro: "
    "Exploring the Efficacy of a Virtual AI Teacher in Fine Motor Skill Acquisition\", EAAI-24 "
    "(AAAI 2024); Significance Tests, Model Robustness, appendix Tables 2-5"
)
SCALE_NOTE = (
    "The paper's numbers are on the paper's own similarity scale (its mapping from the Fréchet "
    "distance to [0, 1] is not published); this run's numbers are on conbots' scale "
    "(docs/scoring.md). Compare directions and effect sizes, not values."
)

__all__ = [
    "CITATION",
    "H2",
    "H3",
    "H4",
    "H1_TABLES",
    "H1_TABLE_NUMBERS",
    "HYPOTHESIS_LINES",
    "ROBUSTNESS_TABLE_NUMBERS",
    "table_number",
    "PaperHypothesis",
    "PaperP",
    "PROTOCOL",
    "PaperUnitRow",
    "ROBUSTNESS_SUMMARY",
    "ROBUSTNESS_TABLES",
    "RobustnessRow",
    "SCALE_NOTE",
    "as_dict",
]


@dataclass(frozen=True)
class PaperP:
    """A p-value as the paper prints it: ``text`` (LaTeX-free), ``value`` and whether it is a bound."""

    text: str
    value: float
    upper_bound: bool = False


def _p(value: float) -> PaperP:
    return PaperP(f"{value:g}", value)


def _p_lt(value: float, text: str) -> PaperP:
    return PaperP(f"<{text}", value, upper_bound=True)


@dataclass(frozen=True)
class PaperUnitRow:
    """One row of Table 2 or 3: a game unit, the median score per condition and the H1 p-value."""

    unit: int
    not_connected: float
    connected: float
    p: PaperP


@dataclass(frozen=True)
class PaperHypothesis:
    """An H2–H4 line of the paper: t (a magnitude), the two means and p.

    ``mean_conn`` / ``mean_alone`` are μ+ / μ− (AUC for H2, first crossing unit for H3, standard
    deviation across learners for H4).
    """

    hypothesis: str
    task: str
    t: float
    mean_conn: float
    mean_alone: float
    p: PaperP
    detail: str = ""


@dataclass(frozen=True)
class RobustnessRow:
    """One row of Table 4 or 5: noise level ("variance" in the paper), noise type, game unit, and
    the score not connected / connected."""

    noise_level: float
    noise_type: str
    unit: int
    not_connected: float
    connected: float


#: Tables 2 (FC, 7 game units) and 3 (WESL, 6 game units): H1.
H1_TABLES: dict[str, tuple[PaperUnitRow, ...]] = {
    "fc": (
        PaperUnitRow(1, 0.235, 0.524, _p(0.016)),
        PaperUnitRow(2, 0.437, 0.794, _p_lt(0.5e-4, "0.5·10⁻⁴")),
        PaperUnitRow(3, 0.491, 0.814, _p_lt(0.0005, "0.0005")),
        PaperUnitRow(4, 0.427, 0.874, _p_lt(0.1e-5, "0.1·10⁻⁵")),
        PaperUnitRow(5, 0.53, 0.873, _p_lt(0.0005, "0.0005")),
        PaperUnitRow(6, 0.662, 0.906, _p(0.001)),
        PaperUnitRow(7, 0.617, 0.892, _p(0.005)),
    ),
    "wesl": (
        PaperUnitRow(1, 0.404, 0.5, _p(0.23)),
        PaperUnitRow(2, 0.51, 0.69, _p(0.0001)),
        PaperUnitRow(3, 0.487, 0.716, _p(0.0014)),
        PaperUnitRow(4, 0.537, 0.754, _p_lt(0.5e-4, "0.5·10⁻⁴")),
        PaperUnitRow(5, 0.528, 0.739, _p_lt(0.5e-6, "0.5·10⁻⁶")),
        PaperUnitRow(6, 0.56, 0.79, _p_lt(0.5e-5, "0.5·10⁻⁵")),
    ),
}

#: H2: t-test on the per-learner area under the score curve.
H2: dict[str, PaperHypothesis] = {
    "fc": PaperHypothesis("H2", "fc", 6.58, 4.971, 2.975, _p_lt(0.5e-5, "0.5·10⁻⁵"), "μ = mean AUC"),
    "wesl": PaperHypothesis("H2", "wesl", 7.31, 3.550, 2.544, _p_lt(0.5e-5, "0.5·10⁻⁵"), "μ = mean AUC"),
}

#: H3: t-test on the first game unit whose score exceeds θ (FC 0.9, WESL 0.75 on the paper's scale).
H3: dict[str, PaperHypothesis] = {
    "fc": PaperHypothesis(
        "H3", "fc", 6.20, 4.307, 9.692, _p_lt(0.5e-5, "0.5·10⁻⁵"), "θ = 0.9; μ = mean first crossing unit"
    ),
    "wesl": PaperHypothesis(
        "H3", "wesl", 15.84, 3.3, 10.0, _p_lt(0.5e-10, "0.5·10⁻¹⁰"), "θ = 0.75; μ = mean first crossing unit"
    ),
}

#: H4: t-test on the standard deviation across learners after convergence (FC unit 4, WESL unit 3).
H4: dict[str, PaperHypothesis] = {
    "fc": PaperHypothesis(
        "H4", "fc", 7.38, 0.07, 0.27, _p_lt(0.001, "0.001"), "convergence at unit 4; μ = mean SD"
    ),
    "wesl": PaperHypothesis(
        "H4", "wesl", 3.35, 0.036, 0.086, _p_lt(0.05, "0.05"), "convergence at unit 3; μ = mean SD"
    ),
}


#: The paper's H2–H4 lines by hypothesis name (a report prints them beside a run's results).
HYPOTHESIS_LINES: dict[str, dict[str, PaperHypothesis]] = {"H2": H2, "H3": H3, "H4": H4}

#: The numbers of the paper's tables per task: H1 (Tables 2–3) and robustness (Tables 4–5).
H1_TABLE_NUMBERS: dict[str, str] = {"fc": "2", "wesl": "3"}
ROBUSTNESS_TABLE_NUMBERS: dict[str, str] = {"fc": "4", "wesl": "5"}


def table_number(hypothesis: str, task: str) -> str | None:
    """The number of the paper's table of ``hypothesis`` (``"H1"`` or ``"robustness"``) on
    ``task``, e.g. ``"2"`` for H1 on FC; ``None`` when the paper has none."""
    numbers = {"H1": H1_TABLE_NUMBERS, "robustness": ROBUSTNESS_TABLE_NUMBERS}.get(hypothesis, {})
    return numbers.get(task)


def _rows(values: list[tuple[float, str, int, float, float]]) -> tuple[RobustnessRow, ...]:
    return tuple(RobustnessRow(*row) for row in values)


#: Tables 4 (FC) and 5 (WESL): robustness, noise level × type, reported at game units 4 and 5.
ROBUSTNESS_TABLES: dict[str, tuple[RobustnessRow, ...]] = {
    "fc": _rows([
        (4, "normal", 4, 0.62, 0.91), (4, "normal", 5, 0.63, 0.92),
        (4, "uniform", 4, 0.63, 0.92), (4, "uniform", 5, 0.62, 0.91),
        (6, "normal", 4, 0.67, 0.91), (6, "normal", 5, 0.71, 0.93),
        (6, "uniform", 4, 0.69, 0.91), (6, "uniform", 5, 0.72, 0.89),
        (8, "normal", 4, 0.61, 0.9), (8, "normal", 5, 0.65, 0.91),
        (8, "uniform", 4, 0.63, 0.89), (8, "uniform", 5, 0.69, 0.89),
        (10, "normal", 4, 0.61, 0.9), (10, "normal", 5, 0.7, 0.92),
        (10, "uniform", 4, 0.51, 0.9), (10, "uniform", 5, 0.7, 0.92),
    ]),
    "wesl": _rows([
        (4, "normal", 4, 0.48, 0.67), (4, "normal", 5, 0.55, 0.72),
        (4, "uniform", 4, 0.58, 0.73), (4, "uniform", 5, 0.58, 0.73),
        (6, "normal", 4, 0.56, 0.72), (6, "normal", 5, 0.54, 0.75),
        (6, "uniform", 4, 0.55, 0.7), (6, "uniform", 5, 0.56, 0.74),
        (8, "normal", 4, 0.56, 0.69), (8, "normal", 5, 0.59, 0.72),
        (8, "uniform", 4, 0.56, 0.68), (8, "uniform", 5, 0.58, 0.74),
        (10, "normal", 4, 0.57, 0.68), (10, "normal", 5, 0.56, 0.73),
        (10, "uniform", 4, 0.54, 0.68), (10, "uniform", 5, 0.6, 0.74),
    ]),
}

#: Section "Model Robustness": improvement of connected over not connected across all settings,
#: as printed (percent; "standard deviation" as printed, a fraction).
ROBUSTNESS_SUMMARY: dict[str, dict[str, float]] = {
    "fc": {"mean_improvement_pct": 25.8, "sd": 0.05, "max_improvement_pct": 39.0, "min_improvement_pct": 17.0},
    "wesl": {"mean_improvement_pct": 15.3, "sd": 0.025, "max_improvement_pct": 20.1, "min_improvement_pct": 11.0},
}

#: Thresholds and convergence units the paper uses (on its own scale).
PROTOCOL: dict[str, Any] = {
    "modality": "LH",
    "learners_per_condition": 10,
    "steps_per_unit": 1500,
    "evaluation_episodes": {"fc": 50, "wesl": 26},
    "h3_threshold": {"fc": 0.9, "wesl": 0.75},
    "h4_convergence_unit": {"fc": 4, "wesl": 3},
    "units_in_tables": {"fc": 7, "wesl": 6},
    "units_implied_by_h3": 10,
}


def as_dict() -> dict[str, Any]:
    """Everything above as plain JSON-ready data (for a report's ``report.json``)."""

    def p(x: PaperP) -> dict[str, Any]:
        return {"text": x.text, "value": x.value, "upper_bound": x.upper_bound}

    def hyp(h: PaperHypothesis) -> dict[str, Any]:
        return {"t": h.t, "mean_conn": h.mean_conn, "mean_alone": h.mean_alone, "p": p(h.p), "detail": h.detail}

    return {
        "citation": CITATION,
        "scale_note": SCALE_NOTE,
        "protocol": PROTOCOL,
        "H1": {
            task: [
                {"unit": r.unit, "not_connected": r.not_connected, "connected": r.connected, "p": p(r.p)}
                for r in rows
            ]
            for task, rows in H1_TABLES.items()
        },
        "H2": {task: hyp(h) for task, h in H2.items()},
        "H3": {task: hyp(h) for task, h in H3.items()},
        "H4": {task: hyp(h) for task, h in H4.items()},
        "robustness": {
            task: [
                {"noise_level": r.noise_level, "noise_type": r.noise_type, "unit": r.unit,
                 "not_connected": r.not_connected, "connected": r.connected}
                for r in rows
            ]
            for task, rows in ROBUSTNESS_TABLES.items()
        },
        "robustness_summary": ROBUSTNESS_SUMMARY,
    }
