"""``conbots report RUN``: the registered hypotheses (H1–H4, …), the paper's tables and figures, as
Markdown and HTML.

Input: a learner run folder written by ``conbots train-learner`` and ``conbots evaluate``
(:mod:`conbots_cli.runtime.runs`): ``RUN/manifest.json``, the tidy table ``RUN/scores.parquet`` (or
``scores.csv``; columns :data:`conbots_cli.evaluation.scores.SCORE_COLUMNS`),
``RUN/paths/<task>-<coupling>.npz`` (the learners' paths), ``RUN/references.csv`` (the reference
lines, when evaluated since they exist) and ``RUN/evaluations/<task>-<coupling>/settings.json``.

Order: "The answer" in words (:mod:`.answer`: per task, did each condition learn, did the teacher
help the skill alone, how much each group relies on the teacher), the verdicts of every view, the
hypotheses in words; then one section per evaluation view the run has
(:mod:`conbots_cli.evaluation.views`), the primary view first: "Skill alone" (a note with the
command when the run lacks it), "With demonstration", "Under guidance", built by
:mod:`.sections.evaluation`; then the paper's numbers (beside the under-guidance and the
skill-alone values), robustness, the run, and the appendix (the test log, training curves). A last
pass (:mod:`.no_nan`) writes any non-finite number as ``n/a``.

How it is put together: :mod:`.run_scores` reads the run; :mod:`.task_analysis` builds the
per-learner matrices and runs the hypothesis registry (:mod:`conbots_cli.analysis.hypotheses`) per
(task, modality); the sections (:mod:`.sections`) turn the typed results into document blocks
(:mod:`.document`), which :mod:`.render` writes as Markdown and HTML; report.json is the typed
results made plain by :func:`conbots_cli.runtime.jsonsafe.json_ready`.

Outputs (default ``RUN/report/``)
--------------------------------
``report.md`` (figures linked from ``figures/``), ``report.html`` (self-contained: styles inline,
figures embedded as base64 PNG), ``report.json`` (every number of the report: the ``answer``, the
hypotheses reports and per-learner matrices of every view, the paper's numbers), ``tests.txt`` (the
full hypothesis test log, every block headed by its task, modality and view; linked from the
appendix) and ``figures/*.png``:
``learning-curves-<task>.png`` (the paper's Figure 2, one panel per modality present, unit 0 and
the reference lines included) and ``<task>.png`` for a task whose plugin draws its own figure
through the ``conbots_task_figure`` hook (WESL: the paper's Figure 3, learning curve and letters),
for the first view's section; the other views' end in ``-<view name>`` (e.g.
``learning-curves-fc-under-guidance.png``); ``reliance-<task>[-<modality>].png`` (the reliance on the
teacher per unit, :mod:`.reliance_figure`); the appendix's ``training-teacher.png`` and ``training-learners.png`` (:mod:`.training_curves`) when
the run has training logs.

Robustness: :func:`conbots_cli.reporting.sections.robustness.robustness_section` renders an
optional section when a robustness results table is present (``RUN/robustness/scores.parquet`` or
``.csv``, or the folder passed as ``robustness=``); see there and ``docs/report.md``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from conbots_cli.analysis import paper_numbers
from conbots_cli.analysis.reliance import task_reliance
from conbots_cli.analysis.hypotheses import HypothesisRegistry, get_hypotheses, stats_options
from conbots_cli.analysis.ttest import OUTLIER_RULES, ttest_name
from conbots_cli.errors import ConbotsError
from conbots_cli.evaluation.views import VIEWS
from conbots_cli.reporting.document import Block, Bullets, Code, Heading, Image, Para, Table
from conbots_cli.reporting.learning import SLOPE_NAME as LEARNING_SLOPE
from conbots_cli.reporting.learning import TEST_NAME as LEARNING_TEST
from conbots_cli.reporting.no_nan import clean, without_nan
from conbots_cli.reporting.render import render_html, render_markdown
from conbots_cli.reporting.run_scores import REQUIRED_COLUMNS, RunScores, learner_matrix, load_run, read_scores
from conbots_cli.reporting.sections.conditions import analyse_conditions, conditions_section, shows_conditions
from conbots_cli.evaluation.views import PRIMARY_VIEW, VIEWS, View, view_for_key
from conbots_cli.reporting.answer import Answer, build_answer, verdict_table
from conbots_cli.reporting.remedies import remedies_for
from conbots_cli.reporting.sections.evaluation import (
    no_retention,
    no_skill_alone,
    evaluation_section,
    hypotheses_in_words,
    missing_view_section,
)
from conbots_cli.reporting.sections.hypotheses import ALPHA, summary_cell, test_log
from conbots_cli.reporting.sections.paper import paper_section
from conbots_cli.reporting.sections.reliance import reliance_section
from conbots_cli.reporting.sections.provenance import QUALITY_CARD, provenance_section, teacher_text, teacher_verdict_blocks
from conbots_cli.reporting.sections.robustness import ROBUSTNESS_DIR, find_robustness, robustness_section
from conbots_cli.reporting.task_analysis import CONDITION_NAMES, TaskAnalysis, analyse_task
from conbots_cli.reporting.training_curves import write_training_figures
from conbots_cli.runtime.io import write_json_atomic, write_text_atomic
from conbots_cli.runtime.jsonsafe import json_ready
from conbots_cli.tasks import get_registry, get_task

REPORT_DIR = "report"
FIGURES_DIR = "figures"
TEST_LOG = "tests.txt"
"""The full hypothesis test log, beside report.html (linked from its appendix)."""

RETENTION_CHOICES: tuple[str, ...] = ("teacher-visible", "teacher-hidden")
"""The former ``--retention`` choices: still accepted, but every view the run has is reported."""

Progress = Callable[[str], None]

__all__ = [
    "ALPHA",
    "Block",
    "Bullets",
    "CONDITION_NAMES",
    "Code",
    "Heading",
    "Image",
    "Para",
    "QUALITY_CARD",
    "REQUIRED_COLUMNS",
    "ROBUSTNESS_DIR",
    "ReportResult",
    "RunScores",
    "Table",
    "TaskAnalysis",
    "analyse_task",
    "build_report",
    "learner_matrix",
    "load_run",
    "read_scores",
    "render_html",
    "render_markdown",
    "robustness_section",
]


@dataclass
class ReportResult:
    """Files written by :func:`build_report`, the analyses behind them (every view's, primary
    first) and the answer."""

    out_dir: Path
    markdown: Path
    html: Path
    json: Path
    figures: list[Path]
    analyses: list[TaskAnalysis]
    notes: list[str]
    answer: Answer | None = None
    tests: Path | None = None


def _run_modality(scores: RunScores) -> str | None:
    try:
        return str(scores.manifest["config"]["env"]["coupling"]["modality"])
    except (KeyError, TypeError):
        return None


def _report_tasks(scores: RunScores, keys: Sequence[str], notes: list[str]) -> list[str]:
    """The tasks of the run's evaluations ``keys`` whose plugin is installed (notes the others)."""
    columns = scores.columns
    present = np.isin(columns["coupling"], list(keys))
    tasks = list(dict.fromkeys(columns["task"][present].tolist()))
    installed = get_registry().names
    for task in [t for t in tasks if t not in installed]:
        notes.append(f"task {task} is in the scores table but its plugin is not installed: left out")
    tasks = [t for t in tasks if t in installed]
    if not tasks:
        raise ConbotsError(f"{scores.source}: no task with an installed plugin to report on")
    return tasks


