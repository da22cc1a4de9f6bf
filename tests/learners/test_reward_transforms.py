"""Learner-side reward transforms (``reward_transform``) and the recommended ``sac-greedy`` entry.

* ``negative-distance`` is strictly increasing in the paper's reward, −d/60 without the bonus, and
  ranks every bonus step above every step without it;
* both engines learn from the transformed reward: the SB3 learner's replay holds the transform of
  the environment's rewards, and the batched SAC follows the SB3 learner's unit with it;
* ``sac-greedy`` is registered with the defaults docs/learners.md states; ``none`` is every
  algorithm's default (the paper's reward is what learners learn from unless named).
"""

from __future__ import annotations

import numpy as np
import pytest
import torch

from conbots_cli.board import physics
from conbots_cli.board.population import PopulationBoard
from conbots_cli.learners.population.sac import BatchedSAC
from conbots_cli.learners.registry import get_algorithm
from conbots_cli.learners.reward_transforms import transform_rewards
from conbots_cli.learners.sac import SAC_ALGORITHM, SACConfig
from conbots_cli.learners.seeds import torch_threads
from conbots_cli.tasks.environments import learner_env, task_episodes

SMALL = {"net_arch": [16, 16], "batch_size": 8, "buffer_size": 100, "learning_starts": 20}


def paper_reward(distance: float, force: float = 0.0, connected: bool = False) -> float:
    """The paper's reward for a learner at ``distance`` from the seen target."""
    learner = np.array([[30.0, 30.0]])
    target = learner + np.array([[distance, 0.0]])
    return float(physics.learner_reward(target, learner, np.array([[force, 0.0]]), connected)[0])


def test_negative_distance_is_minus_the_distance_in_board_widths_and_keeps_the_order():
    distances = [1.5, 2.0, 7.25, 20.0, 59.0]
    rewards = [paper_reward(d) for d in distances]
    assert transform_rewards(rewards, "negative-distance") == pytest.approx([-d / 60 for d in distances], rel=1e-12)
    connected = paper_reward(10.0, force=0.1, connected=True)  # d + 50·‖F‖ = 15
    assert transform_rewards([connected], "negative-distance")[0] == pytest.approx(-15.0 / 60, rel=1e-12)
    bonus = [paper_reward(d) for d in (0.0, 0.5, 1.49)]  # 1/d + 15 (d floored at 1e-12)
    grid = np.array(sorted(bonus + rewards + [connected]))
    mapped = transform_rewards(grid, "negative-distance")
    assert np.all(np.diff(mapped) > 0)  # strictly increasing: the same ranking of actions
    assert transform_rewards(bonus, "negative-distance").min() > -1 / (60 * 15)
    assert np.array_equal(transform_rewards(grid, "none"), grid)


def test_an_unknown_transform_is_refused():
    with pytest.raises(ValueError, match="reward_transform 'log'"):
        transform_rewards([1.0], "log")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="reward_transform"):
        SACConfig(reward_transform="log")


def test_the_sb3_learner_learns_from_the_transformed_reward():
    params = SACConfig(**SMALL, reward_transform="negative-distance")
    with torch_threads(1):
        plain = SAC_ALGORITHM.build(learner_env(task="fc", offset="constant", connected=True), SACConfig(**SMALL), 3)
        shaped = SAC_ALGORITHM.build(learner_env(task="fc", offset="constant", connected=True), params, 3)
        plain.train_unit(30, torch_seed=5, env_seed=6)
        shaped.train_unit(30, torch_seed=5, env_seed=6)
    paper = plain.state().tensors["replay.rewards"].double().numpy()
    learned = shaped.state().tensors["replay.rewards"].double().numpy()
    assert paper.shape == learned.shape == (30,)
    # warm-up rows (random actions from the same seeds): the same transitions, transformed rewards
    np.testing.assert_allclose(learned[:20], transform_rewards(paper[:20], "negative-distance"), rtol=1e-6)
    assert (paper > 0).all() and (learned < 0).all()


def test_the_batched_sac_follows_the_sb3_unit_with_the_transform():
    params = SACConfig(**SMALL, reward_transform="negative-distance", gamma=0.0, ent_coef="auto_0.01")
    with torch_threads(1):
        learner = SAC_ALGORITHM.build(learner_env(task="fc", offset="constant", connected=False, modality="LH"), params, 8)
        batched = BatchedSAC(params, [8])
        learner.train_unit(60, torch_seed=31, env_seed=32)
        board = PopulationBoard(connected=[False], episode_source=task_episodes("fc", offset="constant"), modality="LH")
        batched.train_unit(board, 60, [31], [32])
    mine, theirs = batched.state(0), learner.state()
    assert mine.card == theirs.card
    assert torch.equal(mine.tensors["replay.rewards"][:21], theirs.tensors["replay.rewards"][:21])
    for name, value in theirs.tensors.items():
        torch.testing.assert_close(mine.tensors[name], value, rtol=1e-4, atol=1e-5, msg=name)


def test_sac_greedy_is_registered_with_its_documented_defaults():
    algorithm = get_algorithm("sac-greedy")
    params = algorithm.hyperparameters()
    assert params.gamma == 0.0 and params.reward_transform == "negative-distance"
    assert params.net_arch == [64, 64] and params.batch_size == 64 and params.learning_starts == 500
    assert params.train_freq == 4 and params.gradient_steps == 1 and params.ent_coef == "auto_0.01"
    for name in ("sac", "sac-fast", "td3"):
        assert get_algorithm(name).hyperparameters().reward_transform == "none"
