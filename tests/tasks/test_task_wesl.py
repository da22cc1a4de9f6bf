"""The WESL task plugin (``plugins/wesl``): 26 script letters from the Hershey Script Simplex
font, their construction and placement, episode selection, scoring and the H3 threshold."""

from __future__ import annotations

import string
import time

import numpy as np
import pytest

import conbots_wesl
from conbots_cli.board import physics
from conbots_cli.tasks import PluginError, get_registry
from conbots_wesl import glyphs


@pytest.fixture(scope="module")
def wesl():
    return get_registry(refresh=True).get("wesl")


@pytest.fixture(scope="module")
def table():
    return conbots_wesl.letters()


def test_26_letters_of_72_finite_points_inside_the_board(table):
    assert list(table) == list(string.ascii_lowercase)
    for letter, points in table.items():
        assert points.shape == (72, 2), letter
        assert points.dtype == np.float64
        assert np.isfinite(points).all(), letter
        assert points.min() >= physics.TARGET_LOW and points.max() <= physics.TARGET_HIGH, letter
        np.testing.assert_array_equal(points, np.round(points, 2))


def test_default_placement_starts_each_letter_on_the_centre_at_24_units(table):
    for letter, points in table.items():
        np.testing.assert_array_equal(points[0], physics.BOARD_CENTRE, err_msg=letter)
        extent = points.max(axis=0) - points.min(axis=0)
        assert extent.max() == pytest.approx(24.0, abs=0.02), letter
        assert extent.min() > 5.0, letter  # no letter collapsed to a line
        assert points.min() >= 6.0 - 1e-9 and points.max() <= 54.0 + 1e-9, letter


def test_centre_placement_centres_the_bounding_box():
    centred = conbots_wesl.letters("centre")
    start = conbots_wesl.letters()
    for letter, points in centred.items():
        low, high = points.min(axis=0), points.max(axis=0)
        np.testing.assert_allclose((low + high) / 2, physics.BOARD_CENTRE, atol=0.011, err_msg=letter)
        assert low.min() >= 18.0 - 0.011 and high.max() <= 42.0 + 0.011
        # the same letter, only moved
        np.testing.assert_allclose(points - points[0], start[letter] - start[letter][0], atol=0.011)


def test_letters_are_distinct(table):
    arrays = list(table.values())
    for i in range(len(arrays)):
        for j in range(i + 1, len(arrays)):
            assert np.abs(arrays[i] - arrays[j]).max() > 2.0, (string.ascii_lowercase[i], string.ascii_lowercase[j])


def test_letters_stand_upright(table):
    # board y grows upwards: ascenders rise far above the letter's start, descenders drop below it
    for letter in "bdhklt":
        points = table[letter]
        assert points[:, 1].max() - points[0, 1] > 12.0, letter
        assert points[0, 1] - points[:, 1].min() < 8.0, letter
    for letter in "gjpqy":
        points = table[letter]
        assert points[0, 1] - points[:, 1].min() > 15.0, letter
        assert points[:, 1].max() - points[0, 1] < 6.0, letter


def test_strokes_keep_font_order(table):
    # t: entry stroke, stem, then the cross-bar last: the final points run level to the right
    bar = table["t"][-6:]
    assert np.ptp(bar[:, 1]) < 0.02 and np.all(np.diff(bar[:, 0]) > 0)
    # i and j: the font draws the dot first, so the letter starts at its highest point
    for letter in "ij":
        points = table[letter]
        assert points[0, 1] == points[:, 1].max()
        assert points[-1, 1] < points[0, 1] - 5.0


def test_pen_up_gaps_are_bridged_by_straight_segments():
    strokes = glyphs.font_strokes("i")
    assert len(strokes) == 2  # dot, body
    joined = glyphs.join_strokes(strokes)
    assert len(joined) == sum(len(s) for s in strokes)
    np.testing.assert_array_equal(joined[len(strokes[0]) - 1], strokes[0][-1])
    np.testing.assert_array_equal(joined[len(strokes[0])], strokes[1][0])
    # repeated points are dropped (the arc length must grow strictly)
    doubled = glyphs.join_strokes([np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[1.0, 0.0], [1.0, 2.0]])])
    np.testing.assert_array_equal(doubled, [[0, 0], [1, 0], [1, 2]])


