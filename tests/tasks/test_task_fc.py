"""The FC task plugin (``plugins/fc``): episodes against the reference formula, offset strategies,
the evaluation set, scoring and the H3 threshold's place on the scale."""

from __future__ import annotations

import math

import numpy as np
import pytest

import conbots_fc
from conbots_cli.board import physics
from conbots_cli.tasks import fc_cursor
from conbots_cli.tasks import PluginError, get_registry


@pytest.fixture(scope="module")
def fc():
    return get_registry(refresh=True).get("fc")


def reference_cursor(steps: np.ndarray, alpha: float) -> np.ndarray:
    """The reference formula written out independently of fc_cursor.fc_target: (len(steps), 2),
    clipped to [4, 56] and rounded to 2 decimals."""
    phi = steps / 30.0 + alpha
    x = 3 * np.sin(1.8 * phi) + 3.4 * np.sin(1.8 * phi) + 2.5 * np.sin(1.82 * phi) + 4.3 * np.sin(2.34 * phi) + 30
    y = 3 * np.sin(1.1 * phi) + 3.2 * np.sin(3.6 * phi) + 3.8 * np.sin(2.5 * phi) + 4.8 * np.sin(1.48 * phi) + 30
    return np.round(np.clip(np.column_stack([x, y]), 4, 56), 2)


def test_constant_offset_episode_matches_the_reference_formula(fc):
    (episode,) = fc.episodes("train", count=1, seed=0)
    assert episode.shape == (250, 2)
    np.testing.assert_array_equal(episode[0], [31.0, 30.0])
    # row 1 at s = 1 with alpha = 3, by hand: phi = 1/30 + 3
    phi = 1 / 30 + 3
    x = 6.4 * math.sin(1.8 * phi) + 2.5 * math.sin(1.82 * phi) + 4.3 * math.sin(2.34 * phi) + 30
    y = 3 * math.sin(1.1 * phi) + 3.2 * math.sin(3.6 * phi) + 3.8 * math.sin(2.5 * phi) + 4.8 * math.sin(1.48 * phi) + 30
    np.testing.assert_allclose(episode[1], [round(x, 2), round(y, 2)], atol=1e-9)
    np.testing.assert_allclose(episode[1:], reference_cursor(np.arange(1, 250), 3.0), atol=1e-9)


def test_every_strategy_starts_at_the_reset_target(fc):
    for purpose, options in (("train", {"offset": "random"}), ("train", {"offset": 7.25}), ("evaluate", {})):
        for episode in fc.episodes(purpose, count=5, seed=4, options=options):
            np.testing.assert_array_equal(episode[0], fc_cursor.RESET_TARGET)


def test_numeric_offsets_numbers_and_numeric_strings(fc):
    a = fc.episodes("train", count=2, seed=0, options={"offset": 2.5})
    b = fc.episodes("train", count=2, seed=9, options={"offset": " 2.5 "})
    c = fc.episodes("train", count=1, seed=0, options={"offset": 4})
    np.testing.assert_array_equal(a[0], a[1])
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_allclose(a[0][1:], reference_cursor(np.arange(1, 250), 2.5), atol=1e-9)
    np.testing.assert_allclose(c[0][1:], reference_cursor(np.arange(1, 250), 4.0), atol=1e-9)
    assert not np.array_equal(a[0], c[0])


def test_constant_is_the_default_and_all_episodes_are_the_same(fc):
    episodes = fc.episodes("train", count=3, seed=5)
    for episode in episodes + fc.episodes("train", count=1, seed=6, options={"offset": "Constant"}):
        np.testing.assert_array_equal(episode, fc_cursor.fc_episode(3.0))


def test_random_offsets_are_whole_numbers_0_to_10_drawn_from_the_seed(fc):
    candidates = {k: fc_cursor.fc_episode(float(k)) for k in range(11)}
    episodes = fc.episodes("train", count=120, seed=11, options={"offset": "random"})
    drawn = []
    for episode in episodes:
        matches = [k for k, candidate in candidates.items() if np.array_equal(candidate, episode)]
        assert len(matches) == 1
        drawn.append(matches[0])
    assert set(drawn) == set(range(11))  # 120 draws cover 0..10 inclusive
    np.testing.assert_array_equal(
        conbots_fc.training_offsets(120, 11, "random"), np.asarray(drawn, dtype=float)
    )
    again = fc.episodes("train", count=120, seed=11, options={"offset": "random"})
    assert all(np.array_equal(a, b) for a, b in zip(episodes, again))
    other = conbots_fc.training_offsets(120, 12, "random")
    assert not np.array_equal(other, drawn)


@pytest.mark.parametrize("bad", ["sometimes", "", True, None, float("nan"), float("inf"), [3]])
def test_bad_offset_options_are_one_line_plugin_errors(fc, bad):
    with pytest.raises(PluginError, match=r"task 'fc': option offset=.*: expected 'constant', 'random' or a finite number"):
        fc.episodes("train", count=1, options={"offset": bad})


