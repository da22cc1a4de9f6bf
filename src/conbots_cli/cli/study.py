"""``conbots study STUDY.toml --out DIR``: a declared grid of learner runs, locally or on a Ray cluster.

Thin: reads the study file (or a preset of :mod:`conbots_cli.experiments.study.presets`), builds
the executor (:func:`conbots_cli.runtime.executors.make_executor`), shows progress and calls
:func:`conbots_cli.experiments.study.runner.run_study`, then writes the findings
(:func:`conbots_cli.experiments.study.findings.write_findings`). See ``docs/study.md``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from conbots_cli.cli.progress import progress_display
from conbots_cli.cli.options import executor_workers, workers_flag
from conbots_cli.runtime.executors import EXECUTORS, make_executor

console = Console(highlight=False, soft_wrap=True)


def register(app: typer.Typer) -> None:
    """Add ``study`` to ``app``."""

    @app.command("study")
    def study(
        ctx: typer.Context,
        study_file: str | None = typer.Argument(None, help="Study file (TOML, YAML or JSON) or the name of a shipped preset (--list).", metavar="STUDY"),
        out: Path | None = typer.Option(None, "--out", help="Study folder (created; rerun to resume).", rich_help_panel="Output", metavar="DIR", show_default="required, but with --dry-run or --list"),
        dry_run: bool = typer.Option(False, "--dry-run", help="Print the cells and a cost estimate (measured now), run nothing.", rich_help_panel="Run"),
        list_presets: bool = typer.Option(False, "--list", help="List the shipped study presets and exit.", rich_help_panel="Run"),
        executor: str = typer.Option("local", "--executor", help=f"Where the work runs: {', '.join(EXECUTORS)} (results do not depend on it).", rich_help_panel="Execution"),
        workers: int = workers_flag("local: worker processes; ray without --address: CPUs of the private instance (results do not depend on it)."),
        address: str | None = typer.Option(None, "--address", help="ray: auto, HOST:PORT or ray://HOST:10001.", rich_help_panel="Execution", show_default="a private local instance"),
        max_retries: int = typer.Option(3, "--max-retries", help="Reruns of work whose worker died (not of work that raised an error).", rich_help_panel="Execution"),
        force: bool = typer.Option(False, "--force", help="Start over: every cell's run folder is cleared first.", rich_help_panel="Execution"),
    ) -> None:
        """Run a declared grid of learner runs (axes: any run-config field, plus seeds); write one findings table."""
        # the study trains, evaluates and analyses: torch, scipy, matplotlib load lazily, so `conbots --help` starts fast
        from conbots_cli.errors import ConbotsError
        from conbots_cli.experiments.study.config import read_study
        from conbots_cli.experiments.study.presets import preset_names, resolve_study_file

        if list_presets:
            for name in preset_names():
                console.print(name)
            return
        if study_file is None:
            raise ConbotsError("STUDY is required: a study file or the name of a preset (conbots study --list)")
        path = resolve_study_file(study_file)
        config, base = read_study(path)
        if dry_run:
            _dry_run(config, base, path, out, workers)
            return
        if out is None:
            raise ConbotsError("--out DIR is required (the study folder to write)")
        _run(config, base, path, out, executor, executor_workers(ctx, executor, workers), address, max_retries, force)


def _dry_run(config: Any, base: Path, path: Path, out: Path | None, workers: int) -> None:
    print_estimate(config, base, str(path), out, workers)


def print_estimate(config: Any, base: Path, source: str, out: Path | None, workers: int) -> None:
    """Print every cell of the study ``config`` and the estimated cost of training and evaluating
    them on ``workers`` workers, from costs measured now (:mod:`conbots_cli.experiments.study.estimate`)."""
    from conbots_cli.experiments.study.estimate import (
        evaluation_seconds, measure_evaluation_cost, measure_step_cost, parallel_seconds, snapshots_of,
    )
    from conbots_cli.experiments.study.runner import plan_study, population_shares
    from conbots_cli.tasks import get_task

    cells, configs = plan_study(config, base, Path(out or "study").resolve(), source)
    spec = config.evaluate
    views = len(spec.views)
    episodes = {task: (spec.episodes.get(task) if isinstance(spec.episodes, dict) else spec.episodes)
                or get_task(task).info.evaluation_size for task in spec.tasks}
    console.print(f"{config.name}: {len(cells)} cells × {config.seeds} seeds ({source})")
    steps_total, snapshots_total = 0, 0
    for cell in cells:
        run = configs[cell.label]
        steps = config.seeds * len(run.conditions) * run.units * run.steps_per_unit
        steps_total += steps
        snapshots_total += snapshots_of(run, spec.units)
        console.print(f"  {cell.label}: {config.seeds} learners × {len(run.conditions)} conditions "
                      f"({', '.join(run.conditions)}) × {run.units} units × {run.steps_per_unit} steps = {steps:,} learner-steps; "
                      f"evaluated: {snapshots_of(run, spec.units)} snapshots × {views} views × "
                      + ", ".join(f"{count} {task}" for task, count in episodes.items()) + " episodes")
    if config.teachers:
        console.print(f"  teachers trained once: {', '.join(config.teachers)} (not in the estimate)")
    first = configs[cells[0].label]
    chains = config.seeds * len(first.conditions)
    shares = population_shares(chains, len(cells), workers, config.population)
    cost = measure_step_cost(first, -(-chains // shares))
    training = steps_total * cost.seconds_per_step / max(1, min(workers, len(cells) * shares))
    console.print(f"training: {steps_total:,} learner-steps × {cost.text()} on {workers} worker(s) ≈ "
                  f"{training / 60:.1f} min ({training:.0f} s)")
    costs = measure_evaluation_cost(first, list(spec.tasks), list(spec.views), seed=spec.seed, task_options=spec.task_options)
    per_cell = [evaluation_seconds(costs, snapshots_of(configs[cell.label], spec.units), episodes, views) for cell in cells]
    evaluation = parallel_seconds(per_cell, workers)
    console.print(f"evaluation: {snapshots_total:,} snapshots × {views} views × "
                  + ", ".join(f"{count} {task}" for task, count in episodes.items()) + " episodes; "
                  + "; ".join(cost_.text() for cost_ in costs.values())
                  + f"; one process per cell on {workers} worker(s) ≈ {evaluation / 60:.1f} min ({evaluation:.0f} s)")
    total = training + evaluation
    console.print(f"cost: ≈ {total / 60:.1f} min ({total:.0f} s) of training and evaluation"
                  + (" (the teachers come on top)" if config.teachers else ""))


def _run(config: Any, base: Path, path: Path, out: Path, executor: str, workers: int | None, address: str | None,
         max_retries: int, force: bool) -> None:
    from conbots_cli.experiments.study.findings import write_findings
    from conbots_cli.experiments.study.runner import run_study
    from conbots_cli.runtime.executors import Event
    from conbots_cli.runtime.run_folder import lock_folder

    progress = progress_display(
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn(),
        console=console, transient=False,
    )
    cells_bar = progress.add_task("cells", total=None)
    units_bar = progress.add_task("game units", total=None)

    def on_plan(total: int, done: int, pending_units: int) -> None:
        progress.update(cells_bar, total=total, completed=done)
        progress.update(units_bar, total=pending_units)
        progress.start()

    def on_event(event: Any) -> None:
        if isinstance(event, Event) and event.kind == "unit_done":
            progress.advance(units_bar)

    def on_cell(cell: Any) -> None:
        progress.update(cells_bar, advance=1, description=f"cells (last: {cell.label})")

    with make_executor(executor, workers=workers, address=address, max_retries=max_retries) as engine:
        try:
            with lock_folder(out, "study folder"):
                summary = run_study(out, config, base, engine, source=str(path), force=force, on_event=on_event,
                                    on_plan=on_plan, on_cell=on_cell)
        finally:
            progress.stop()
    outputs = write_findings(out)
    if config.robustness is not None:  # a robustness grid: its Tables 4-5 and heat map from the study's cells
        from conbots_cli.experiments.study.robustness import write_robustness

        outputs += write_robustness(out, config, base)
    rate = f", {summary.learner_steps / summary.wall_seconds:,.0f} learner-steps/s" if summary.learner_steps and summary.wall_seconds else ""
    console.print(f"{summary.out}: {summary.cells} cells ({summary.cells_skipped} already done; "
                  f"{summary.learner_steps:,} learner-steps trained in {summary.wall_seconds:.1f} s{rate}); wrote "
                  + ", ".join(str(p) for p in outputs))
