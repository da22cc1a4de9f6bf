"""``conbots algos`` and ``--algo`` on the learner commands."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time

import pytest

from conbots_cli.cli import algos, main
from conbots_cli.runtime.plugins import hookimpl, plugin_manager
from conbots_cli.learners.named import named_algorithm
from conbots_cli.learners.sac import SAC_ALGORITHM
from error_lines import one_error_line as _one_error_line


def test_algos_lists_the_registry_with_sources_and_defaults(capsys, monkeypatch):
    monkeypatch.setattr(algos.console, "width", 250)  # wide enough for the rows not to wrap
    assert main(["algos"]) == 0
    out = capsys.readouterr().out
    for name in ("a2c (default)", "ppo", "sac", "td3", "heuristic", "motionless"):
        assert name in out
    assert "stable-baselines3 SAC" in out and "buffer_size 1000000" in out and "learning_rate 0.0007" in out
    assert main(["algos", "td3"]) == 0
    out = capsys.readouterr().out
    assert "[td3]" in out and "policy_delay" in out and "action_noise_sigma" in out  # keys never wrap
    assert main(["algos", "nope"]) == 2
    assert re.search(r"unknown learner algorithm 'nope': available are a2c, heuristic, motionless, ppo, sac, .*td3", _one_error_line(capsys))


def test_a_plugins_named_entry_is_listed_with_its_plugin(capsys, monkeypatch):
    class Plugin:
        @hookimpl
        def conbots_learner_algorithms(self):
            return [named_algorithm("sac-cli-test", SAC_ALGORITHM, "four gradient steps", gradient_steps=4)]

    plugin = Plugin()
    plugin_manager().register(plugin, name="cli-test-plugin")
    monkeypatch.setattr(algos.console, "width", 250)  # wide enough for the rows not to wrap
    try:
        assert main(["algos"]) == 0
        out = capsys.readouterr().out
        assert "sac-cli-test" in out and "plugin cli-test-plugin" in out and "gradient_steps 4" in out
    finally:
        plugin_manager().unregister(plugin)


def test_train_learner_algo_flag(tmp_path, capsys):
    run = tmp_path / "run"
    args = ["--learners", "1", "--units", "1", "--steps-per-unit", "30", "--conditions", "alone"]
    assert main(["train-learner", "--out", str(run), "--algo", "heuristic", *args]) == 0
    assert "2 snapshots written" in capsys.readouterr().out
    assert json.loads((run / "manifest.json").read_text())["config"]["algo"] == "heuristic"
    assert main(["train-learner", "--out", str(tmp_path / "x"), "--algo", "nope", *args]) == 2
    assert re.search("available are a2c, heuristic, motionless, ppo, sac, .*td3", _one_error_line(capsys))
    bad = tmp_path / "bad.toml"
    bad.write_text('algo = "sac"\n[sac]\nbatch_size = 0\n')
    assert main(["train-learner", "--out", str(tmp_path / "y"), "--config", str(bad), *args]) == 2
    assert "[sac] batch_size: Input should be greater than or equal to 1" in _one_error_line(capsys)
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


def test_robustness_and_reproduce_refuse_an_unknown_algo(tmp_path, capsys):
    assert main(["robustness", "--out", str(tmp_path / "r"), "--algo", "nope"]) == 2
    assert "unknown learner algorithm 'nope'" in _one_error_line(capsys)
    assert main(["reproduce", "--out", str(tmp_path / "p"), "--algo", "nope"]) == 2
    assert "learners.algo: unknown learner algorithm 'nope'" in _one_error_line(capsys)


@pytest.mark.slow
def test_train_learner_sac_resumes_exactly_after_sigkill(tmp_path, capsys):
    """``conbots train-learner --algo sac`` killed (SIGKILL) after its first unit's snapshot, then
    rerun: the same snapshots, byte for byte, as an uninterrupted run."""
    config = tmp_path / "sac.toml"
    config.write_text('algo = "sac"\n[sac]\nlearning_starts = 20\nbatch_size = 8\nbuffer_size = 300\nnet_arch = [16, 16]\n')
    args = ["--config", str(config), "--learners", "1", "--units", "3", "--steps-per-unit", "150", "--conditions", "alone"]
    reference, run = tmp_path / "reference", tmp_path / "run"
    assert main(["train-learner", "--out", str(reference), *args]) == 0
    code = f"from conbots_cli.cli import main; raise SystemExit(main({['train-learner', '--out', str(run), *args]!r}))"
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    first = run / "learners" / "learner-00" / "alone" / "unit-01.json"
    deadline = time.monotonic() + 120
    while not first.exists() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait()
    assert first.exists()
    left = not (run / "learners" / "learner-00" / "alone" / "unit-03.json").exists()
    capsys.readouterr()
    assert main(["train-learner", "--out", str(run), *args]) == 0
    assert ("already there" in capsys.readouterr().out) and left
    digests = {}
    for folder in (reference, run):
        digests[folder.name] = {
            path.name: json.loads(path.read_text())["weights"]["sha256"] for path in sorted(folder.rglob("unit-*.json"))
        }
    assert digests["run"] == digests["reference"] and len(digests["run"]) == 4
