"""reproduce's learners stage and the engine: the presets say auto (batched for their learners),
--engine sb3 reaches the run config, and an existing run keeps its manifest's engine."""

from __future__ import annotations

from conbots_cli.experiments.reproduce.config import load_config
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.training import resolve_engine, train_run
from conbots_cli.runtime import runs


def test_presets_train_batched_and_the_override_reaches_the_run():
    for preset in ("paper", "quick"):
        config = load_config(preset).learner_run_config("oracle", "LH")
        assert config.engine == "auto" and config.engine_name == "batched"
        assert config.to_data()["engine"] == "batched"
    sb3 = load_config("paper", overrides={"learners.engine": "sb3"}).learner_run_config("oracle", "LH")
    assert sb3.engine == "sb3" and "engine" not in sb3.to_data()


def test_an_existing_run_keeps_its_engine(tmp_path):
    run = tmp_path / "run"
    layout = runs.RunLayout(run)
    config = LearnerRunConfig(learners=1, units=1, steps_per_unit=10, conditions=("alone",))
    assert resolve_engine(layout, config, force=False) == "batched"  # no run yet
    train_run(run, config.model_copy(update={"engine": "sb3"}))
    assert resolve_engine(layout, config, force=False) == "sb3"
    assert resolve_engine(layout, config, force=True) == "batched"  # --force starts over
    assert resolve_engine(layout, config.model_copy(update={"engine": "batched"}), force=False) == "batched"
