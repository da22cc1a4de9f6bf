"""The recommended learner ``sac-greedy`` and the earlier ``sac-fast`` (learners/recommended.py):
their defaults, their place in the registry and in a run config, that a game unit of the paper
still trains exactly 1500 steps, and that the quick preset uses ``sac-greedy``."""

from __future__ import annotations

from conbots_cli.learners.chains import make_env
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.recommended import SAC_FAST, SAC_GREEDY
from conbots_cli.learners.registry import DEFAULT_ALGORITHM, get_algorithm
from conbots_cli.learners.sac import SAC_ALGORITHM, SACConfig
from conbots_cli.learners.units import unit_plan
from conbots_cli.teachers import OracleTeacher


def changed_defaults(entry) -> dict:
    mine, base = entry.hyperparameters().model_dump(), SACConfig().model_dump()
    return {key: mine[key] for key in mine if mine[key] != base[key]}


def test_sac_fast_changes_only_train_freq_gradient_steps_and_gamma():
    assert changed_defaults(SAC_FAST) == {"train_freq": 4, "gamma": 0.9}  # gradient_steps 1 is SB3's default too
    assert SAC_FAST.hyperparameters().gradient_steps == 1 and SAC_FAST.base is SAC_ALGORITHM
    assert get_algorithm("SAC-FAST") is SAC_FAST and DEFAULT_ALGORITHM == "a2c"  # the paper keeps A2C


def test_sac_greedy_changes_what_docs_learners_md_says():
    assert changed_defaults(SAC_GREEDY) == {
        "gamma": 0.0, "reward_transform": "negative-distance", "net_arch": [64, 64], "batch_size": 64,
        "learning_starts": 500, "train_freq": 4, "ent_coef": "auto_0.01",
    }
    assert SAC_GREEDY.base is SAC_ALGORITHM and get_algorithm("sac-greedy") is SAC_GREEDY


def test_a_paper_unit_trains_exactly_1500_steps():
    for entry in (SAC_FAST, SAC_GREEDY):
        granularity = entry.unit_granularity(entry.hyperparameters())
        assert unit_plan(1500, granularity, 250).notes() == [] and 1500 % granularity == 0


def test_a_run_config_builds_the_sb3_model_with_these_settings():
    config = LearnerRunConfig.model_validate({"learners": 1, "units": 1, "algo": "sac-fast", "sac-fast": {"batch_size": 32}})
    assert config.params.batch_size == 32 and config.params.gamma == 0.9
    model = config.algorithm.build(make_env(config, "alone", OracleTeacher()), config.params, 0).model
    assert (model.train_freq.frequency, model.gradient_steps, model.gamma, model.batch_size) == (4, 1, 0.9, 32)
    assert model.policy.net_arch == [256, 256]
    greedy = LearnerRunConfig.model_validate({"learners": 1, "units": 1, "algo": "sac-greedy"})
    model = greedy.algorithm.build(make_env(greedy, "alone", OracleTeacher()), greedy.params, 0).model
    assert (model.gamma, model.batch_size, model.learning_starts, model.policy.net_arch) == (0.0, 64, 500, [64, 64])
    assert abs(float(model.log_ent_coef.exp()) - 0.01) < 1e-6


def test_the_quick_preset_uses_sac_greedy_and_the_paper_preset_keeps_a2c():
    from conbots_cli.experiments.reproduce.config import preset_config

    assert preset_config("quick").learners.algo == "sac-greedy"
    assert preset_config("paper").learners.algo == "a2c"