def test_resampling_spaces_points_evenly_by_arc_length():
    square = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    points = glyphs.resample(square, 5)
    np.testing.assert_allclose(points, [[0, 0], [5, 0], [10, 0], [10, 5], [10, 10]])


def test_the_pen_never_outruns_the_action_limit(table):
    for letter, points in table.items():
        steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        assert steps.max() < 1.4 < physics.ACTION_LIMIT, letter
        assert steps.min() > 0.0, letter


def test_building_all_letters_takes_under_a_second():
    glyphs._all_letters.cache_clear()
    glyphs._font.cache_clear()
    start = time.perf_counter()
    built = conbots_wesl.letters()
    assert time.perf_counter() - start < 1.0
    assert len(built) == 26


def test_letters_returns_copies():
    mine = conbots_wesl.letters()
    mine["a"][0] = [0.0, 0.0]
    assert conbots_wesl.letters()["a"][0].tolist() == [30.0, 30.0]


def test_evaluation_episodes_are_the_first_letters_in_order(wesl, table):
    episodes = wesl.episodes("evaluate")
    assert len(episodes) == 26
    for episode, letter in zip(episodes, string.ascii_lowercase):
        np.testing.assert_array_equal(episode, table[letter])
    first = wesl.episodes("evaluate", count=3, seed=99)
    assert [e.tobytes() for e in first] == [table[c].tobytes() for c in "abc"]


def test_more_than_26_evaluation_episodes_is_a_clear_error(wesl):
    with pytest.raises(PluginError, match=r"27 evaluation episodes asked for, but there are only 26 letters"):
        wesl.episodes("evaluate", count=27)


def test_training_letters_are_drawn_from_the_seed(wesl, table):
    by_bytes = {points.tobytes(): letter for letter, points in table.items()}
    episodes = wesl.episodes("train", count=200, seed=5)
    drawn = [by_bytes[e.tobytes()] for e in episodes]  # every one is a letter
    assert set(drawn) == set(string.ascii_lowercase)
    assert drawn == conbots_wesl.episode_letters("train", 200, 5)
    assert conbots_wesl.episode_letters("train", 200, 6) != drawn


def test_placement_option(wesl):
    centred = conbots_wesl.letters("centre")
    for spelling in ("centre", "center", " Centre "):
        (episode,) = wesl.episodes("evaluate", count=1, options={"placement": spelling})
        np.testing.assert_array_equal(episode, centred["a"])
    with pytest.raises(PluginError, match=r"option placement='left': expected one of start, centre"):
        wesl.episodes("evaluate", count=1, options={"placement": "left"})
    with pytest.raises(ValueError, match="placement"):
        conbots_wesl.letters("left")  # type: ignore[arg-type]


def test_scores_calibrate_size_and_slant_but_not_stillness(wesl, table):
    target = table["g"]
    assert wesl.score(target, target).similarity == 1.0
    angle = np.deg2rad(20.0)
    rotation = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    centroid = target.mean(axis=0)
    slanted = 0.7 * (target - centroid) @ rotation.T + centroid + [3.0, -2.0]
    assert wesl.score(slanted, target).similarity == pytest.approx(1.0, abs=1e-6)
    assert wesl.score(np.full_like(target, 30.0), target).similarity < 0.15


def test_h3_threshold_separates_a_noisy_heuristic_follower_from_a_lagging_perfect_one(wesl, table):
    targets = np.stack(list(table.values()))
    rng = np.random.default_rng(0)
    position = np.full((26, 2), 30.0)
    noisy = np.empty_like(targets)
    for t in range(targets.shape[1]):
        seen = physics.noisy_target(targets[:, t], "normal", 16.0, rng)
        position = physics.clip_round_agents(position + physics.heuristic_learner_action(seen, position, rng))
        noisy[:, t] = position
    lagging = targets[:, np.maximum(np.arange(72) - 5, 0)]
    noisy_mean = np.mean([wesl.score(p, t).similarity for p, t in zip(noisy, targets)])
    lag_mean = np.mean([wesl.score(p, t).similarity for p, t in zip(lagging, targets)])
    assert wesl.info.h3_threshold == conbots_wesl.H3_THRESHOLD == 0.5
    assert noisy_mean < wesl.info.h3_threshold < lag_mean
