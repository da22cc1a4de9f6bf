"""One findings table across a study's grid, with its multiplicity correction and a forest plot.

One row per (cell, evaluated task), computed from the cell's run folder by the report's own
analysis (:func:`conbots_cli.reporting.task_analysis.analyse_task`, :mod:`conbots_cli.reporting.answer`,
:mod:`conbots_cli.analysis.reliance`); nothing here is a new statistic:

* **did each condition learn** — the "did they learn?" verdict of each condition, *skill alone*
  view (last unit against the learners' own unit 0, paired t-test);
* **the teacher's effect on the skill alone** — H2's primary test in the *skill alone* view:
  connected − alone area under the similarity curve over units 1..U (similarity × units), its 95 %
  CI and raw p, and the p adjusted across every row of the grid (the study's ``correction``:
  Holm, family-wise error, or Benjamini–Hochberg, false discovery rate; named in every output);
  the direction (helped / hurt / no detectable difference) follows the *adjusted* p;
* **reliance on the teacher** — the connected learners' loss when the teacher is hidden
  (with demonstration − skill alone, similarity, each learner's mean over units 1..U), mean with
  95 % CI and p (paired t-test), :mod:`conbots_cli.analysis.reliance`.

Files (``DIR/report/``): ``findings.json`` (every number with its view, test and correction),
``findings.md``, ``findings.html`` (self-contained) and ``forest.png`` (one effect with its CI per
row, filled when the adjusted p < α). ``conbots study`` writes them at the end, ``conbots report
DIR`` on a study folder writes them again.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from conbots_cli.analysis.valid_tests import benjamini_hochberg, holm
from conbots_cli.errors import ConbotsError
from conbots_cli.experiments.study.config import CORRECTIONS
from conbots_cli.experiments.study.runner import MANIFEST, StudyLayout, is_study
from conbots_cli.runtime.io import atomic_path, read_json_file, write_json_atomic, write_text_atomic
from conbots_cli.runtime.jsonsafe import json_ready
from conbots_cli.runtime.text import format_p

REPORT_DIR = "report"
FINDINGS_STEM = "findings"
FOREST_FILE = "forest.png"
ALPHA = 0.05
FINDINGS_FORMAT = "conbots-study-findings"

EFFECT_VIEW = "skill-alone"
RELIANCE_VIEW = "with-demonstration − skill-alone"
EFFECT_NAME = "connected − alone area under the similarity curve over the scored units 1..U (similarity × units), H2's primary test"
RELIANCE_NAME = "connected learners' loss when the teacher is hidden (with demonstration − skill alone, similarity, mean over the scored units 1..U)"


def _num(x: Any) -> float | None:
    try:
        value = float(x)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def cell_rows(cell_dir: Path, label: str, values: Mapping[str, Any], tasks: Sequence[str]) -> list[dict[str, Any]]:
    """The findings rows of one cell's run folder (one per task it was evaluated on)."""
    from conbots_cli.analysis.hypotheses.protocol import stats_options
    from conbots_cli.analysis.reliance import task_reliance
    from conbots_cli.evaluation.views import view_named
    from conbots_cli.reporting.answer import effect_of
    from conbots_cli.reporting.run_scores import load_run
    from conbots_cli.reporting.sections.reliance import reliance_summary
    from conbots_cli.reporting.task_analysis import analyse_task

    scores = load_run(cell_dir)
    modality = str(scores.manifest.get("config", {}).get("env", {}).get("coupling", {}).get("modality", "LH"))
    options = stats_options(scores.manifest, "valid", None, "U+1", False, "greenhouse-geisser", ("H1", "H2", "H3", "H4"), EFFECT_VIEW)
    present = set(scores.values("coupling"))
    key = view_named(EFFECT_VIEW).key
    rows = []
    for task in tasks:
        row: dict[str, Any] = {"cell": label, "axes": dict(values), "task": task, "modality": modality,
                               "learned": {}, "effect": None, "reliance": None, "notes": []}
        if key not in present:
            row["notes"].append(f"no {EFFECT_VIEW} evaluation in {cell_dir}")
            rows.append(row)
            continue
        a = analyse_task(scores, task, modality, coupling=key, stats_options=options)
        for condition, verdict in a.learning.items():
            row["learned"][condition] = {"view": EFFECT_VIEW, "verdict": verdict.verdict, "p_paired": _num(verdict.p_paired),
                                         "median_similarity_unit0": _num(verdict.median_unit0),
                                         "median_similarity_last_unit": _num(verdict.median_last),
                                         "improved": verdict.improved, "n": verdict.n}
        effect = effect_of(a)
        if effect is not None:
            row["effect"] = {"view": EFFECT_VIEW, "name": EFFECT_NAME, "test": effect.test, "estimate": _num(effect.estimate),
                             "ci95": [_num(effect.ci_low), _num(effect.ci_high)], "ci_from": effect.ci_from,
                             "p_value": _num(effect.p_value), "units": [effect.first_unit, effect.last_unit],
                             "reason": effect.reason}
        reliance = task_reliance(scores.columns, task=task, modality=modality, paired=True)
        loss = reliance_summary(reliance)["loss_when_hidden"].get("connected")  # type: ignore[union-attr]
        if loss is not None:
            row["reliance"] = {"view": RELIANCE_VIEW, "name": RELIANCE_NAME, "test": "paired t-test",
                               "mean": _num(loss["mean"]), "ci95": [_num(loss["ci_low"]), _num(loss["ci_high"])],
                               "p_value": _num(loss["p_value"]), "n": loss["n"]}
        rows.append(row)
    return rows


