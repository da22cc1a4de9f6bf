"""The board physics against steps computed by hand from the reference formulas."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from conbots_cli.board import physics
from conbots_cli.board.observation import encode_observation

STIFFNESS_BY_HAND = {"HH": (1.8, 1.8), "LL": (0.6, 0.6), "HL": (1.8, 0.6), "LH": (0.6, 1.8)}


def one(x: tuple[float, float]) -> np.ndarray:
    return np.array([x], dtype=np.float64)


@pytest.mark.parametrize("modality", ["HH", "LL", "HL", "LH"])
def test_modalities_follow_the_archive_convention(modality: str) -> None:
    k_teacher, k_learner = STIFFNESS_BY_HAND[modality]
    pair = physics.resolve_stiffness(modality.lower())
    assert (pair.teacher, pair.learner) == (k_teacher, k_learner)


def test_explicit_stiffness_wins_and_bad_values_are_named() -> None:
    assert physics.resolve_stiffness("HH", (0.3, 2.5)) == physics.Stiffness(0.3, 2.5)
    with pytest.raises(ValueError, match="'XY'"):
        physics.resolve_stiffness("XY")
    with pytest.raises(ValueError, match="stiffness"):
        physics.resolve_stiffness(stiffness=(-1.0, 1.0))


@pytest.mark.parametrize("modality", ["HH", "LL", "HL", "LH"])
def test_connected_move_by_hand(modality: str) -> None:
    k_t, k_l = STIFFNESS_BY_HAND[modality]
    teacher, learner = (30.0, 30.0), (34.0, 27.0)
    a_t, a_l = (1.0, -0.5), (0.5, 0.5)
    # F_T = k_T (Λ − Υ)/100, F_L = k_L (Υ − Λ)/100, from the positions before the move.
    f_t = (k_t * 4.0 / 100, k_t * -3.0 / 100)
    f_l = (k_l * -4.0 / 100, k_l * 3.0 / 100)
    expected_teacher = (round(30 + f_t[0] + 1.0, 2), round(30 + f_t[1] - 0.5, 2))
    expected_learner = (round(34 + f_l[0] + 0.5, 2), round(27 + f_l[1] + 0.5, 2))
    new_t, new_l, force = physics.move_pair(
        one(teacher), one(learner), one(a_t), one(a_l), physics.resolve_stiffness(modality), True, 1.0
    )
    np.testing.assert_allclose(new_t[0], expected_teacher, atol=1e-12)
    np.testing.assert_allclose(new_l[0], expected_learner, atol=1e-12)
    np.testing.assert_allclose(force[0], f_l, atol=1e-12)


def test_lh_move_exact_numbers_and_step_scale() -> None:
    lh = physics.resolve_stiffness("LH")
    new_t, new_l, _ = physics.move_pair(
        one((30, 30)), one((34, 27)), one((1, -0.5)), one((0.5, 0.5)), lh, True, 1.0
    )
    # Υ = (30 + 0.024 + 1, 30 − 0.018 − 0.5); Λ = (34 − 0.072 + 0.5, 27 + 0.054 + 0.5)
    assert new_t[0].tolist() == [31.02, 29.48]
    assert new_l[0].tolist() == [34.43, 27.55]
    _, scaled, _ = physics.move_pair(
        one((30, 30)), one((34, 27)), one((1, -0.5)), one((0.5, 0.5)), lh, True, 0.5
    )
    # Λ = Λ + (F_L + a_L)·c with c = 0.5: (34 + 0.428/2, 27 + 0.554/2) = (34.214, 27.277)
    assert scaled[0].tolist() == [34.21, 27.28]


def test_not_connected_move_ignores_the_spring() -> None:
    new_t, new_l, force = physics.move_pair(
        one((30, 30)), one((34, 27)), one((1, -0.5)), one((0.5, 0.5)), physics.MODALITIES["HH"], False, 2.0
    )
    assert new_t[0].tolist() == [31.0, 29.5]
    assert new_l[0].tolist() == [35.0, 28.0]  # Λ + a_L·c with c = 2
    assert force[0].tolist() == [0.0, 0.0]


def test_actions_are_clipped_to_the_box_and_positions_to_the_board() -> None:
    new_t, new_l, _ = physics.move_pair(
        one((56.5, 3.5)), one((4.0, 55.0)), one((5.0, -5.0)), one((-9.0, 9.0)), physics.MODALITIES["LL"], False
    )
    assert new_t[0].tolist() == [57.0, 3.0]  # (58.5, 1.5) → clipped to [3, 57]
    assert new_l[0].tolist() == [3.0, 57.0]  # (2, 57) → clipped
    assert physics.clip_actions(one((5.0, -0.3)))[0].tolist() == [2.0, -0.3]


def test_rounding_to_two_decimals_and_target_range() -> None:
    assert physics.clip_round_agents(one((12.34567, 2.0)))[0].tolist() == [12.35, 3.0]
    assert physics.clip_round_targets(one((3.5, 56.789)))[0].tolist() == [4.0, 56.0]
    assert physics.clip_round_targets(one((30.004, 29.996)))[0].tolist() == [30.0, 30.0]


def test_reward_with_and_without_the_spring_term() -> None:
    seen, learner = one((35.0, 27.0)), one((34.43, 27.55))
    force = one((-0.072, 0.054))
    distance = math.hypot(0.57, 0.55)
    assert distance < 1.5
    alone = physics.learner_reward(seen, learner, force, connected=False)[0]
    assert alone == pytest.approx(1 / distance + 15)
    coupled = physics.learner_reward(seen, learner, force, connected=True)[0]
    assert coupled == pytest.approx(1 / (distance + 50 * 0.09) + 15)
    far = physics.learner_reward(one((40.0, 27.0)), learner, force, connected=False)[0]
    assert far == pytest.approx(1 / math.hypot(5.57, 0.55))  # no bonus outside 1.5
    on_top = physics.learner_reward(learner, learner, np.zeros((1, 2)), connected=False)[0]
    assert on_top == pytest.approx(1e12 + 15)  # d is floored at 1e-12


def test_step_order_reward_against_the_view_seen_when_acting() -> None:
    lh = physics.resolve_stiffness("LH")
    state = physics.PairState(
        teacher=one((30, 30)), learner=one((34, 27)), target=one((31, 30)), seen_target=one((35, 27)), step=0
    )
    result = physics.step_pairs(
        state, one((1, -0.5)), one((0.5, 0.5)), one((40.0, 41.0)), one((1.0, -1.0)),
        stiffness=lh, connected=True,
    )
    # 3. the move; 4. the reward against Ψ̃ = (35, 27) seen before the target moved
    assert result.state.learner[0].tolist() == [34.43, 27.55]
    assert result.reward[0] == pytest.approx(1 / (math.hypot(0.57, 0.55) + 50 * 0.09) + 15)
    # 5. the target moves and a fresh view is drawn around the new target
    assert result.state.target[0].tolist() == [40.0, 41.0]
    assert result.state.seen_target[0].tolist() == [41.0, 40.0]
    assert result.state.step == 1
    assert result.acted_target[0].tolist() == [31.0, 30.0]
    assert result.acted_seen_target[0].tolist() == [35.0, 27.0]


def test_reset_puts_the_pair_at_the_centre() -> None:
    state = physics.reset_pairs(np.tile([31.0, 30.0], (3, 1)), np.zeros((3, 2)))
    assert state.teacher.tolist() == [[30.0, 30.0]] * 3
    assert state.learner.tolist() == [[30.0, 30.0]] * 3
    assert state.seen_target.tolist() == [[31.0, 30.0]] * 3


def test_normal_noise_distribution() -> None:
    rng = np.random.default_rng(0)
    offsets = physics.noise_offsets("normal", 5.0, rng, 20000)
    assert offsets.shape == (20000, 2)
    assert abs(offsets.mean()) < 0.1
    assert offsets.std(axis=0) == pytest.approx([5.0, 5.0], rel=0.03)
    assert stats.kstest(offsets[:, 0] / 5.0, "norm").pvalue > 0.01
    assert physics.noise_offsets("normal", None, rng, 20000).std() == pytest.approx(16.0, rel=0.03)


def test_uniform_noise_lies_on_the_circle_with_uniform_angle() -> None:
    rng = np.random.default_rng(1)
    offsets = physics.noise_offsets("uniform", 4.0, rng, 20000)
    np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), 4.0, atol=1e-12)
    angles = np.mod(np.arctan2(offsets[:, 1], offsets[:, 0]), 2 * np.pi)
    assert stats.kstest(angles, stats.uniform(0, 2 * np.pi).cdf).pvalue > 0.01
    seen = physics.noisy_target(np.tile([30.0, 30.0], (1000, 1)), "uniform", 4.0, rng)
    np.testing.assert_allclose(np.linalg.norm(seen - 30.0, axis=1), 4.0, atol=0.01)  # rounding only


def test_uniform_redraw_radius_is_a_whole_number_in_4_to_17() -> None:
    rng = np.random.default_rng(2)
    radii = np.linalg.norm(physics.noise_offsets("uniform-redraw", None, rng, 14000), axis=1)
    whole = np.round(radii)
    np.testing.assert_allclose(radii, whole, atol=1e-9)
    values, counts = np.unique(whole, return_counts=True)
    assert values.tolist() == list(range(4, 18))
    assert stats.chisquare(counts).pvalue > 0.01


def test_no_noise_and_unknown_noise() -> None:
    rng = np.random.default_rng(3)
    target = np.array([[12.346, 40.0]])
    assert physics.noisy_target(target, "none", None, rng).tolist() == [[12.35, 40.0]]
    with pytest.raises(ValueError, match="'pink'"):
        physics.noise_offsets("pink", 1.0, rng, 3)


def test_noisy_view_is_clipped_to_the_target_range() -> None:
    rng = np.random.default_rng(4)
    seen = physics.noisy_target(np.tile([5.0, 55.0], (5000, 1)), "normal", 16.0, rng)
    assert seen.min() >= 4.0 and seen.max() <= 56.0


def test_heuristic_learner_moves_toward_the_view_with_force_one_or_two() -> None:
    rng = np.random.default_rng(5)
    seen = np.tile([33.0, 34.0], (4000, 1))
    learner = np.tile([30.0, 30.0], (4000, 1))
    actions = physics.heuristic_learner_action(seen, learner, rng)
    norms = np.linalg.norm(actions, axis=1)
    assert set(np.round(norms, 12)) == {1.0, 2.0}
    assert 0.45 < (np.round(norms) == 1).mean() < 0.55
    np.testing.assert_allclose(actions / norms[:, None], np.tile([0.6, 0.8], (4000, 1)), atol=1e-12)
    assert physics.heuristic_learner_action(one((30, 30)), one((30, 30)), rng).tolist() == [[0.0, 0.0]]


def test_observation_is_scaled_to_unit_interval() -> None:
    obs = encode_observation(one((30, 60)), one((3, 57)), one((0, 15)))
    assert obs.dtype == np.float32
    np.testing.assert_allclose(obs[0], [0.5, 1.0, 0.05, 0.95, 0.0, 0.25], atol=1e-7)


def test_batch_of_one_equals_each_row_of_a_batch() -> None:
    rng = np.random.default_rng(6)
    teacher = rng.uniform(3, 57, (50, 2))
    learner = rng.uniform(3, 57, (50, 2))
    a_t, a_l = rng.uniform(-3, 3, (50, 2)), rng.uniform(-3, 3, (50, 2))
    pair = physics.MODALITIES["HL"]
    batch = physics.move_pair(teacher, learner, a_t, a_l, pair, True, 0.7)
    for i in range(50):
        single = physics.move_pair(teacher[i : i + 1], learner[i : i + 1], a_t[i : i + 1], a_l[i : i + 1], pair, True, 0.7)
        for b, s in zip(batch, single):
            np.testing.assert_array_equal(b[i], s[0])
