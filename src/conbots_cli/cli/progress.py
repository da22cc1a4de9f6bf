"""The commands' progress display: rich bars on a terminal, plain lines in a log, nothing with ``--quiet``.

:func:`progress_display` takes the arguments of ``rich.progress.Progress`` and returns one when the
console is a terminal. When it is not (output piped to a file or a CI log, where rich's redrawn bars
come out as ``━━ 3… 0… 0…``) it returns a :class:`PlainProgress` with the same methods the commands
use, which writes one line when a bar finishes (``learner 0 connected unit 3: 1500/1500 in 12 s``)
and at most one line per :data:`PLAIN_EVERY` seconds per bar while it runs. ``conbots --quiet``
(:func:`set_quiet`) silences both, and the commands' stage headers printed through the display's
``console``; results, notes and errors are printed as usual.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from rich.console import Console
from rich.progress import Progress

PLAIN_EVERY = 30.0
"""Seconds between two plain progress lines of one running bar."""

_QUIET = {"on": False}


def set_quiet(value: bool) -> None:
    """``conbots --quiet``: no progress output from any command of this process."""
    _QUIET["on"] = bool(value)


def is_quiet() -> bool:
    return _QUIET["on"]


@dataclass
class _Bar:
    description: str
    total: float | None
    completed: float
    fields: dict[str, Any]
    started: float
    printed: float
    finished: bool = False


def _number(value: float) -> str:
    return f"{value:.0f}" if float(value).is_integer() else f"{value:.1f}"


class PlainProgress:
    """Line-per-bar progress for a console that is not a terminal (module docstring); the subset of
    ``rich.progress.Progress`` the commands use. ``quiet`` prints nothing at all."""

    def __init__(self, console: Console, quiet: bool = False, every: float = PLAIN_EVERY) -> None:
        # lines in a log are not wrapped at 80 columns (a non-terminal console's default width)
        self.console = Console(quiet=True) if quiet else Console(
            file=console.file, stderr=console.stderr, soft_wrap=True, highlight=False, markup=True
        )
        self.quiet = quiet
        self.every = every
        self._bars: dict[int, _Bar] = {}
        self._next = 0

    # rich.progress.Progress's interface -------------------------------------------------------
    def __enter__(self) -> PlainProgress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def add_task(self, description: str, start: bool = True, total: float | None = 100.0, completed: float = 0,
                 visible: bool = True, **fields: Any) -> int:
        task_id = self._next
        self._next += 1
        now = time.monotonic()
        self._bars[task_id] = _Bar(description, total, float(completed), dict(fields), now, now)
        self._check(task_id)
        return task_id

    def update(self, task_id: int, *, total: float | None = None, completed: float | None = None,
               advance: float | None = None, description: str | None = None, **fields: Any) -> None:
        bar = self._bars.get(task_id)
        if bar is None:
            return
        if total is not None:
            bar.total = float(total)
        if completed is not None:
            bar.completed = float(completed)
        if advance is not None:
            bar.completed += float(advance)
        if description is not None:
            bar.description = description
        bar.fields.update({k: v for k, v in fields.items() if k not in ("visible", "refresh")})
        self._check(task_id)

    def advance(self, task_id: int, advance: float = 1) -> None:
        self.update(task_id, advance=advance)

    def remove_task(self, task_id: int) -> None:
        bar = self._bars.pop(task_id, None)
        if bar is not None and not bar.finished and bar.completed > 0:
            self._line(bar)

    # lines -------------------------------------------------------------------------------------
    def _check(self, task_id: int) -> None:
        bar = self._bars[task_id]
        if bar.finished:
            return
        if bar.total is not None and bar.total > 0 and bar.completed >= bar.total:
            bar.finished = True
            self._line(bar)
        elif time.monotonic() - bar.printed >= self.every and bar.completed > 0:
            self._line(bar)

    def _line(self, bar: _Bar) -> None:
        bar.printed = time.monotonic()
        if self.quiet:
            return
        count = _number(bar.completed) if bar.total is None else f"{_number(bar.completed)}/{_number(bar.total)}"
        info = str(bar.fields.get("info") or "")
        seconds = bar.printed - bar.started
        self.console.print(f"{bar.description.rstrip()}: {count} in {seconds:.0f} s" + (f"  {info}" if info else ""))


def progress_display(*columns: Any, console: Console, **options: Any) -> Progress | PlainProgress:
    """``rich.progress.Progress(*columns, console=console, **options)`` on a terminal, else a
    :class:`PlainProgress`; with ``--quiet`` a silent one either way."""
    if is_quiet():
        return PlainProgress(console, quiet=True)
    if not console.is_terminal:
        return PlainProgress(console)
    return Progress(*columns, console=console, **options)


__all__ = ["PLAIN_EVERY", "PlainProgress", "is_quiet", "progress_display", "set_quiet"]