def correct(rows: list[dict[str, Any]], method: str) -> None:
    """Add ``p_adjusted`` (``method``: ``holm`` or ``bh``, across every row's effect) and the
    direction that follows from it to each row's effect, in place."""
    p = np.array([np.nan if r["effect"] is None or r["effect"]["p_value"] is None else r["effect"]["p_value"] for r in rows])
    adjusted = holm(p) if method == "holm" else benjamini_hochberg(p)
    for row, q in zip(rows, adjusted):
        effect = row["effect"]
        if effect is None:
            continue
        effect["p_adjusted"] = _num(q)
        effect["correction"] = CORRECTIONS[method]
        estimate = effect["estimate"]
        if effect["p_adjusted"] is None or estimate is None:
            effect["direction"] = "cannot be tested"
        elif effect["p_adjusted"] < ALPHA:
            effect["direction"] = "helped" if estimate > 0 else "hurt"
        else:
            effect["direction"] = "no detectable difference"


def study_findings(folder: str | Path) -> dict[str, Any]:
    """The findings of the study folder ``folder`` (cells not yet evaluated are listed as missing)."""
    layout = StudyLayout(Path(folder))
    if not is_study(layout.root):
        raise ConbotsError(f"{layout.root}: not a conbots study folder (no {MANIFEST}; run conbots study STUDY --out DIR)")
    manifest = read_json_file(layout.manifest, "study manifest")
    study = manifest["study"]
    tasks = study["evaluate"]["tasks"]
    method = study["findings"]["correction"]
    rows, missing = [], []
    for entry in manifest["cells"]:
        cell_dir = layout.root / entry["folder"]
        if not (layout.root / "progress" / f"{entry['label']}.json").is_file():
            missing.append(entry["label"])
            continue
        rows += cell_rows(cell_dir, entry["label"], entry["values"], tasks)
    correct(rows, method)
    return json_ready({
        "format": FINDINGS_FORMAT, "format_version": 1, "study": study.get("name", "study"),
        "alpha": ALPHA, "correction": {"method": method, "name": CORRECTIONS[method],
                                       "family": "the teacher's effect (H2, skill alone) of every row of the grid"},
        "views": {"learned": EFFECT_VIEW, "effect": EFFECT_VIEW, "reliance": RELIANCE_VIEW},
        "definitions": {"effect": EFFECT_NAME, "reliance": RELIANCE_NAME,
                        "learned": "the condition's last unit against its own unit 0 (paired t-test), skill alone"},
        "scored_units": study["evaluate"].get("units"),
        "rows": rows, "cells_missing": missing,
    })


def _f(x: Any, spec: str = "+.3f") -> str:
    return "—" if _num(x) is None else format(float(x), spec)


def _p(x: Any) -> str:
    return "—" if _num(x) is None else format_p(float(x))


def table_rows(findings: Mapping[str, Any]) -> tuple[tuple[str, ...], list[tuple[str, ...]]]:
    """The findings table's header and rows (text), for Markdown and HTML."""
    conditions = sorted({c for r in findings["rows"] for c in r["learned"]})
    header = ("cell", "task", *[f"{c} learned? (skill alone)" for c in conditions],
              "teacher's effect, H2 area (skill alone) [95 % CI]", "p", f"p {findings['correction']['method']}",
              "direction", "reliance: connected loss when hidden [95 % CI]", "p (reliance)")
    out = []
    for r in findings["rows"]:
        e, rel = r["effect"] or {}, r["reliance"] or {}
        learned = [r["learned"].get(c, {}).get("verdict", "—") for c in conditions]
        ci = e.get("ci95") or [None, None]
        rci = rel.get("ci95") or [None, None]
        out.append((r["cell"], r["task"], *learned,
                    f"{_f(e.get('estimate'))} [{_f(ci[0])}, {_f(ci[1])}]" if e else "—",
                    _p(e.get("p_value")), _p(e.get("p_adjusted")), e.get("direction", "—"),
                    f"{_f(rel.get('mean'))} [{_f(rci[0])}, {_f(rci[1])}]" if rel else "—", _p(rel.get("p_value"))))
    return header, out


