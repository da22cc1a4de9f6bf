"""The numbers docs/scoring.md promises, pinned: κ, the similarity ↔ d/R table, the calibration
rows that are deterministic (motionless, lag 5, lag 10, exact copy; FC and letters) and the WESL
rule's bounds as a user meets them through the task registry (±30°, ×½..×2).

These hold only for the documented mapping exp(−(d/(κR))²): another exponent re-fits κ so that
motionless stays near 0.1 (see the p-comparison table) but moves every other row.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from conbots_cli.tasks import fc_cursor, get_task, scoring
from reference_data import KAPPA, MOTIONLESS_FC, MOTIONLESS_SHAPE_SIMILARITY, P2_ROW, SIMILARITY_TABLE

PRINTED = 0.0005 + 1e-9
"""Half a unit of the docs' third decimal."""


def lagged(target: np.ndarray, k: int) -> np.ndarray:
    """The perfect follower k steps late: path[t] = target[max(t − k, 0)]."""
    return target[np.maximum(np.arange(len(target)) - k, 0)]


def rotate(points: np.ndarray, degrees: float) -> np.ndarray:
    a = math.radians(degrees)
    return points @ np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]).T


@pytest.fixture(scope="module")
def calibration_fc() -> list[np.ndarray]:
    """The calibration's 50 FC episodes: distinct offsets α ~ U[0, 10) from seed 0."""
    offsets = np.unique(np.random.default_rng(0).uniform(0.0, 10.0, size=50))
    assert offsets.size == 50
    return [fc_cursor.fc_episode(float(alpha)) for alpha in offsets]


def test_kappa_and_power_are_the_documented_ones():
    assert scoring.SIMILARITY_POWER == 2
    assert scoring.SIMILARITY_KAPPA == pytest.approx(KAPPA, abs=1e-4)
    assert scoring.SIMILARITY_KAPPA == pytest.approx(1.02 / math.sqrt(math.log(10.0)), rel=1e-12)


@pytest.mark.parametrize("similarity, ratio", sorted(SIMILARITY_TABLE.items()))
def test_similarity_table_of_the_docs(similarity: float, ratio: float):
    radius = 13.0
    # the docs print d/R to 3 decimals (1.02 to 2): the mapping at the printed d/R is within that rounding
    assert scoring.similarity_from_distance(ratio * radius, radius) == pytest.approx(
        similarity, abs=abs(_slope(ratio)) * PRINTED + 1e-12)


def _slope(ratio: float) -> float:
    """d similarity / d(d/R) of the documented mapping at ``ratio``."""
    return -2.0 * ratio / KAPPA**2 * math.exp(-((ratio / KAPPA) ** 2))


def test_reference_page_rows_of_the_docs():
    """'the published LH teacher's own path (0.53 R) → 0.54, the heuristic learner (0.68 R) → 0.36,
    A2C learners 0.88 R → 0.18, 1.21 R → 0.04, 1.49 R → 0.007'."""
    for ratio, similarity, digits in ((0.53, 0.54, 2), (0.68, 0.36, 2), (0.88, 0.18, 2), (1.21, 0.04, 2), (1.49, 0.007, 3)):
        assert round(scoring.similarity_from_distance(ratio, 1.0), digits) == similarity


def test_fc_calibration_rows(calibration_fc: list[np.ndarray]):
    still = [scoring.score_absolute(np.full_like(t, 30.0), t) for t in calibration_fc]
    assert np.mean([s.details["distance_ratio"] for s in still]) == pytest.approx(MOTIONLESS_FC["d_over_r"], abs=PRINTED)
    assert np.mean([s.similarity for s in still]) == pytest.approx(P2_ROW["motionless"], abs=PRINTED)
    for k, name in ((10, "lag 10"), (5, "lag 5"), (0, "exact")):
        sims = [scoring.score_absolute(lagged(t, k), t).similarity for t in calibration_fc]
        assert np.mean(sims) == pytest.approx(P2_ROW[name], abs=PRINTED), name
    shape = [scoring.score_shape(np.full_like(t, 30.0), t).similarity for t in calibration_fc]
    assert np.mean(shape) == pytest.approx(MOTIONLESS_FC["shape_similarity"], abs=PRINTED)
    assert np.mean([scoring.target_radius(t) for t in calibration_fc]) == pytest.approx(14.95, abs=0.005 + 1e-9)


def test_constant_offset_radius():
    assert scoring.target_radius(fc_cursor.fc_episode(3.0)) == pytest.approx(13.02, abs=0.005 + 1e-9)


def test_letter_calibration_rows():
    wesl = get_task("wesl")
    letters = wesl.episodes("evaluate", 26, 0, {})
    still = [wesl.score(np.full_like(t, 30.0), t).similarity for t in letters]
    # 'd = R exactly and the similarity is exp(−(1/κ)²) = 0.109 for every letter'
    np.testing.assert_allclose(still, math.exp(-(1.0 / scoring.SIMILARITY_KAPPA) ** 2), rtol=1e-9)
    assert round(still[0], 3) == MOTIONLESS_SHAPE_SIMILARITY
    for k, expected in ((5, 0.779), (10, 0.449)):
        sims = [wesl.score(lagged(t, k), t).similarity for t in letters]
        assert np.mean(sims) == pytest.approx(expected, abs=PRINTED), k
    absolute = [scoring.score_absolute(lagged(t, 5), t).similarity for t in letters]
    assert np.mean(absolute) == pytest.approx(0.746, abs=PRINTED)


@pytest.mark.parametrize("degrees", [20.0, -20.0, 29.0, -29.0])
@pytest.mark.parametrize("factor", [1.5, 0.7, 1.95, 0.52])
def test_wesl_forgives_size_and_slant_inside_the_bounds(degrees: float, factor: float):
    wesl = get_task("wesl")
    letter = wesl.episodes("evaluate", 1, 0, {})[0]
    centre = letter.mean(0)
    copy = factor * rotate(letter - centre, degrees) + centre + np.array([2.0, -1.0])
    assert wesl.score(copy, letter).similarity == pytest.approx(1.0, abs=1e-9)


@pytest.mark.parametrize("degrees", [40.0, -40.0, 60.0, -60.0])
def test_wesl_does_not_turn_a_path_beyond_30_degrees(degrees: float):
    wesl = get_task("wesl")
    letter = wesl.episodes("evaluate", 1, 0, {})[0]
    centre = letter.mean(0)
    score = wesl.score(rotate(letter - centre, degrees) + centre, letter)
    assert score.details["angle"] == pytest.approx(-math.copysign(math.pi / 6.0, degrees), abs=1e-12)
    assert score.similarity < 0.99
    turned_30 = wesl.score(rotate(letter - centre, math.copysign(30.0, degrees)) + centre, letter)
    assert score.similarity < turned_30.similarity


@pytest.mark.parametrize("factor, fitted", [(3.0, 0.5), (0.25, 2.0)])
def test_wesl_does_not_scale_beyond_half_and_double(factor: float, fitted: float):
    wesl = get_task("wesl")
    letter = wesl.episodes("evaluate", 1, 0, {})[0]
    centre = letter.mean(0)
    score = wesl.score(factor * (letter - centre) + centre, letter)
    assert score.details["scale"] == pytest.approx(fitted, rel=1e-12)
    assert score.similarity < 0.99