def _report_views(scores: RunScores, retention: str | None, notes: list[str]) -> list[View]:
    """The views of the run's scores, primary first (notes for the views it lacks);
    :class:`ConbotsError` when it has none, or for an unknown ``retention``."""
    if retention is not None:
        if retention not in RETENTION_CHOICES:
            raise ConbotsError(f"--retention {retention!r}: expected one of {', '.join(RETENTION_CHOICES)}")
        notes.append(f"--retention {retention} is no longer needed: the report shows every view the run has, "
                     f"{PRIMARY_VIEW.title.lower()} first")
    found = scores.values("coupling")
    views = [v for v in VIEWS if v.key in found]
    if not views:
        raise ConbotsError(f"{scores.source}: no evaluation with a known view (coupling {', '.join(found)}; expected "
                           f"{', '.join(v.key for v in VIEWS)})")
    if PRIMARY_VIEW not in views:
        notes.append(no_skill_alone(remedies_for(scores.root, scores.manifest)))
    if all(v.coupling != "none" for v in views):
        notes.append(no_retention(remedies_for(scores.root, scores.manifest)))
    return views


def _unscored_units(scores: RunScores, notes: list[str]) -> None:
    """A note when the scores hold fewer of the run's game units than it trained (an evaluation
    with ``--units``): the curves and every test then cover the scored units only."""
    config = scores.manifest.get("config") if isinstance(scores.manifest, Mapping) else None
    if not isinstance(config, Mapping) or "play" in config or not isinstance(config.get("units"), int):
        return
    trained = range(0 if config.get("save_untrained", True) else 1, int(config["units"]) + 1)
    scored = sorted({int(u) for u in scores.columns["unit"]})
    if scored and set(trained) - set(scored):
        shown = ", ".join(map(str, scored))
        notes.append(f"scored at game units {shown} of the run's {trained.start}..{trained.stop - 1} (an evaluation with "
                     f"--score-units): the curves, H1–H4 and H2's area cover those units only, and H3's first crossing is the "
                     f"first scored unit above θ; {remedies_for(scores.root, scores.manifest).score_every_unit()}")