def forest_figure(findings: Mapping[str, Any]) -> Any:
    """One line per row: the teacher's effect (H2 area, skill alone) with its 95 % CI; filled
    markers where the adjusted p < α."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    rows = [r for r in findings["rows"] if r["effect"] is not None and r["effect"]["estimate"] is not None]
    height = max(2.0, 0.35 * len(rows) + 1.2)
    fig, ax = plt.subplots(figsize=(7.5, height))
    for position, r in enumerate(reversed(rows)):
        e = r["effect"]
        low, high = e["ci95"]
        if low is not None and high is not None:
            ax.plot([low, high], [position, position], color="0.3", linewidth=1.5)
        filled = e.get("p_adjusted") is not None and e["p_adjusted"] < ALPHA
        ax.plot([e["estimate"]], [position], "o", color="C0", markerfacecolor="C0" if filled else "white", markersize=6)
    ax.axvline(0.0, color="0.6", linestyle="--", linewidth=1)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([f"{r['cell']} · {r['task']}" for r in reversed(rows)], fontsize=8)
    ax.xaxis.set_major_locator(matplotlib.ticker.MaxNLocator(5))  # long cell labels leave a narrow axis
    ax.set_xlabel("connected − alone area under the similarity curve\n(similarity × units), skill alone", fontsize=9)
    fig.suptitle(f"{findings['study']}: the teacher's effect per cell\n(95 % CI; filled: "
                 f"{findings['correction']['method']}-adjusted p < {ALPHA})", fontsize=9)
    fig.tight_layout()
    return fig


def _units_sentence(findings: Mapping[str, Any]) -> str:
    """Which game units the rows' areas and means run over, from the rows themselves (a study
    folder evaluated before its ``[evaluate] units`` were set holds more units than it names)."""
    spans = sorted({tuple(r["effect"]["units"]) for r in findings["rows"] if r["effect"] and r["effect"].get("units")})
    if len(spans) == 1:
        first, last = spans[0]
        named = findings.get("scored_units")
        if not named:
            note = ""
        elif (first, last) == (min(named), max(named)):
            note = " (the study's `[evaluate] units`)"
        else:
            note = (f" (the study's `[evaluate] units` are {', '.join(map(str, named))}: the cells hold scores of other "
                    "units from an earlier evaluation)")
        return f" The areas and means run over game units {first}..{last}{note}."
    return " The areas and means run over each cell's scored units (`units` of each row in findings.json)." if spans else ""


def blocks(findings: Mapping[str, Any], figure: str | None) -> list[Any]:
    """The findings document (the report's blocks)."""
    from conbots_cli.reporting.document import Bullets, Heading, Image, Para, Table

    header, rows = table_rows(findings)
    out: list[Any] = [
        Heading(1, f"conbots study: {findings['study']}"),
        Para(f"One row per cell and task. Views: *did it learn* and *the teacher's effect* are the "
             f"**{EFFECT_VIEW}** view (no spring, teacher hidden); *reliance* is **{RELIANCE_VIEW}**. "
             f"The effect's p is adjusted across the {len(rows)} rows by {findings['correction']['name']}; "
             f"the direction follows the adjusted p (α = {ALPHA})." + _units_sentence(findings)),
        Table(header, tuple(rows), f"effect: {EFFECT_NAME}; reliance: {RELIANCE_NAME}"),
    ]
    if figure is not None:
        out.append(Image(Path(figure), "the teacher's effect per cell with its 95 % CI (forest plot)"))
    if findings["cells_missing"]:
        out.append(Bullets(tuple(f"not finished yet: {label}" for label in findings["cells_missing"])))
    return out


def write_findings(folder: str | Path, out: str | Path | None = None) -> list[Path]:
    """Write the study's findings (JSON, Markdown, HTML, forest plot) into ``out`` (default ``DIR/report``)."""
    from conbots_cli.reporting.render import render_html, render_markdown

    findings = study_findings(folder)
    target = Path(out) if out is not None else Path(folder) / REPORT_DIR
    target.mkdir(parents=True, exist_ok=True)
    paths = {suffix: target / f"{FINDINGS_STEM}.{suffix}" for suffix in ("json", "md", "html")}
    write_json_atomic(paths["json"], findings)
    png = target / FOREST_FILE
    fig = forest_figure(findings)
    with atomic_path(png, suffix=".png") as temporary:
        fig.savefig(temporary, format="png", metadata={"Software": None}, dpi=110)
    document = blocks(findings, str(png))
    write_text_atomic(paths["md"], render_markdown(document, target))
    write_text_atomic(paths["html"], render_html(document, f"conbots study: {findings['study']}"))
    return [paths["json"], paths["md"], paths["html"], png]


__all__ = ["FINDINGS_FORMAT", "cell_rows", "correct", "forest_figure", "study_findings", "table_rows", "write_findings"]
