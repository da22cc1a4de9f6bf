"""The CLI's contract: version, one-line errors with exit 2, Ctrl-C reported and exit 130."""

from __future__ import annotations

import pytest

from conbots_cli import __version__
from conbots_cli import cli


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"conbots {__version__}"


def test_unknown_command_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["no-such-command"]) == 2
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err + captured.out


def test_a_bad_config_file_is_one_line_and_exit_2(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    config = tmp_path / "run.toml"
    config.write_text("learners = [unclosed\n")
    assert cli.main(["train-learner", "--config", str(config), "--out", str(tmp_path / "run")]) == 2
    err = capsys.readouterr().err
    assert str(config) in err and "Traceback" not in err
    assert len(err.strip().splitlines()) == 1


def test_ctrl_c_inside_a_command_is_reported_and_exits_130(capsys: pytest.CaptureFixture[str]) -> None:
    def interrupted() -> None:
        raise KeyboardInterrupt

    cli.app.command("interrupt-me", hidden=True)(interrupted)
    try:
        assert cli.main(["interrupt-me"]) == 130
    finally:
        cli.app.registered_commands.pop()
    assert "interrupted" in capsys.readouterr().err