def _check_overrides(tasks: Sequence[str], thresholds: Mapping[str, float], convergence_units: Mapping[str, int],
                     notes: list[str]) -> None:
    """One-line errors for overrides of unknown tasks or out of range; a note for each override."""
    for name in [*thresholds, *convergence_units]:
        if name not in tasks:
            raise ConbotsError(f"override for task {name!r}: the run's scores hold tasks {', '.join(tasks)}")
    for name, value in thresholds.items():
        if not 0.0 <= float(value) <= 1.0:
            raise ConbotsError(f"H3 threshold for {name!r}: {value}: expected a similarity within [0, 1]")
        notes.append(f"{name}: H3 threshold set to {float(value):g} for this report (the task's own is "
                     f"{get_task(name).info.h3_threshold:g})")
    for name, value in convergence_units.items():
        if int(value) < 0:
            raise ConbotsError(f"H4 convergence unit for {name!r}: {value}: expected >= 0")
        notes.append(f"{name}: H4 convergence unit set to {int(value)} for this report (the task's own is "
                     f"{get_task(name).info.h4_convergence_unit})")


def _analyse_all(scores: RunScores, tasks: Sequence[str], options: Mapping[str, Any], run_modality: str | None,
                 registry: HypothesisRegistry, say: Progress, coupling: str) -> list[TaskAnalysis]:
    """One :class:`TaskAnalysis` per (task, modality) of the evaluation ``coupling`` (a key of the
    score table's coupling column); the run's own modality first."""
    columns = scores.columns
    keep = columns["coupling"] == coupling
    analyses = []
    for task in tasks:
        present = set(columns["modality"][keep & (columns["task"] == task)].tolist())
        for modality in sorted(present, key=lambda m: (0 if m == run_modality else 1, m)):
            say(f"statistics: {task} {modality} ({coupling})")
            analyses.append(analyse_task(
                scores, task, modality, coupling=coupling, equal_var=options["equal_var"],
                outliers=options["outliers"], threshold=options["h3_thresholds"].get(task),
                convergence_unit=options["h4_convergence_units"].get(task), hypotheses=registry,
                stats_options=options["stats"],
            ))
    return analyses


