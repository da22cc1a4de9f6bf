"""The recommended learner ``sac-fast`` (learners/recommended.py): its defaults, its place in the
registry and in a run config, and that a game unit of the paper still trains exactly 1500 steps."""

from __future__ import annotations

from conbots_cli.learners.chains import make_env
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.recommended import SAC_FAST
from conbots_cli.learners.registry import DEFAULT_ALGORITHM, get_algorithm
from conbots_cli.learners.sac import SAC_ALGORITHM, SACConfig
from conbots_cli.learners.units import unit_plan
from conbots_cli.teachers import OracleTeacher


def test_sac_fast_changes_only_train_freq_gradient_steps_and_gamma():
    fast, base = SAC_FAST.hyperparameters().model_dump(), SACConfig().model_dump()
    changed = {key: fast[key] for key in fast if fast[key] != base[key]}
    assert changed == {"train_freq": 4, "gamma": 0.9}  # gradient_steps 1 is SB3's default too
    assert fast["gradient_steps"] == 1 and SAC_FAST.base is SAC_ALGORITHM
    assert get_algorithm("SAC-FAST") is SAC_FAST and DEFAULT_ALGORITHM == "a2c"  # the paper keeps A2C


def test_a_paper_unit_trains_exactly_1500_steps():
    plan = unit_plan(1500, SAC_FAST.unit_granularity(SAC_FAST.hyperparameters()), 250)
    assert plan.notes() == [] and 1500 % SAC_FAST.unit_granularity(SAC_FAST.hyperparameters()) == 0


def test_a_run_config_builds_the_sb3_model_with_these_settings():
    config = LearnerRunConfig.model_validate({"learners": 1, "units": 1, "algo": "sac-fast", "sac-fast": {"batch_size": 32}})
    assert config.params.batch_size == 32 and config.params.gamma == 0.9
    model = config.algorithm.build(make_env(config, "alone", OracleTeacher()), config.params, 0).model
    assert (model.train_freq.frequency, model.gradient_steps, model.gamma, model.batch_size) == (4, 1, 0.9, 32)
    assert model.policy.net_arch == [256, 256]


def test_the_quick_preset_uses_it_and_the_paper_preset_keeps_a2c():
    from conbots_cli.experiments.reproduce.config import preset_config

    assert preset_config("quick").learners.algo == "sac-fast"
    assert preset_config("paper").learners.algo == "a2c"