def test_evaluation_set_is_50_distinct_reproducible_episodes(fc):
    episodes = fc.episodes("evaluate", seed=0)
    assert len(episodes) == 50
    assert all(e.shape == (250, 2) for e in episodes)
    flat = np.stack([e.ravel() for e in episodes])
    assert len({row.tobytes() for row in flat}) == 50
    # pairwise distinct by a clear margin, not by rounding noise
    gaps = np.abs(flat[:, None, :] - flat[None, :, :]).max(axis=2)
    assert gaps[~np.eye(50, dtype=bool)].min() > 0.5
    again = fc.episodes("evaluate", seed=0)
    assert all(np.array_equal(a, b) for a, b in zip(episodes, again))
    other = fc.episodes("evaluate", seed=1)
    assert not any(np.array_equal(a, b) for a, b in zip(episodes, other))
    # the offset option is for training only
    with_option = fc.episodes("evaluate", seed=0, options={"offset": "constant"})
    assert all(np.array_equal(a, b) for a, b in zip(episodes, with_option))


def test_evaluation_offsets_are_stratified_over_one_period():
    offsets = conbots_fc.evaluation_offsets(50, seed=3)
    assert offsets.shape == (50,)
    assert 0.0 <= offsets.min() and offsets.max() < conbots_fc.PERIOD
    ordered = np.sort(offsets)
    width = conbots_fc.PERIOD / 50
    np.testing.assert_array_equal(np.floor(ordered / width), np.arange(50))  # one per slice
    assert np.diff(ordered).min() >= width / 2 - 1e-12
    assert not np.array_equal(offsets, ordered)  # shuffled with the seed


def test_the_cursor_repeats_after_the_documented_period():
    steps = np.arange(1, 400)
    np.testing.assert_allclose(
        fc_cursor.fc_target(steps, 1.3 + conbots_fc.PERIOD), fc_cursor.fc_target(steps, 1.3), atol=1e-9
    )
    # and not after a tenth of it (the period is not trivially short)
    assert np.abs(fc_cursor.fc_target(steps, 1.3 + conbots_fc.PERIOD / 10) - fc_cursor.fc_target(steps, 1.3)).max() > 1


def test_bad_purpose_is_a_plugin_error():
    with pytest.raises(PluginError, match="purpose 'test'"):
        conbots_fc.conbots_task_episodes(task="fc", purpose="test", count=1, seed=0, options={})


def test_other_tasks_are_not_answered():
    assert conbots_fc.conbots_task_episodes(task="wesl", purpose="train", count=1, seed=0, options={}) is None
    assert conbots_fc.conbots_task_score(task="wesl", path=np.zeros((2, 2)), target=np.zeros((2, 2))) is None


def test_scores_keep_the_absolute_position(fc):
    target = fc.episodes("evaluate", count=1, seed=0)[0]
    perfect = fc.score(target, target)
    assert perfect.similarity == 1.0 and perfect.distance == 0.0
    shifted = fc.score(target + [8.0, 0.0], target)  # the right shape in the wrong place
    assert shifted.distance == pytest.approx(8.0)
    radius = np.linalg.norm(target - target.mean(0), axis=1).max()  # R of docs/scoring.md
    assert shifted.similarity == pytest.approx(math.exp(-(8.0 / (0.6722 * radius)) ** 2), rel=1e-3)
    motionless = fc.score(np.full_like(target, 30.0), target)
    assert motionless.distance == pytest.approx(np.linalg.norm(target - 30.0, axis=1).max(), rel=1e-12)
    assert motionless.similarity == pytest.approx(math.exp(-(motionless.distance / (0.6722 * radius)) ** 2), rel=1e-3)
    assert motionless.similarity == pytest.approx(0.102, abs=2 * 0.019)  # the calibration's motionless row, ± 2 sd


def heuristic_paths(targets: np.ndarray, sigma: float, seed: int) -> np.ndarray:
    """Batched heuristic followers (n, T, 2) on a normal-noise view of targets (n, T, 2)."""
    rng = np.random.default_rng(seed)
    n, steps, _ = targets.shape
    position = np.full((n, 2), 30.0)
    path = np.empty_like(targets)
    for t in range(steps):
        seen = physics.noisy_target(targets[:, t], "normal", sigma, rng)
        position = physics.clip_round_agents(position + physics.heuristic_learner_action(seen, position, rng))
        path[:, t] = position
    return path


def test_h3_threshold_separates_a_noisy_heuristic_follower_from_a_lagging_perfect_one(fc):
    targets = np.stack(fc.episodes("evaluate", seed=0))
    noisy = heuristic_paths(targets, 16.0, seed=0)
    lagging = targets[:, np.maximum(np.arange(250) - 5, 0)]
    threshold = fc.info.h3_threshold
    assert threshold == conbots_fc.H3_THRESHOLD == 0.5
    noisy_mean = np.mean([fc.score(p, t).similarity for p, t in zip(noisy, targets)])
    lag_mean = np.mean([fc.score(p, t).similarity for p, t in zip(lagging, targets)])
    motionless = np.mean([fc.score(np.full_like(t, 30.0), t).similarity for t in targets])
    assert motionless < noisy_mean < threshold < lag_mean