def _introduction(scores: RunScores, title: str, options: Mapping[str, Any], run_modality: str | None) -> list[Block]:
    cfg = scores.manifest.get("config", {})
    return [Heading(1, title), Para(
        f"Learners trained with the virtual teacher (**connected**, '+') and without it (**not connected**, "
        f"'−'), {cfg.get('learners', '?')} per condition, {cfg.get('units', '?')} game units of "
        f"{cfg.get('steps_per_unit', '?')} steps, modality {run_modality or '?'}, teacher: "
        f"{teacher_text(scores.manifest)}. Verdicts: the {options['stats']['primary']} tests "
        f"({'paired' if options['stats']['paired'] else 'independent groups'}; docs/statistics.md); "
        f"paper-compatible lines: {options['test']}, outlier rule: {options['outliers']}, "
        f"α = {ALPHA}. Similarity is conbots' own scale (0–1, 1 = perfect; docs/scoring.md), not the paper's."
    )]


def _notes(notes: Sequence[str]) -> list[Block]:
    return [Bullets(tuple(f"note: {n}" for n in notes))] if notes else []


def _robustness(scores: RunScores, robustness: str | Path | None, equal_var: bool,
                say: Progress, fig_dir: Path | None = None) -> tuple[list[Block], dict[str, Any] | None]:
    section = robustness_section(find_robustness(scores.root, robustness), equal_var=equal_var, fig_dir=fig_dir)
    if section is None:
        return [Heading(2, "Robustness"), Para(
            f"No robustness results in `{scores.root / ROBUSTNESS_DIR}` (see docs/report.md for the "
            "expected table); the paper's Tables 4–5 are in report.json.")], None
    say("robustness tables")
    return section


def test_log_appendix(path: Path, out_dir: Path) -> list[Block]:
    """The appendix "Test log": where the full hypothesis test log is (:data:`TEST_LOG`)."""
    rel = path.relative_to(out_dir).as_posix()
    return [Heading(2, "Appendix: the full test log"), Para(
        f"Every test line of every task, modality and view (primary and sensitivity tests, the mixed model, the "
        f"paper-compatible t-tests), each block headed by its view: [{rel}]({rel}), beside this report.")]


def training_appendix(run: Path, fig_dir: Path) -> list[Block]:
    """The appendix "Training curves": the teacher's and the learners' training logs drawn by
    :func:`conbots_cli.reporting.training_curves.write_training_figures` (``conbots plot``), or why not."""
    figures = write_training_figures(run, fig_dir)
    blocks: list[Block] = [Heading(2, "Appendix: training curves")]
    if figures.teacher is not None:
        blocks.append(Image(figures.teacher, "The teacher's training, one point per iteration: its tracking similarity on "
                            "FC episodes, the GAIL reward, the discriminator and the policy's spread (metrics.jsonl)."))
    if figures.learners is not None:
        blocks.append(Image(figures.learners, "The learners' training logs (training.csv): one thin line per learner, "
                            "the condition's median bold, a running mean over a few updates; dotted lines end the game "
                            "units. Losses are the algorithm's own (A2C: policy and value; SAC: actor and critic)."))
    if figures.notes:
        blocks.append(Bullets(tuple(f"note: {note}" for note in figures.notes)))
    return blocks


