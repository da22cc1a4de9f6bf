"""``conbots evaluate``: score every learner snapshot of a run on task episodes.

Thin: parses the flags, shows progress, calls :func:`conbots_cli.evaluation.run_evaluation.evaluate_run` and prints
the per-unit medians over learners per condition (the report's statistic). See ``docs/learners.md``.
"""

from __future__ import annotations

from pathlib import Path

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from conbots_cli.conditions.registry import ordered
from conbots_cli.evaluation.run_evaluation import EvaluateSummary, evaluate_run
from conbots_cli.evaluation.views import VIEWS, legacy_views
from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.executors import Event
from conbots_cli.runtime.file_kinds import wrong_kind_hint
from conbots_cli.cli.next_step import next_step, run_folder_of
from conbots_cli.cli.options import (deprecated, deprecated_flag, episodes_flag, parse_episodes, split_values, task_flag,
                                     task_option_flag, task_option_overrides, view_flag, workers_flag)
from conbots_cli.cli.overrides import merge, parse_sets, set_flag, with_sets
from conbots_cli.evaluation.config import EvaluateConfig
from conbots_cli.runtime.config import build_config
from conbots_cli.cli.train_learner import make_progress
from conbots_cli.runtime.runs import RunLayout, require_manifest, run_folder

console = Console(highlight=False, soft_wrap=True)
EVALUATION_LABELS = {view.key: f"{view.name} ({view.description})" for view in VIEWS}
"""Evaluation key → the view's name and what it is, for the console."""


def medians_tables(summary: EvaluateSummary) -> list[Table]:
    """One table per (task, view): a row per unit, per condition the median over learners of the
    learner's mean similarity (and of its mean Fréchet distance), as the report's learning curves."""
    tables = []
    order = [view.key for view in VIEWS]
    values = summary.medians or summary.means
    groups = sorted({(task, coupling) for task, coupling, _, _ in values},
                    key=lambda group: (group[0], order.index(group[1]) if group[1] in order else len(order), group[1]))
    for task, coupling in groups:
        conditions = ordered({c for t, k, c, _ in values if (t, k) == (task, coupling)})
        units = sorted({u for t, k, _, u in values if (t, k) == (task, coupling)})
        label = EVALUATION_LABELS.get(coupling, f"coupling {coupling}")
        table = Table(title=f"{task}, {label}: median over learners of similarity (Fréchet distance, board units)", box=box.SIMPLE)
        table.add_column("unit", justify="right")
        for condition in conditions:
            table.add_column(condition, justify="right")
        for unit in units:
            cells = []
            for condition in conditions:
                value = values.get((task, coupling, condition, unit))
                cells.append("–" if value is None else f"{value[0]:.3f} ({value[1]:.1f})")
            table.add_row(str(unit), *cells)
        tables.append(table)
    return tables


means_tables = medians_tables
"""The former name (the console shows medians, as the report does)."""


FLAG_OF_FIELD = {"tasks": "--task", "views": "--view", "episodes": "--episodes", "units": "--score-units", "noise.kind": "--noise",
                 "noise.level": "--noise-level", "seed": "--eval-seed", "teacher": "--teacher"}
"""The evaluation config's fields → the flag that sets each."""


def flag_error(exc: ConbotsError, flags: dict[str, object]) -> ConbotsError:
    """``exc`` reworded to name the flag when the config field it names was given as one
    (``--noise 'loud': Input should be …``); else ``exc``."""
    message = str(exc)
    for field, value in flags.items():
        if value is not None and message.startswith(f"{field}: "):
            shown = ",".join(map(str, value)) if isinstance(value, (list, tuple)) else value
            return ConbotsError(f"{FLAG_OF_FIELD[field]} {shown!r}: {message.removeprefix(field + ': ')}")
    return exc


def reference_lines(run: Path) -> list[str]:
    """One line per (task, evaluation) with its reference lines' mean similarity (and mean Fréchet
    distance) from ``RUN/references.csv``; none when the file is absent."""
    # pyarrow (through reporting.run_scores) is imported here: it is slow to import at start-up
    from conbots_cli.evaluation.references import REFERENCE_NAMES
    from conbots_cli.reporting.run_scores import REFERENCES_CSV, read_reference_means

    means = read_reference_means(run / REFERENCES_CSV)
    lines = []
    order = [view.key for view in VIEWS]
    for task, key in sorted({(t, k) for t, k, _ in means}, key=lambda g: (g[0], order.index(g[1]) if g[1] in order else 9)):
        values = ", ".join(f"{name} {means[task, key, name][0]:.3f} ({means[task, key, name][1]:.1f})"
                           for name in REFERENCE_NAMES if (task, key, name) in means)
        lines.append(f"{task}, {EVALUATION_LABELS.get(key, key)}: reference lines {values}")
    return lines


