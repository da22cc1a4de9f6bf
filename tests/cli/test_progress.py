"""Plain line-per-bar progress when stdout is not a terminal, and ``conbots --quiet``."""

from __future__ import annotations

import io

from rich.console import Console
from rich.progress import Progress

from conbots_cli.cli import progress as progress_module
from conbots_cli.cli.app import main
from conbots_cli.cli.progress import PlainProgress, progress_display, set_quiet


def _console(terminal: bool) -> tuple[Console, io.StringIO]:
    stream = io.StringIO()
    return Console(file=stream, force_terminal=terminal, width=60), stream


def test_a_terminal_gets_rich_bars_a_log_gets_plain_lines():
    terminal, _ = _console(True)
    log, _ = _console(False)
    assert isinstance(progress_display(console=terminal), Progress)
    assert isinstance(progress_display(console=log), PlainProgress)


def test_plain_progress_prints_one_line_per_finished_bar_unwrapped():
    console, stream = _console(False)
    with PlainProgress(console, every=1e9) as display:
        long = "  learner 0 connected unit 3 with a description longer than the sixty columns"
        bar = display.add_task(long, total=1500)
        for _ in range(6):
            display.update(bar, advance=250)
        display.remove_task(bar)
        other = display.add_task("game units", total=None)
        display.advance(other, 2)
        display.remove_task(other)
        display.console.print("[bold][4/6] learners[/]: stage header")
    lines = stream.getvalue().splitlines()
    assert len(lines) == 3, lines
    assert lines[0].startswith(long + ": 1500/1500 in ") and lines[0].endswith(" s")
    assert lines[1].startswith("game units: 2 in ")
    assert lines[2] == "[4/6] learners: stage header"  # markup rendered, no control codes
    assert "\x1b" not in stream.getvalue() and "━" not in stream.getvalue()


def test_plain_progress_heartbeat_is_throttled(monkeypatch):
    console, stream = _console(False)
    now = [0.0]
    monkeypatch.setattr(progress_module.time, "monotonic", lambda: now[0])
    display = PlainProgress(console, every=30.0)
    bar = display.add_task("teacher", total=100, info="")
    for t, done in ((10, 10), (40, 20), (45, 30), (80, 40)):  # lines at 40 s and 80 s only
        now[0] = float(t)
        display.update(bar, completed=done, info=f"it {done // 10}/10")
    lines = stream.getvalue().splitlines()
    assert [line.split(":")[1].split(" in ")[0].strip() for line in lines] == ["20/100", "40/100"]
    assert lines[0].endswith("in 40 s  it 2/10")


def test_quiet_silences_bars_and_headers():
    console, stream = _console(True)
    set_quiet(True)
    try:
        display = progress_display(console=console)
        bar = display.add_task("x", total=1)
        display.advance(bar)
        display.console.print("header")
    finally:
        set_quiet(False)
    assert stream.getvalue() == ""


def test_quiet_flag_sets_quiet_mode(capsys):
    try:
        assert main(["--quiet", "algos"]) == 0
        assert progress_module.is_quiet()
        assert "a2c" in capsys.readouterr().out  # results still print
        assert main(["algos"]) == 0
        assert not progress_module.is_quiet()
    finally:
        set_quiet(False)