def build_report(
    run: str | Path,
    out: str | Path | None = None,
    *,
    equal_var: bool = False,
    outliers: str = "none",
    retention: str | None = None,
    letters: Sequence[str] | None = None,
    robustness: str | Path | None = None,
    teacher_card: str | Path | None = None,
    title: str | None = None,
    notes: Sequence[str] = (),
    progress: Progress | None = None,
    thresholds: Mapping[str, float] | None = None,
    convergence_units: Mapping[str, int] | None = None,
    hypotheses: HypothesisRegistry | None = None,
    primary: str = "valid",
    paired: bool | None = None,
    h3_never: str = "U+1",
    mixed_model: bool = True,
    mixed_correlation: str = "greenhouse-geisser",
    confirmatory: Sequence[str] = ("H1", "H2", "H3", "H4"),
    confirmatory_view: str = "skill-alone",
    reference: str | None = None,
    location: str = "bootstrap-t",
) -> ReportResult:
    """Write the report of the run folder ``run`` into ``out`` (default ``RUN/report``).

    ``equal_var`` picks Student's t-test (default Welch's); ``outliers`` is ``"none"`` or
    ``"tukey"``. The report opens with the answer in words, then one section per evaluation view
    the run has, skill alone first (:mod:`conbots_cli.evaluation.views`); ``retention`` (the former
    ``--retention``: ``"teacher-visible"`` or ``"teacher-hidden"``) is still accepted, with a note,
    and changes nothing. ``letters`` names the episodes a task's own figure shows (WESL's letters;
    default: the task chooses); ``robustness`` is a robustness results table or folder (default
    ``RUN/robustness`` when it holds one); ``teacher_card`` is a teacher quality summary (JSON of
    ``conbots teacher-card``; default: ``teacher-card.json`` beside the run's teacher, if any);
    ``title`` heads the report (default: the run folder's name); ``notes`` are shown with the
    report's own notes (e.g. the pipeline's); ``thresholds`` and ``convergence_units`` override
    tasks' H3 thresholds and H4 convergence units by task name (stated in the report);
    ``hypotheses`` is the hypothesis registry (default: the built-ins and the installed plugins');
    ``primary`` (``"valid"`` or ``"paper"``), ``paired`` (``None``: the run's ``paired_seeds``),
    ``h3_never``, ``mixed_model``, ``mixed_correlation``, ``confirmatory``, ``confirmatory_view`` and
    ``location`` (H1 and H2's primary test: ``"bootstrap-t"`` or ``"betting"``) are the statistics options of :class:`~conbots_cli.analysis.hypotheses.HypothesisOptions`
    (docs/statistics.md; the confirmatory family is Holm-adjusted in the summary tables).
    ``reference`` is the condition every other is compared with when the run trains more than the
    paper's two (default ``alone``; :mod:`conbots_cli.reporting.sections.conditions`, which then
    opens the report).
    Returns the files written.
    """
    say = progress or (lambda text: None)
    if outliers not in OUTLIER_RULES:
        raise ConbotsError(f"--outliers {outliers!r}: expected one of {', '.join(OUTLIER_RULES)}")
    registry = hypotheses or get_hypotheses()
    if confirmatory_view not in {name for v in VIEWS for name in (v.name, v.key)}:
        raise ConbotsError(f"confirmatory view {confirmatory_view!r}: expected one of {', '.join(v.name for v in VIEWS)}")
    scores = load_run(run)
    out_dir = Path(out) if out is not None else scores.root / REPORT_DIR
    fig_dir = out_dir / FIGURES_DIR
    fig_dir.mkdir(parents=True, exist_ok=True)
    notes = list(notes)
    views = _report_views(scores, retention, notes)
    tasks = _report_tasks(scores, [v.key for v in views], notes)
    _unscored_units(scores, notes)
    thresholds, convergence_units = dict(thresholds or {}), dict(convergence_units or {})
    _check_overrides(tasks, thresholds, convergence_units, notes)
    options = {"test": ttest_name(equal_var), "equal_var": equal_var, "outliers": outliers,
               "views": [v.name for v in views], "primary_view": PRIMARY_VIEW.name,
               "learning_test": LEARNING_TEST, "learning_slope": LEARNING_SLOPE,
               "teacher_card": None if teacher_card is None else str(teacher_card),
               "h3_thresholds": thresholds, "h4_convergence_units": convergence_units,
               "stats": stats_options(scores.manifest, primary, paired, h3_never, mixed_model, mixed_correlation,
                                       tuple(confirmatory), confirmatory_view, location)}
    run_modality = _run_modality(scores)
    by_view = {v.name: _analyse_all(scores, tasks, options, run_modality, registry, say, v.key) for v in views}
    analyses = [a for v in views for a in by_view[v.name]]
    say("reliance on the teacher")
    reliances = [task_reliance(scores.columns, task=a.task, modality=a.modality, paired=bool(options["stats"]["paired"]))
                 for a in by_view[views[0].name]]
    remedies = remedies_for(scores.root, scores.manifest)
    answer = build_answer(by_view, {(r.task, r.modality): r for r in reliances}, remedies)

    conditions = analyse_conditions(scores, tasks, run_modality, options, reference) if shows_conditions(scores) else []
    if conditions:
        options["reference"] = conditions[0].reference

    title = title or f"conbots report: {scores.root.name}"
    names = [hyp.name for hyp in registry]
    per_unit = {hyp.name: hyp.per_unit for hyp in registry}
    blocks = _introduction(scores, title, options, run_modality)
    blocks += answer.blocks()
    blocks += teacher_verdict_blocks(scores.manifest, options.get("teacher_card"))
    blocks += [verdict_table(by_view, lambda a, name: summary_cell(a, name, per_unit[name]), names)]
    blocks += _notes(notes)
    blocks += [Heading(3, "The hypotheses, in words"), hypotheses_in_words(registry)]
    blocks += conditions_section(conditions, fig_dir, say)  # runs of more than two training conditions
    if PRIMARY_VIEW not in views:
        blocks += missing_view_section(PRIMARY_VIEW, no_skill_alone(remedies))
    for i, view in enumerate(views):
        suffix = "" if i == 0 else f"-{view.name}"
        blocks += evaluation_section(scores, tasks, by_view[view.name], registry, letters, fig_dir, say, view, suffix)
    blocks += reliance_section(reliances, fig_dir, remedies)
    blocks += paper_section(by_view, run_modality)
    robust_blocks, robust_data = _robustness(scores, robustness, equal_var, say, fig_dir)
    blocks += robust_blocks
    blocks += provenance_section(scores, options)
    tests_path = out_dir / TEST_LOG
    blocks += test_log_appendix(tests_path, out_dir)
    say("training curves")
    blocks += training_appendix(scores.root, fig_dir)
    blocks = without_nan(blocks)
    figure_files = [b.path for b in blocks if isinstance(b, Image)]

    say("writing report.md, report.html, report.json, tests.txt")
    md_path, html_path, json_path = out_dir / "report.md", out_dir / "report.html", out_dir / "report.json"
    write_text_atomic(tests_path, clean(test_log(analyses)))
    write_text_atomic(md_path, render_markdown(blocks, out_dir))
    write_text_atomic(html_path, render_html(blocks, title))
    write_json_atomic(json_path, json_ready({
        "format": "conbots.report/2",
        "run": str(scores.root),
        "answer": answer.to_dict(),
        "options": options,
        "views": [{"name": v.name, "title": v.title, "evaluation_key": v.key, "description": v.description}
                  for v in views],
        "tasks": [{**a.to_dict(), "view": view_for_key(a.coupling).name} for a in analyses],
        "reliance": [r.to_dict() for r in reliances],
        **({"conditions": [c.to_dict() for c in conditions]} if conditions else {}),
        "robustness": robust_data,
        "paper": paper_numbers.as_dict(),
        "figures": [p.relative_to(out_dir).as_posix() for p in figure_files],
        "tests": tests_path.relative_to(out_dir).as_posix(),
        "notes": notes,
    }))
    return ReportResult(out_dir, md_path, html_path, json_path, figure_files, analyses, notes, answer, tests_path)