def register(app: typer.Typer) -> None:
    """Add ``evaluate`` to ``app``."""

    @app.command("evaluate")
    def evaluate(
        run: Path = typer.Argument(..., help="Run folder written by conbots train-learner.", metavar='RUN'),
        task: list[str] = task_flag("Task to evaluate on (repeatable, or a comma list: --task fc,wesl).", "the run's training task"),
        view: list[str] = view_flag(),
        coupling: str | None = deprecated_flag("--coupling", "--view"),
        retention: str | None = deprecated_flag("--retention", "--view"),
        episodes_text: str | None = episodes_flag(),
        units: str | None = typer.Option(None, "--score-units", help="Game units whose snapshots are scored (comma list: 4,5); scores already there are kept.", rich_help_panel="Run", metavar="UNITS", show_default="every snapshot"),
        noise: str | None = typer.Option(None, "--noise", help="Learner's visual noise while evaluated: normal, uniform, uniform-redraw or none.", rich_help_panel="Environment", metavar="TYPE", show_default="the run's"),
        noise_level: float | None = typer.Option(None, "--noise-level", help="Size of that noise in board units (normal: SD; uniform: radius).", rich_help_panel="Environment", metavar='BOARD_UNITS', show_default="the type's"),
        eval_noise: str | None = deprecated_flag("--eval-noise", "--noise"),
        eval_noise_level: float | None = deprecated_flag("--eval-noise-level", "--noise-level"),
        config: Path | None = typer.Option(None, "--config", help="Evaluation config file (TOML, YAML or JSON; examples/configs/evaluate.toml); flags override it.", rich_help_panel="Run", metavar="FILE", show_default="none"),
        eval_seed: int | None = typer.Option(None, "--eval-seed", min=0, help="Seed of the evaluation episodes and their noise.", rich_help_panel="Run", show_default="0"),
        teacher: str | None = typer.Option(None, "--teacher", help="The run's teacher file, if it moved (checksum must match).", rich_help_panel="Run", metavar='TEACHER', show_default="the run's"),
        task_option: list[str] = task_option_flag(),
        workers: int = workers_flag(),
        force: bool = typer.Option(False, "--force", help="Redo these tasks' evaluations from scratch.", rich_help_panel="Execution"),
        sets: list[str] = set_flag("episodes=10"),
    ) -> None:
        """Score every snapshot of RUN on each task's evaluation episodes; write RUN/scores.parquet and .csv."""
        run = run_folder_of(run)  # a reproduce folder: its run/
        hint = wrong_kind_hint(run, "learner-run")  # a teacher folder: say what to pass
        if hint:
            raise ConbotsError(hint)
        if eval_noise is not None:
            deprecated("--eval-noise", f"--noise {eval_noise}")
            noise = noise if noise is not None else eval_noise
        if eval_noise_level is not None:
            deprecated("--eval-noise-level", f"--noise-level {eval_noise_level:g}")
            noise_level = noise_level if noise_level is not None else eval_noise_level
        if (coupling is not None or retention is not None) and not view:
            names = ",".join(v.name for v in legacy_views(coupling, retention))
            deprecated("--coupling" if coupling is not None else "--retention", f"--view {names}")
        flags = {
            "tasks": split_values(task) or None,
            "views": split_values(view) or None,
            "episodes": parse_episodes(episodes_text),
            "units": units,
            "noise.kind": noise,
            "noise.level": noise_level,
            "seed": eval_seed,
            "teacher": teacher,
        }
        try:
            settings = with_sets(sets, lambda: build_config(EvaluateConfig, config, **merge(parse_sets(sets), {
                **flags, **task_option_overrides(task_option)})))
        except ConbotsError as exc:
            raise flag_error(exc, flags) from None
        tasks = list(settings.tasks)
        if not tasks:
            manifest = require_manifest(RunLayout(run))
            tasks = [manifest["config"]["env"]["task"]]
        progress = make_progress()
        bar = progress.add_task("evaluation (snapshot × task)", total=None)

        def on_plan(total: int) -> None:  # called once the inputs are validated
            progress.update(bar, total=total)
            progress.start()

        def on_event(event: Event) -> None:
            if event.kind == "eval_done":
                progress.advance(bar, event.value)

        try:
            with run_folder(RunLayout(run)).lock(create=False):  # one writer per run folder
                summary = evaluate_run(
                    run,
                    tasks,
                    views=list(settings.views),
                    coupling=coupling,
                    retention=retention,
                    episodes=settings.episodes,
                    noise=settings.noise.kind,
                    noise_level=settings.noise.level,
                    seed=settings.seed,
                    workers=workers,
                    force=force,
                    teacher=settings.teacher,
                    on_event=on_event,
                    on_plan=on_plan,
                    task_options=settings.task_options,
                    units=settings.units,
                )
        finally:
            progress.stop()
        for table in medians_tables(summary):
            console.print(table)
        for line in reference_lines(summary.run_dir):
            console.print(line)
        if summary.damaged:
            console.print(
                f"[yellow]note:[/] {len(summary.damaged)} snapshot(s) damaged and skipped (first: {summary.damaged[0]}): "
                "rerun the train-learner command of this run (it rewrites them), then evaluate again"
            )
        if summary.missing_snapshots:
            console.print(
                f"[yellow]note:[/] {summary.missing_snapshots} snapshots are missing (training unfinished?): "
                "rerun the train-learner command of this run, then evaluate again"
            )
        console.print(
            f"{summary.evaluated} snapshot evaluations done, {summary.skipped} already there; wrote "
            + ", ".join(str(path) for path in summary.tables)
        )
        next_step("report", summary.run_dir, why="the answer, H1–H4 in every view, figures")
