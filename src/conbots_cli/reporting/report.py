"""``conbots report RUN``: hypotheses H1–H4, the paper's tables and figures, as Markdown and HTML.

Input: a learner run folder written by ``conbots train-learner`` and ``conbots evaluate``
(:mod:`conbots_cli.runtime.runs`): ``RUN/manifest.json``, the tidy table ``RUN/scores.parquet`` (or
``scores.csv``; columns :data:`conbots_cli.evaluation.evaluate.SCORE_COLUMNS`), ``RUN/paths/<task>-<coupling>.npz``
(the learners' paths) and ``RUN/evaluations/<task>-<coupling>/settings.json``.

Per-learner values
------------------
For one (task, modality, coupling, condition), learner ``i``'s value at game unit ``u`` is the
mean similarity over that unit's evaluation episodes; the matrix ``(n_learners, n_units)`` over
units ``1..U`` goes to :func:`conbots_cli.analysis.stats.hypotheses_report` with the task's own H3 threshold
and H4 convergence unit (:class:`conbots_cli.tasks.plugins.TaskInfo`). Unit 0 (the untrained learner,
when the run saved it) is shown in the tables as a baseline but is not part of any test: the paper
counts game units from 1. A learner missing a unit is left out of that condition (with a note).

Outputs (default ``RUN/report/``)
--------------------------------
``report.md`` (figures linked from ``figures/``), ``report.html`` (self-contained: styles inline,
figures embedded as base64 PNG), ``report.json`` (every number of the report: the hypotheses
reports, the per-learner matrices, the paper's numbers) and ``figures/*.png``:
``learning-curves-<task>.png`` (the paper's Figure 2, one panel per modality present) and
``wesl.png`` (Figure 3: the WESL learning curve and letters drawn by one connected and one lone
learner beside the targets, with their scores).

Robustness hook
---------------
:func:`robustness_section` renders an optional section when a robustness results table is present
(``RUN/robustness/scores.parquet`` or ``.csv``, or the folder passed as ``robustness=``). The
expected input is documented there and in ``docs/report.md``.
"""

from __future__ import annotations

import base64
import html
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from conbots_cli.analysis import paper_numbers
from conbots_cli.tasks import plugins
from conbots_cli.analysis import stats
from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.io import write_json_atomic, write_text_atomic
from conbots_cli.board.config import CONDITIONS

REPORT_DIR = "report"
FIGURES_DIR = "figures"
CONDITION_NAMES = {"connected": "connected", "alone": "not connected"}
ALPHA = 0.05
DEFAULT_LETTER_COUNT = 6
ROBUSTNESS_DIR = "robustness"
QUALITY_CARD = "teacher-card.json"
ROBUSTNESS_UNITS: tuple[int, ...] = (4, 5)
REQUIRED_COLUMNS: tuple[str, ...] = (
    "learner", "seed", "condition", "modality", "unit", "task", "episode", "similarity", "distance",
)

Progress = Callable[[str], None]

__all__ = [
    "ReportResult",
    "RunScores",
    "TaskAnalysis",
    "analyse_task",
    "build_report",
    "learner_matrix",
    "read_scores",
    "render_html",
    "render_markdown",
    "robustness_section",
]


# --------------------------------------------------------------------------------------------
# Document blocks: one model, two renderers (Markdown and HTML)


@dataclass(frozen=True)
class Heading:
    level: int
    text: str


@dataclass(frozen=True)
class Para:
    text: str


@dataclass(frozen=True)
class Bullets:
    items: tuple[str, ...]


@dataclass(frozen=True)
class Table:
    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""


@dataclass(frozen=True)
class Image:
    path: Path
    caption: str


@dataclass(frozen=True)
class Code:
    text: str


Block = Heading | Para | Bullets | Table | Image | Code


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks: Sequence[Block], relative_to: Path) -> str:
    """Markdown of ``blocks``; images link to their files relative to ``relative_to``."""
    out: list[str] = []
    for block in blocks:
        if isinstance(block, Heading):
            out.append("#" * block.level + " " + block.text)
        elif isinstance(block, Para):
            out.append(block.text)
        elif isinstance(block, Bullets):
            out.append("\n".join(f"- {item}" for item in block.items))
        elif isinstance(block, Table):
            lines = []
            if block.caption:
                lines.append(f"*{block.caption}*")
                lines.append("")
            lines.append("| " + " | ".join(_md_cell(h) for h in block.header) + " |")
            lines.append("|" + "|".join("---" for _ in block.header) + "|")
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in block.rows]
            out.append("\n".join(lines))
        elif isinstance(block, Image):
            rel = block.path.relative_to(relative_to).as_posix()
            out.append(f"![{block.caption}]({rel})\n\n*{block.caption}*")
        elif isinstance(block, Code):
            out.append("```\n" + block.text.rstrip("\n") + "\n```")
    return "\n\n".join(out) + "\n"


_INLINE = [(re.compile(r"\*\*(.+?)\*\*"), r"<strong>\1</strong>"), (re.compile(r"`(.+?)`"), r"<code>\1</code>"),
           (re.compile(r"(?<![\w*])\*(?!\s)(.+?)(?<!\s)\*(?![\w*])"), r"<em>\1</em>")]


def _inline_html(text: str) -> str:
    escaped = html.escape(text, quote=False)
    for pattern, replacement in _INLINE:
        escaped = pattern.sub(replacement, escaped)
    return escaped


