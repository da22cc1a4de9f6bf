"""``conbots report RUN``: hypotheses H1–H4, the paper's tables and figures (Markdown + HTML).

Thin: parses the flags, shows progress, calls :func:`conbots_cli.report.build_report` and prints
the one-line summaries. See ``docs/report.md``.
"""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

console = Console(highlight=False)


def register(app: typer.Typer) -> None:
    """Add ``report`` to ``app``."""

    @app.command("report")
    def report(
        run: Path = typer.Argument(..., help="Run folder (conbots train-learner + conbots evaluate)."),
        out: Path | None = typer.Option(None, "--out", help="Output folder (default: RUN/report)."),
        equal_var: bool = typer.Option(False, "--equal-var", help="Student's t-test (pooled variance) instead of Welch's."),
        outliers: str = typer.Option("none", "--outliers", help="Outlier rule per test: none or tukey (1.5 IQR fences)."),
        coupling: str = typer.Option("teacher", "--coupling", help="Which evaluation to report: teacher (as trained) or none."),
        letter: list[str] = typer.Option([], "--letter", help="WESL letter to draw in Figure 3 (repeatable; default 6 spread over a-z)."),
        robustness: Path | None = typer.Option(
            None, "--robustness", help="Robustness results table or folder (default: RUN/robustness if present)."
        ),
    ) -> None:
        """Test H1-H4 per task and write report.md, a self-contained report.html, report.json and PNG figures."""
        from ..report import build_report

        with console.status("report") as status:
            result = build_report(
                run, out, equal_var=equal_var, outliers=outliers, coupling=coupling,
                letters=list(letter) or None, robustness=robustness,
                progress=lambda text: status.update(f"report: {text}"),
            )
        for analysis in result.analyses:
            console.print(f"[bold]{analysis.task.upper()} ({analysis.modality})[/]")
            for line in (analysis.hypotheses or {}).get("summary", ["not testable"]):
                console.print("  " + escape(line))
        for note in result.notes:
            console.print(f"[yellow]note:[/] {escape(note)}")
        console.print(f"wrote {result.markdown}, {result.html}, {result.json} and {len(result.figures)} figures in {result.out_dir / 'figures'}")