_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1150px;margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1,h2,h3{color:#123}h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.8em}
table{border-collapse:collapse;margin:.6em 0 1.2em;font-size:.9em}th,td{border:1px solid #bbb;padding:.25em .55em;text-align:right}
th{background:#eef2f5}td:first-child,th:first-child{text-align:left}caption{caption-side:top;text-align:left;font-style:italic;padding:.3em 0}
figure{margin:1em 0}figure img{max-width:100%;border:1px solid #ddd}figcaption{font-style:italic;font-size:.9em}
pre{background:#f6f8fa;padding:.8em;overflow:auto;font-size:.82em}code{background:#f6f8fa;padding:0 .2em}
"""


def render_html(blocks: Sequence[Block], title: str) -> str:
    """A self-contained HTML page of ``blocks``: inline styles, figures embedded as base64 PNG."""
    body: list[str] = []
    for block in blocks:
        if isinstance(block, Heading):
            body.append(f"<h{block.level}>{_inline_html(block.text)}</h{block.level}>")
        elif isinstance(block, Para):
            body.append(f"<p>{_inline_html(block.text)}</p>")
        elif isinstance(block, Bullets):
            body.append("<ul>" + "".join(f"<li>{_inline_html(item)}</li>" for item in block.items) + "</ul>")
        elif isinstance(block, Table):
            caption = f"<caption>{_inline_html(block.caption)}</caption>" if block.caption else ""
            head = "".join(f"<th>{_inline_html(h)}</th>" for h in block.header)
            rows = "".join("<tr>" + "".join(f"<td>{_inline_html(c)}</td>" for c in row) + "</tr>" for row in block.rows)
            body.append(f"<table>{caption}<thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif isinstance(block, Image):
            data = base64.b64encode(block.path.read_bytes()).decode("ascii")
            alt = html.escape(block.caption)
            body.append(
                f'<figure><img alt="{alt}" src="data:image/png;base64,{data}"/>'
                f"<figcaption>{_inline_html(block.caption)}</figcaption></figure>"
            )
        elif isinstance(block, Code):
            body.append(f"<pre>{html.escape(block.text)}</pre>")
    return (
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\"/>\n"
        f"<title>{html.escape(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body)
        + "\n</body>\n</html>\n"
    )


# --------------------------------------------------------------------------------------------
# Reading a run


@dataclass
class RunScores:
    """A run's manifest and its tidy scores table as numpy columns."""

    root: Path
    manifest: dict[str, Any]
    columns: dict[str, NDArray[Any]]
    source: Path

    def values(self, name: str) -> list[str]:
        """Distinct values of a text column, in order of first appearance."""
        return list(dict.fromkeys(str(v) for v in self.columns[name]))


def read_scores(path: str | Path) -> tuple[dict[str, NDArray[Any]], Path]:
    """The tidy table at ``path`` (a ``.parquet``/``.csv`` file, or a folder holding
    ``scores.parquet`` or ``scores.csv``) as numpy columns; checks :data:`REQUIRED_COLUMNS`."""
    import pyarrow as pa
    import pyarrow.csv as pa_csv
    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir():
        candidates = [path / "scores.parquet", path / "scores.csv"]
        found = next((c for c in candidates if c.is_file()), None)
        if found is None:
            raise ConbotsError(f"{path}: no scores.parquet or scores.csv; run conbots evaluate {path} --task fc --task wesl first")
        path = found
    try:
        table = pq.read_table(str(path)) if path.suffix == ".parquet" else pa_csv.read_csv(str(path))
    except (OSError, pa.ArrowException) as exc:
        raise ConbotsError(f"{path}: unreadable scores table ({str(exc).splitlines()[0] if str(exc) else exc})") from None
    missing = [name for name in REQUIRED_COLUMNS if name not in table.column_names]
    if missing:
        raise ConbotsError(f"{path}: scores table lacks the column(s) {', '.join(missing)}")
    if table.num_rows == 0:
        raise ConbotsError(f"{path}: the scores table is empty; run conbots evaluate first")
    columns: dict[str, NDArray[Any]] = {}
    for name in table.column_names:
        array = table.column(name).to_numpy(zero_copy_only=False)
        if array.dtype == object:
            array = array.astype(str)
        columns[name] = array
    for name in ("similarity", "distance"):
        columns[name] = columns[name].astype(np.float64)
        if not np.isfinite(columns[name]).all():
            raise ConbotsError(f"{path}: column {name} holds NaN or infinite values")
    for name in ("learner", "unit", "episode"):
        columns[name] = columns[name].astype(np.int64)
    if "coupling" not in columns:
        columns["coupling"] = np.full(table.num_rows, "teacher")
    return columns, path


def load_run(run: str | Path) -> RunScores:
    """The manifest and scores table of the run folder ``run``."""
    root = Path(run)
    if not root.is_dir():
        raise ConbotsError(f"run folder {root}: not found")
    manifest_path = root / "manifest.json"
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConbotsError(f"{manifest_path}: not found; is {root} a run folder (conbots train-learner)?") from None
    except (OSError, ValueError) as exc:
        raise ConbotsError(f"{manifest_path}: unreadable ({exc})") from None
    columns, source = read_scores(root)
    return RunScores(root, manifest, columns, source)


def learner_matrix(
    columns: Mapping[str, NDArray[Any]],
    *,
    task: str,
    condition: str,
    units: Sequence[int],
    modality: str | None = None,
    coupling: str | None = None,
    value: str = "similarity",
    extra: Mapping[str, Any] | None = None,
) -> tuple[list[int], NDArray[np.float64], list[int]]:
    """Per-learner means over episodes: ``(learners, matrix (n_learners, len(units)), dropped)``.

    Rows are the learners (sorted) that have every unit in ``units``; ``dropped`` lists learners
    with some unit missing. ``value`` is the column averaged (``similarity`` or ``distance``);
    ``extra`` adds equality filters on other columns (e.g. ``{"noise_level": 4.0}``).
    """
    mask = (columns["task"] == task) & (columns["condition"] == condition)
    if modality is not None:
        mask &= columns["modality"] == modality
    if coupling is not None:
        mask &= columns["coupling"] == coupling
    for name, wanted in (extra or {}).items():
        mask &= columns[name] == wanted
    learners_col = columns["learner"][mask]
    units_col = columns["unit"][mask]
    values = columns[value][mask].astype(np.float64)
    sums: dict[tuple[int, int], list[float]] = {}
    for learner, unit, x in zip(learners_col.tolist(), units_col.tolist(), values.tolist()):
        entry = sums.setdefault((learner, unit), [0.0, 0])
        entry[0] += x
        entry[1] += 1
    learners = sorted({learner for learner, _ in sums})
    kept, dropped, rows = [], [], []
    for learner in learners:
        if all((learner, u) in sums for u in units):
            kept.append(learner)
            rows.append([sums[learner, u][0] / sums[learner, u][1] for u in units])
        else:
            dropped.append(learner)
    matrix = np.asarray(rows, dtype=np.float64).reshape(len(kept), len(units))
    return kept, matrix, dropped


# --------------------------------------------------------------------------------------------
# Analysis of one task


@dataclass
class TaskAnalysis:
    """Everything the report shows for one (task, modality): matrices, hypotheses and notes."""

    task: str
    modality: str
    coupling: str
    units: list[int]
    learners: dict[str, list[int]]
    similarity: dict[str, NDArray[np.float64]]
    distance: dict[str, NDArray[np.float64]]
    baseline: dict[str, float | None]
    """Median per-learner similarity at unit 0 (untrained), per condition, when present."""
    baseline_distance: dict[str, float | None]
    """Median per-learner raw Fréchet distance at unit 0, per condition, when present."""
    threshold: float
    convergence_unit: int
    hypotheses: dict[str, Any] | None
    episodes: int
    notes: list[str] = field(default_factory=list)

    def median(self, condition: str, unit_index: int, value: str = "similarity") -> float:
        data = (self.similarity if value == "similarity" else self.distance)[condition]
        return float(np.median(data[:, unit_index])) if data.shape[0] else math.nan

    def to_dict(self) -> dict[str, Any]:
        return {
            "task": self.task,
            "modality": self.modality,
            "coupling": self.coupling,
            "units": self.units,
            "episodes_per_unit": self.episodes,
            "learners": self.learners,
            "similarity": {c: m.tolist() for c, m in self.similarity.items()},
            "distance": {c: m.tolist() for c, m in self.distance.items()},
            "median_similarity": {c: [self.median(c, j) for j in range(len(self.units))] for c in self.similarity},
            "median_distance": {c: [self.median(c, j, "distance") for j in range(len(self.units))] for c in self.distance},
            "baseline_unit0_median_similarity": self.baseline,
            "baseline_unit0_median_distance": self.baseline_distance,
            "h3_threshold": self.threshold,
            "h4_convergence_unit": self.convergence_unit,
            "hypotheses": self.hypotheses,
            "notes": self.notes,
        }


def analyse_task(
    scores: RunScores,
    task: str,
    modality: str,
    *,
    coupling: str = "teacher",
    equal_var: bool = False,
    outliers: str = "none",
    threshold: float | None = None,
    convergence_unit: int | None = None,
) -> TaskAnalysis:
    """Per-learner matrices and H1–H4 for one task and modality (see the module docstring).

    ``threshold`` and ``convergence_unit`` override the task's own H3 threshold and H4
    convergence unit (``None``: the plugin's values).
    """
    columns = scores.columns
    info = plugins.get_task(task).info
    threshold = info.h3_threshold if threshold is None else float(threshold)
    convergence_unit = info.h4_convergence_unit if convergence_unit is None else int(convergence_unit)
    mask = (columns["task"] == task) & (columns["modality"] == modality) & (columns["coupling"] == coupling)
    all_units = sorted(set(columns["unit"][mask].tolist()))
    units = [u for u in all_units if u >= 1]
    notes: list[str] = []
    learners: dict[str, list[int]] = {}
    similarity: dict[str, NDArray[np.float64]] = {}
    distance: dict[str, NDArray[np.float64]] = {}
    baseline: dict[str, float | None] = {}
    baseline_distance: dict[str, float | None] = {}
    episodes = len(set(columns["episode"][mask].tolist()))
    for condition in CONDITIONS:
        kept, matrix, dropped = learner_matrix(
            columns, task=task, condition=condition, units=units, modality=modality, coupling=coupling
        )
        if not kept and not dropped:
            continue
        _, dmatrix, _ = learner_matrix(
            columns, task=task, condition=condition, units=units, modality=modality, coupling=coupling, value="distance"
        )
        learners[condition], similarity[condition], distance[condition] = kept, matrix, dmatrix
        if dropped:
            notes.append(f"{CONDITION_NAMES[condition]}: learner(s) {', '.join(map(str, dropped))} lack some unit and are left out")
        if 0 in all_units:
            for target, value in ((baseline, "similarity"), (baseline_distance, "distance")):
                _, zero, _ = learner_matrix(columns, task=task, condition=condition, units=[0], modality=modality,
                                            coupling=coupling, value=value)
                target[condition] = float(np.median(zero[:, 0])) if zero.shape[0] else None
    hypotheses = None
    if not units:
        notes.append("no trained game unit (unit >= 1) in the scores table")
    elif all(c in similarity and similarity[c].shape[0] >= 1 for c in CONDITIONS):
        hypotheses = stats.hypotheses_report(
            similarity["connected"], similarity["alone"],
            threshold=threshold, convergence_unit=convergence_unit,
            equal_var=equal_var, outliers=outliers, task=task,  # type: ignore[arg-type]
        )
    else:
        notes.append("the run lacks one of the two conditions: no hypothesis test")
    if units and units != list(range(1, len(units) + 1)):
        notes.append(f"game units {units} are not 1..U: the tests number them by position")
    return TaskAnalysis(
        task, modality, coupling, units, learners, similarity, distance, baseline, baseline_distance,
        threshold, convergence_unit, hypotheses, episodes, notes,
    )


# --------------------------------------------------------------------------------------------
# Number formatting


def _json_safe(value: Any) -> Any:
    """``value`` with non-finite floats as the strings ``"nan"``, ``"inf"``, ``"-inf"`` (as in
    :mod:`conbots_cli.analysis.stats`), so that the JSON is strict."""
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(value, np.integer):
        return int(value)
    return value


def _num(x: Any, spec: str = ".3f") -> str:
    if x is None:
        return "—"
    try:
        value = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "−inf"
    return format(value, spec)


def _p(x: Any) -> str:
    """A p-value: 3 significant digits, scientific below 0.001."""
    try:
        value = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(value):
        return "nan"
    if value == 0:
        return "0"
    return f"{value:.2e}" if value < 1e-3 else f"{value:.3f}"


def _ci(result: Mapping[str, Any]) -> str:
    return f"[{_num(result['ci_low'])}, {_num(result['ci_high'])}]"


def _verdict(result: Mapping[str, Any]) -> str:
    """Whether a test result supports its hypothesis at :data:`ALPHA` (two-sided p, right sign)."""
    t, p = float(result["statistic"]), float(result["p_value"])
    if math.isnan(t) or math.isnan(p):
        return "not testable"
    better = t > 0 if result["alternative"] == "greater" else t < 0
    if better and p < ALPHA:
        return "supported"
    if better:
        return "same direction, not significant"
    return "opposite direction" + (" (significant)" if p < ALPHA else "")


# --------------------------------------------------------------------------------------------
# Sections


def _h1_table(a: TaskAnalysis) -> Table:
    h1 = {row["unit"]: row for row in (a.hypotheses or {}).get("H1", [])}
    rows = []
    if a.baseline:
        rows.append((
            "0 (untrained)", _num(a.baseline.get("alone")), _num(a.baseline.get("connected")), "—", "—", "—", "—",
            _num(a.baseline_distance.get("alone"), ".2f"), _num(a.baseline_distance.get("connected"), ".2f"),
        ))
    for j, unit in enumerate(a.units):
        r = h1.get(j + 1)
        rows.append((
            str(unit),
            _num(a.median("alone", j)) if "alone" in a.similarity else "—",
            _num(a.median("connected", j)) if "connected" in a.similarity else "—",
            _p(r["p_value"]) if r else "—",
            _num(r["statistic"], ".2f") if r else "—",
            _num(r["cohens_d"], ".2f") if r else "—",
            _ci(r) if r else "—",
            _num(a.median("alone", j, "distance"), ".2f") if "alone" in a.distance else "—",
            _num(a.median("connected", j, "distance"), ".2f") if "connected" in a.distance else "—",
        ))
    number = {"fc": "2", "wesl": "3"}.get(a.task)
    form = f"in the form of the paper's Table {number}" if number else "in the form of the paper's Tables 2–3"
    test = (a.hypotheses or {}).get("options", {}).get("test", "t-test")
    outl = (a.hypotheses or {}).get("options", {}).get("outliers", "none")
    return Table(
        ("game unit", "median not connected", "median connected", "p (two-sided)", "t", "Cohen's d",
         "95% CI of diff.", "median d_F not conn.", "median d_F conn."),
        tuple(rows),
        f"H1 on {a.task.upper()} ({a.modality}), {form}: median over learners of the per-learner mean "
        f"similarity (0–1, conbots scale) per game unit; {test}, outliers: {outl}; differences are "
        "connected − not connected; d_F = median raw Fréchet distance in board units.",
    )


def _hypothesis_rows(a: TaskAnalysis) -> Table:
    h = a.hypotheses or {}
    rows = []
    descriptions = {
        "H2": "area under each learner's curve (units 1..U)",
        "H3": f"first unit with similarity > θ = {a.threshold:g} (never = U+1)",
        "H4": f"SD across learners at units > {a.convergence_unit}",
    }
    for name in ("H2", "H3", "H4"):
        if name not in h:
            continue
        r = h[name]["test"] if name == "H4" else h[name]
        extra = ""
        if name == "H3":
            extra = f"never crossed: {r['n_censored_conn']}+ / {r['n_censored_alone']}−"
        if name == "H4":
            extra = (f"units {h['H4']['units'][0]}–{h['H4']['units'][-1]}; " if h["H4"]["units"] else "no unit; ") + (
                f"slope+ {_num(h['H4']['trend_conn']['slope'], '.3g')}, slope− {_num(h['H4']['trend_alone']['slope'], '.3g')}"
            )
        if r.get("n_dropped_conn") or r.get("n_dropped_alone"):
            extra += f"; dropped {r['n_dropped_conn']}+ / {r['n_dropped_alone']}−"
        if r.get("notes"):
            extra += "; " + "; ".join(r["notes"])
        rows.append((
            name, descriptions[name], r["test"], _num(r["statistic"], ".2f"), _num(r["df"], ".1f"),
            _num(r["mean_conn"]), _num(r["mean_alone"]), _p(r["p_value"]), _p(r["p_one_sided"]),
            _num(r["cohens_d"], ".2f"), _ci(r), f"{r['n_conn']} / {r['n_alone']}", r["outliers"],
            _verdict(r), extra.strip("; "),
        ))
    return Table(
        ("", "value per learner", "test", "t", "df", "μ+", "μ−", "p", "p one-sided", "Cohen's d", "95% CI",
         "n+ / n−", "outliers", "verdict (α = 0.05)", "details"),
        tuple(rows),
        f"H2–H4 on {a.task.upper()} ({a.modality}). t, d and CI are connected (+) − not connected (−); for H3 "
        "and H4 lower is better, so a supporting t is negative (the paper prints magnitudes). p is "
        "two-sided; 'p one-sided' tests 'connected is better'.",
    )


def _h1_summary(a: TaskAnalysis) -> str:
    rows = (a.hypotheses or {}).get("H1", [])
    if not rows:
        return "H1: not testable."
    supported = [str(a.units[r["unit"] - 1]) for r in rows if _verdict(r) == "supported"]
    return (f"H1: connected significantly better (two-sided p < {ALPHA}) at {len(supported)} of {len(rows)} game "
            f"units" + (f" ({', '.join(supported)})" if supported else "") + ".")


def _paper_tables(a: TaskAnalysis) -> list[Block]:
    blocks: list[Block] = []
    paper_rows = paper_numbers.H1_TABLES.get(a.task)
    if paper_rows is None:
        return [Para(f"The paper has no published numbers for task {a.task}.")]
    h1 = {row["unit"]: row for row in (a.hypotheses or {}).get("H1", [])}
    run_units = {u: j for j, u in enumerate(a.units)}
    rows = []
    for pr in paper_rows:
        j = run_units.get(pr.unit)
        r = h1.get(j + 1) if j is not None else None
        rows.append((
            str(pr.unit), _num(pr.not_connected), _num(pr.connected), pr.p.text,
            _num(a.median("alone", j)) if j is not None and "alone" in a.similarity else "—",
            _num(a.median("connected", j)) if j is not None and "connected" in a.similarity else "—",
            _p(r["p_value"]) if r else "—",
        ))
    for u, j in run_units.items():
        if u > len(paper_rows):
            r = h1.get(j + 1)
            rows.append((str(u), "—", "—", "—",
                         _num(a.median("alone", j)) if "alone" in a.similarity else "—",
                         _num(a.median("connected", j)) if "connected" in a.similarity else "—",
                         _p(r["p_value"]) if r else "—"))
    number = {"fc": "2", "wesl": "3"}[a.task]
    blocks.append(Table(
        ("game unit", "paper: not connected", "paper: connected", "paper: p", "run: not connected",
         "run: connected", "run: p"),
        tuple(rows),
        f"{a.task.upper()} H1: the paper's Table {number} (paper's scale) beside this run (conbots scale).",
    ))
    h = a.hypotheses or {}
    rows2 = []
    for name, table in (("H2", paper_numbers.H2), ("H3", paper_numbers.H3), ("H4", paper_numbers.H4)):
        paper = table[a.task]
        r = (h[name]["test"] if name == "H4" else h[name]) if name in h else None
        rows2.append((
            name, paper.detail, _num(paper.t, ".2f"), _num(paper.mean_conn), _num(paper.mean_alone), paper.p.text,
            _num(r["statistic"], ".2f") if r else "—", _num(r["mean_conn"]) if r else "—",
            _num(r["mean_alone"]) if r else "—", _p(r["p_value"]) if r else "—",
        ))
    blocks.append(Table(
        ("", "what", "paper: |t|", "paper: μ+", "paper: μ−", "paper: p", "run: t", "run: μ+", "run: μ−", "run: p"),
        tuple(rows2),
        f"{a.task.upper()} H2–H4: the paper's lines (paper's scale, θ and t as printed) beside this run "
        f"(conbots scale, θ = {a.threshold:g}, t signed connected − not connected).",
    ))
    return blocks


def _modality_sort_key(run_modality: str | None) -> Callable[[str], tuple[int, str]]:
    return lambda m: (0 if m == run_modality else 1, m)


def _choose_learner(a: TaskAnalysis, condition: str) -> int | None:
    """The learner whose last-unit similarity is the median of its condition (lower middle)."""
    matrix = a.similarity.get(condition)
    if matrix is None or matrix.shape[0] == 0:
        return None
    order = np.argsort(matrix[:, -1], kind="stable")
    return a.learners[condition][int(order[(len(order) - 1) // 2])]


def _letter_names(count: int) -> list[str]:
    try:
        import conbots_wesl

        return list(conbots_wesl.episode_letters("evaluate", count, 0))
    except Exception:  # the WESL plugin is optional for the core
        return [f"episode {i}" for i in range(count)]


def _letter_drawings(
    scores: RunScores, a: TaskAnalysis, letters: Sequence[str] | None
) -> tuple[list[Any], int | None, str | None]:
    """The letters of Figure 3 B from ``RUN/paths/<task>-<coupling>.npz``: ``(drawings, unit,
    note)``; ``drawings`` are :class:`conbots_cli.reporting.figures.LetterDrawing` of one connected and one
    lone learner (:func:`_choose_learner`) at the last unit, ``note`` says why there are none."""
    from conbots_cli.reporting.figures import LetterDrawing

    npz_path = scores.root / "paths" / f"{a.task}-{a.coupling}.npz"
    if not npz_path.is_file():
        return [], None, f"no stored paths ({npz_path.name}): the letters figure is left out"
    who = {c: _choose_learner(a, c) for c in CONDITIONS}
    if any(v is None for v in who.values()):
        return [], None, "one condition has no learner: the letters figure is left out"
    unit = a.units[-1]
    with np.load(npz_path, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    n_targets = len(arrays["target_lengths"])
    names = _letter_names(n_targets)
    if letters:
        index = [names.index(x) for x in letters if x in names]
    else:
        count = min(DEFAULT_LETTER_COUNT, n_targets)
        index = sorted({int(round(i)) for i in np.linspace(0, n_targets - 1, count)})
    columns = scores.columns
    drawings = []
    for e in index:
        target = arrays["targets"][e, : arrays["target_lengths"][e]]
        paths, sim, dist = {}, {}, {}
        for condition, learner in who.items():
            rows = np.flatnonzero(
                (arrays["learner"] == learner) & (arrays["condition"] == condition)
                & (arrays["unit"] == unit) & (arrays["episode"] == e)
            )
            if rows.size == 0:
                break
            row = int(rows[0])
            paths[condition] = arrays["paths"][row, : arrays["lengths"][row]]
            mask = ((columns["task"] == a.task) & (columns["coupling"] == a.coupling) & (columns["modality"] == a.modality)
                    & (columns["condition"] == condition) & (columns["learner"] == learner)
                    & (columns["unit"] == unit) & (columns["episode"] == e))
            sim[condition] = float(columns["similarity"][mask][0])
            dist[condition] = float(columns["distance"][mask][0])
        else:
            drawings.append(LetterDrawing(names[e], target, paths, sim, dist,
                                          {c: f"learner {who[c]}" for c in CONDITIONS}))
    note = None if drawings else f"{npz_path.name} holds no path of the chosen learners at unit {unit}"
    return drawings, unit, note


# --------------------------------------------------------------------------------------------
# Robustness hook


def robustness_section(
    source: str | Path | None, *, equal_var: bool = False, units: Sequence[int] | None = None
) -> tuple[list[Block], dict[str, Any]] | None:
    """The robustness section (the paper's Tables 4–5), or ``None`` when there is nothing to show.

    Expected input (``docs/report.md``): a folder holding ``scores.parquet`` or ``scores.csv`` (or
    such a file itself) in the schema of ``conbots evaluate``'s scores table
    (:data:`REQUIRED_COLUMNS`) plus the columns ``noise`` (``normal``/``uniform``/…) and
    ``noise_level``, which name each setting of the sweep: one row per (setting, learner, seed,
    condition, modality, unit, task, episode). ``conbots robustness`` writes exactly this
    (``OUT/scores.parquet``); the concatenated scores tables of one learner run per setting work
    too. ``units`` defaults to the paper's game units 4 and 5 (:data:`ROBUSTNESS_UNITS`) where the
    table has them, else every unit it has. Rows evaluated with the teacher attached
    (``coupling = teacher``) are used when there are any, else all rows.

    Per (task, noise, level, unit): the mean (and median) over learners of the per-learner mean
    similarity per condition, the t-test's p and the paper's values beside them. Then the paper's
    summary on this run's rows: the improvement ``mean connected − mean not connected`` in
    similarity points (the paper prints it in percent), its mean, standard deviation (population,
    ddof 0, which reproduces the paper's 0.05 and 0.025 from its own tables), min and max — the
    conventions of :mod:`conbots_cli.experiments.robustness`.
    """
    if source is None:
        return None
    source = Path(source)
    if not source.exists():
        return None
    columns, path = read_scores(source)
    for name in ("noise", "noise_level"):
        if name not in columns:
            raise ConbotsError(f"{path}: a robustness table needs the column {name}")
    columns["noise_level"] = columns["noise_level"].astype(np.float64)
    coupling = "teacher" if "teacher" in set(columns["coupling"].tolist()) else None
    if coupling is not None:
        keep = columns["coupling"] == coupling
        columns = {k: v[keep] for k, v in columns.items()}
    blocks: list[Block] = [Heading(2, "Robustness (noise type × noise level)")]
    data: dict[str, Any] = {"source": str(path), "coupling": coupling or "all", "rows": [], "improvement": {}}
    present = sorted(set(columns["unit"].tolist()))
    if units is None:
        units = [u for u in ROBUSTNESS_UNITS if u in present] or present
    test_name = stats.ttest_name(equal_var)
    blocks.append(Para(f"From `{path}`: per setting and game unit, the mean over learners of the per-learner mean "
                       f"similarity (conbots scale), {test_name} of connected vs not connected; the paper's Tables 4–5 "
                       "beside them (its scale)."))
    for task in list(dict.fromkeys(columns["task"].tolist())):
        paper = {(r.noise_type, float(r.noise_level), r.unit): r for r in paper_numbers.ROBUSTNESS_TABLES.get(task, ())}
        settings = sorted({(str(n), float(lv)) for n, lv, t in zip(columns["noise"], columns["noise_level"], columns["task"])
                           if t == task}, key=lambda setting: (setting[1], setting[0]))
        rows, improvements = [], []
        for noise, level in settings:
            extra = {"noise": noise, "noise_level": level}
            for unit in units:
                conn = learner_matrix(columns, task=task, condition="connected", units=[unit], extra=extra)[1][:, 0]
                alone = learner_matrix(columns, task=task, condition="alone", units=[unit], extra=extra)[1][:, 0]
                if conn.size == 0 and alone.size == 0:
                    continue
                both = bool(conn.size and alone.size)
                test = stats.compare(conn, alone, hypothesis="robustness", alternative="greater", equal_var=equal_var) \
                    if both else None
                mc = float(np.mean(conn)) if conn.size else math.nan
                ma = float(np.mean(alone)) if alone.size else math.nan
                if both:
                    improvements.append(mc - ma)
                pr = paper.get((noise, level, unit))
                rows.append((f"{level:g}", noise, str(unit), _num(ma), _num(mc), _num(mc - ma) if both else "—",
                             _p(test.p_value) if test else "—", f"{conn.size} / {alone.size}",
                             _num(pr.not_connected, ".2f") if pr else "—", _num(pr.connected, ".2f") if pr else "—"))
                data["rows"].append({
                    "task": task, "noise": noise, "noise_level": level, "unit": unit,
                    "mean_alone": ma, "mean_connected": mc,
                    "median_alone": float(np.median(alone)) if alone.size else math.nan,
                    "median_connected": float(np.median(conn)) if conn.size else math.nan,
                    "improvement": mc - ma if both else math.nan,
                    "p_value": None if test is None else float(test.p_value), "test": test_name,
                    "n_connected": int(conn.size), "n_alone": int(alone.size),
                })
        number = {"fc": "4", "wesl": "5"}.get(task, "4–5")
        blocks.append(Table(
            ("noise level", "noise type", "game unit", "run: not connected", "run: connected", "run: improvement",
             "run: p", "n+ / n−", "paper: not connected", "paper: connected"),
            tuple(rows),
            f"{task.upper()}: in the form of the paper's Table {number} (run: conbots scale, means over learners; "
            "paper: the paper's scale). The paper calls the noise level 'variance'; it is the standard deviation.",
        ))
        if improvements:
            imp = np.asarray(improvements)
            summary = {"mean": float(imp.mean()), "sd": float(imp.std(ddof=0)), "min": float(imp.min()),
                       "max": float(imp.max()), "n": int(imp.size)}
            line = (f"{task.upper()} improvement (mean connected − mean not connected, similarity points) over "
                    f"{imp.size} comparisons: mean {summary['mean']:.3f}, SD {summary['sd']:.3f} (ddof 0), min "
                    f"{summary['min']:.3f}, max {summary['max']:.3f}")
            ps = paper_numbers.ROBUSTNESS_SUMMARY.get(task)
            if ps:
                line += (f"; the paper: mean {ps['mean_improvement_pct'] / 100:.3f}, SD {ps['sd']:.3f}, min "
                         f"{ps['min_improvement_pct'] / 100:.3f}, max {ps['max_improvement_pct'] / 100:.3f} (its scale).")
            blocks.append(Para(line))
            data["improvement"][task] = summary
    return blocks, data


def _find_robustness(run: Path, robustness: str | Path | None) -> Path | None:
    if robustness is not None:
        path = Path(robustness)
        if not path.exists():
            raise ConbotsError(f"--robustness {path}: not found")
        return path
    default = run / ROBUSTNESS_DIR
    return default if (default / "scores.parquet").is_file() or (default / "scores.csv").is_file() else None


# --------------------------------------------------------------------------------------------
# The run's provenance


def _evaluation_settings(run: Path) -> list[tuple[str, ...]]:
    rows = []
    directory = run / "evaluations"
    if not directory.is_dir():
        return rows
    for path in sorted(directory.glob("*/settings.json")):
        try:
            recorded = json.loads(path.read_text(encoding="utf-8"))
            s = recorded["settings"]
        except (OSError, ValueError, KeyError):
            continue
        noise = s.get("noise", {})
        rows.append((s.get("task", "?"), s.get("coupling", "?"), str(s.get("episodes", "?")),
                     f"{noise.get('kind', '?')} {noise.get('level', '')}", str(s.get("seed", "?")),
                     str(recorded.get("distribution") or s.get("plugin", "?"))))
    return rows


def _teacher_card(manifest: Mapping[str, Any]) -> dict[str, Any] | None:
    """The project teacher's own card (``teacher.json``), when the manifest's spec still points at it."""
    spec = (manifest.get("teacher") or {}).get("spec")
    if not spec or str(spec).lower() == "oracle" or str(spec).lower().endswith(".zip"):
        return None
    try:
        from conbots_cli.teachers.policies import teacher_files

        card_path, _ = teacher_files(spec)
        return json.loads(Path(card_path).read_text(encoding="utf-8"))
    except Exception:  # a moved or foreign teacher: the manifest entry is still shown
        return None


def _quality_card(manifest: Mapping[str, Any], explicit: str | Path | None) -> tuple[Path, dict[str, Any]] | None:
    """The teacher's quality summary (``conbots teacher-card --json`` output): ``explicit``, or
    :data:`QUALITY_CARD` beside the teacher's directory (where ``conbots reproduce`` writes it)."""
    candidates: list[Path] = []
    if explicit is not None:
        candidates.append(Path(explicit))
    else:
        spec = (manifest.get("teacher") or {}).get("spec")
        if spec and str(spec).lower() != "oracle":
            base = Path(spec)
            candidates += [base / QUALITY_CARD, base.parent / QUALITY_CARD]
    for path in candidates:
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            if explicit is not None:
                raise ConbotsError(f"teacher card {path}: missing or not JSON") from None
            continue
        if isinstance(data, dict):
            return path, data
    return None


def _teacher_text(manifest: Mapping[str, Any]) -> str:
    """``oracle``, or the teacher's kind, source and modality from the manifest, e.g. ``mlp from gail (LH)``."""
    teacher = manifest.get("teacher") or {}
    kind = teacher.get("kind") or teacher.get("spec") or "?"
    if kind == "oracle":
        return "`oracle` (the ideal tracker)"
    text = f"`{kind}`"
    if teacher.get("source"):
        text += f" from {teacher['source']}"
    if teacher.get("modality"):
        text += f" ({teacher['modality']})"
    return text


def _scalars(data: Mapping[str, Any], prefix: str = "", limit: int = 60) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out += _scalars(value, name + ".", limit)
        elif isinstance(value, (list, tuple)):
            if len(value) <= 6 and all(not isinstance(v, (Mapping, list, tuple)) for v in value):
                out.append((name, json.dumps(value)))
        else:
            out.append((name, _num(value, ".4g") if isinstance(value, float) else str(value)))
    return out[:limit]


def _provenance(scores: RunScores, options: Mapping[str, Any]) -> list[Block]:
    m = scores.manifest
    blocks: list[Block] = [Heading(2, "The run")]
    blocks.append(Bullets((
        f"run folder: `{scores.root}`",
        f"scores table: `{scores.source.name}` ({len(scores.columns['task'])} rows)",
        f"run format: {m.get('format', '?')} v{m.get('format_version', '?')}, created {m.get('created', '?')}, "
        f"config digest `{str(m.get('config_digest', '?'))[:16]}…`",
        f"report options: {options['test']}, outliers: {options['outliers']}, coupling during evaluation: "
        f"{options['coupling']}",
    )))
    rows = _evaluation_settings(scores.root)
    if rows:
        blocks.append(Table(("task", "coupling", "episodes", "learner's noise", "evaluation seed", "plugin"),
                            tuple(rows), "Evaluation settings."))
    blocks.append(Heading(3, "Configuration"))
    blocks.append(Code(json.dumps(m.get("config", {}), indent=2)))
    seeds = m.get("seeds") or {}
    if seeds:
        seed_rows = []
        for learner, per in seeds.items():
            seed_rows.append((learner, *[str((per.get(c) or {}).get("init", "—")) for c in CONDITIONS]))
        blocks.append(Table(("learner", "init seed connected", "init seed not connected"), tuple(seed_rows),
                            "Seeds (per-unit torch and environment seeds are in manifest.json)."))
    teacher = m.get("teacher") or {}
    blocks.append(Heading(3, "Teacher"))
    blocks.append(Table(("field", "value"), tuple((k, str(v)) for k, v in teacher.items()), "The teacher in the manifest."))
    card = _teacher_card(m)
    if card:
        blocks.append(Table(("field", "value"), tuple(_scalars(card)), "The teacher's own card (teacher.json)."))
    quality = _quality_card(m, options.get("teacher_card"))
    if quality:
        blocks.append(Table(("metric", "value"), tuple(_scalars(quality[1])),
                            f"Teacher quality ({quality[0].name}): FC tracking with the heuristic learner and, with "
                            "expert data, a fresh discriminator's held-out ROC AUC (0.5 = indistinguishable)."))
    versions = m.get("versions") or {}
    if versions:
        blocks.append(Table(("package", "version"), tuple((k, str(v)) for k, v in versions.items()),
                            "Package versions of the run (manifest)."))
    return blocks


# --------------------------------------------------------------------------------------------
# The report


@dataclass
class ReportResult:
    """Files written by :func:`build_report` and the analyses behind them."""

    out_dir: Path
    markdown: Path
    html: Path
    json: Path
    figures: list[Path]
    analyses: list[TaskAnalysis]
    notes: list[str]


def build_report(
    run: str | Path,
    out: str | Path | None = None,
    *,
    equal_var: bool = False,
    outliers: str = "none",
    coupling: str = "teacher",
    letters: Sequence[str] | None = None,
    robustness: str | Path | None = None,
    teacher_card: str | Path | None = None,
    title: str | None = None,
    notes: Sequence[str] = (),
    progress: Progress | None = None,
    thresholds: Mapping[str, float] | None = None,
    convergence_units: Mapping[str, int] | None = None,
) -> ReportResult:
    """Write the report of the run folder ``run`` into ``out`` (default ``RUN/report``).

    ``equal_var`` picks Student's t-test (default Welch's); ``outliers`` is ``"none"`` or
    ``"tukey"``; ``coupling`` selects the evaluation (``"teacher"``: as trained, the paper's;
    ``"none"``); ``letters`` names the WESL letters of Figure 3 (default: 6 spread over a–z);
    ``robustness`` is a robustness results table or folder (default ``RUN/robustness`` when it
    holds one); ``teacher_card`` is a teacher quality summary (JSON of ``conbots teacher-card``;
    default: ``teacher-card.json`` beside the run's teacher, if any); ``title`` heads the report
    (default: the run folder's name); ``notes`` are shown with the report's own notes (e.g. the
    pipeline's); ``thresholds`` and ``convergence_units`` override tasks' H3 thresholds and H4
    convergence units by task name (stated in the report). Returns the files written.
    """
    from conbots_cli.reporting import figures

    say = progress or (lambda text: None)
    if outliers not in stats.OUTLIER_RULES:
        raise ConbotsError(f"--outliers {outliers!r}: expected one of {', '.join(stats.OUTLIER_RULES)}")
    scores = load_run(run)
    out_dir = Path(out) if out is not None else scores.root / REPORT_DIR
    fig_dir = out_dir / FIGURES_DIR
    fig_dir.mkdir(parents=True, exist_ok=True)
    columns = scores.columns
    couplings = scores.values("coupling")
    if coupling not in couplings:
        raise ConbotsError(f"{scores.source}: no evaluation with coupling {coupling!r} (found: {', '.join(couplings)})")
    run_modality = None
    try:
        run_modality = str(scores.manifest["config"]["env"]["coupling"]["modality"])
    except (KeyError, TypeError):
        pass
    keep = columns["coupling"] == coupling
    tasks = list(dict.fromkeys(columns["task"][keep].tolist()))
    installed = plugins.get_registry().names
    notes: list[str] = list(notes)
    for task in [t for t in tasks if t not in installed]:
        notes.append(f"task {task} is in the scores table but its plugin is not installed: left out")
    tasks = [t for t in tasks if t in installed]
    if not tasks:
        raise ConbotsError(f"{scores.source}: no task with an installed plugin to report on")
    thresholds, convergence_units = dict(thresholds or {}), dict(convergence_units or {})
    for name in [*thresholds, *convergence_units]:
        if name not in tasks:
            raise ConbotsError(f"override for task {name!r}: the run's scores hold tasks {', '.join(tasks)}")
    for name, value in thresholds.items():
        if not 0.0 <= float(value) <= 1.0:
            raise ConbotsError(f"H3 threshold for {name!r}: {value}: expected a similarity within [0, 1]")
        notes.append(f"{name}: H3 threshold set to {float(value):g} for this report (the task's own is "
                     f"{plugins.get_task(name).info.h3_threshold:g})")
    for name, value in convergence_units.items():
        if int(value) < 0:
            raise ConbotsError(f"H4 convergence unit for {name!r}: {value}: expected >= 0")
        notes.append(f"{name}: H4 convergence unit set to {int(value)} for this report (the task's own is "
                     f"{plugins.get_task(name).info.h4_convergence_unit})")
    options = {"test": stats.ttest_name(equal_var), "equal_var": equal_var, "outliers": outliers, "coupling": coupling,
               "teacher_card": None if teacher_card is None else str(teacher_card),
               "h3_thresholds": thresholds, "h4_convergence_units": convergence_units}

    analyses: list[TaskAnalysis] = []
    per_task_modalities: dict[str, list[str]] = {}
    for task in tasks:
        mods = sorted(set(columns["modality"][keep & (columns["task"] == task)].tolist()), key=_modality_sort_key(run_modality))
        per_task_modalities[task] = mods
        for modality in mods:
            say(f"statistics: {task} {modality}")
            analyses.append(analyse_task(
                scores, task, modality, coupling=coupling, equal_var=equal_var, outliers=outliers,
                threshold=thresholds.get(task), convergence_unit=convergence_units.get(task),
            ))

    blocks: list[Block] = []
    title = title or f"conbots report: {scores.root.name}"
    blocks.append(Heading(1, title))
    cfg = scores.manifest.get("config", {})
    blocks.append(Para(
        f"Learners trained with the virtual teacher (**connected**, '+') and without it (**not connected**, "
        f"'−'), {cfg.get('learners', '?')} per condition, {cfg.get('units', '?')} game units of "
        f"{cfg.get('steps_per_unit', '?')} steps, modality {run_modality or '?'}, teacher: {_teacher_text(scores.manifest)}. "
        f"Tests: {options['test']}, outlier rule: {outliers}, α = {ALPHA}. Similarity is conbots' own scale "
        "(0–1, 1 = perfect; docs/scoring.md), not the paper's."
    ))

    if notes:
        blocks.append(Bullets(tuple(f"note: {n}" for n in notes)))

    # Summary of verdicts.
    summary_rows = []
    for a in analyses:
        h = a.hypotheses
        if h is None:
            summary_rows.append((a.task.upper(), a.modality, "not testable", "—", "—", "—"))
            continue
        h1_ok = sum(_verdict(r) == "supported" for r in h["H1"])
        summary_rows.append((
            a.task.upper(), a.modality, f"{h1_ok} / {len(h['H1'])} units supported",
            f"{_verdict(h['H2'])} (p {_p(h['H2']['p_value'])})",
            f"{_verdict(h['H3'])} (p {_p(h['H3']['p_value'])})",
            f"{_verdict(h['H4']['test'])} (p {_p(h['H4']['test']['p_value'])})",
        ))
    blocks.append(Heading(2, "Summary"))
    blocks.append(Table(("task", "modality", "H1", "H2", "H3", "H4"), tuple(summary_rows),
                        f"Verdicts at α = {ALPHA}: 'supported' = connected better and two-sided p < α."))

    figure_files: list[Path] = []
    for task in tasks:
        task_analyses = [a for a in analyses if a.task == task]
        blocks.append(Heading(2, f"{task.upper()}"))
        curves = {a.modality: a.similarity for a in task_analyses if a.similarity}
        if curves:
            say(f"figure: learning curves {task}")
            distances = {a.modality: a.distance for a in task_analyses if a.distance}
            path = figures.save_figure(figures.learning_curves_figure(curves, task, distances=distances),
                                       fig_dir / f"learning-curves-{task}.png")
            figure_files.append(path)
            blocks.append(Image(path, f"Learning curves on {task.upper()} (the paper's Figure 2): box plots across learners "
                                      "of the per-learner mean similarity per game unit (top) and of the mean raw Fréchet "
                                      "distance in board units (bottom; lower is better), connected (green) vs not "
                                      "connected (pink)."))
        for a in task_analyses:
            if len(task_analyses) > 1:
                blocks.append(Heading(3, f"{task.upper()}, modality {a.modality}"))
            blocks.append(Para(f"{a.episodes} evaluation episodes per unit; learners: "
                               f"{len(a.learners.get('connected', []))} connected, {len(a.learners.get('alone', []))} not "
                               f"connected; H3 threshold θ = {a.threshold:g} and H4 convergence unit "
                               f"{a.convergence_unit} from the {task} plugin."))
            blocks.append(_h1_table(a))
            blocks.append(Para(_h1_summary(a)))
            if a.hypotheses:
                blocks.append(_hypothesis_rows(a))
                blocks.append(Code("\n".join(a.hypotheses["summary"])))
            if a.notes:
                blocks.append(Bullets(tuple(f"note: {n}" for n in a.notes)))
        if task == "wesl":
            main = task_analyses[0]
            drawings, unit, note = _letter_drawings(scores, main, letters)
            if drawings:
                say("figure: WESL letters")
                path = figures.save_figure(
                    figures.wesl_figure(main.similarity, drawings, modality=main.modality, unit=int(unit)), fig_dir / "wesl.png"
                )
                figure_files.append(path)
                who = drawings[0].who
                blocks.append(Image(path, f"WESL (the paper's Figure 3): (A) learning curve; (B) letters drawn after game unit "
                                          f"{unit} by {who['connected']} (connected) and {who['alone']} (not connected), the "
                                          "learners with the median last-unit score of their condition, beside the target "
                                          "letters; s = similarity, d_F = Fréchet distance (board units)."))
            elif note:
                blocks.append(Para(f"note: {note}"))

    blocks.append(Heading(2, "The paper's published numbers beside this run's"))
    blocks.append(Para(f"Source: {paper_numbers.CITATION}. {paper_numbers.SCALE_NOTE} The paper's Table 2 header "
                       "says 'Mean' while its caption says median; its H3 and H4 t values are magnitudes."))
    for a in analyses:
        if a.task in paper_numbers.H1_TABLES and a.modality == (run_modality or a.modality):
            blocks.append(Heading(3, f"{a.task.upper()} ({a.modality}; the paper: LH)"))
            blocks.extend(_paper_tables(a))

    robust_source = _find_robustness(scores.root, robustness)
    robust = robustness_section(robust_source, equal_var=equal_var)
    robust_data = None
    if robust is not None:
        say("robustness tables")
        blocks.extend(robust[0])
        robust_data = robust[1]
    else:
        blocks.append(Heading(2, "Robustness"))
        blocks.append(Para(f"No robustness results in `{scores.root / ROBUSTNESS_DIR}` (see docs/report.md for the "
                           "expected table); the paper's Tables 4–5 are in report.json."))

    blocks.extend(_provenance(scores, options))

    say("writing report.md, report.html, report.json")
    md_path, html_path, json_path = out_dir / "report.md", out_dir / "report.html", out_dir / "report.json"
    write_text_atomic(md_path, render_markdown(blocks, out_dir))
    write_text_atomic(html_path, render_html(blocks, title))
    write_json_atomic(json_path, _json_safe({
        "format": "conbots.report/1",
        "run": str(scores.root),
        "options": options,
        "tasks": [a.to_dict() for a in analyses],
        "robustness": robust_data,
        "paper": paper_numbers.as_dict(),
        "figures": [p.relative_to(out_dir).as_posix() for p in figure_files],
        "notes": notes,
    }))
    return ReportResult(out_dir, md_path, html_path, json_path, figure_files, analyses, notes)
