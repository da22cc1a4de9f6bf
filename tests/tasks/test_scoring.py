"""Tests of conbots_cli.tasks.scoring: Fréchet distance, bounded Procrustes, the FC and WESL rules."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conbots_cli.tasks import fc_cursor
from conbots_cli.tasks import scoring
from conbots_cli.tasks import Score


def reference_frechet(p: np.ndarray, q: np.ndarray) -> float:
    """Plain-Python Eiter & Mannila dynamic programme over the full n × m table."""
    n, m = len(p), len(q)
    table = [[0.0] * m for _ in range(n)]
    for i in range(n):
        for j in range(m):
            d = math.dist(p[i], q[j])
            if i == 0 and j == 0:
                table[i][j] = d
            elif i == 0:
                table[i][j] = max(table[i][j - 1], d)
            elif j == 0:
                table[i][j] = max(table[i - 1][j], d)
            else:
                table[i][j] = max(min(table[i - 1][j], table[i - 1][j - 1], table[i][j - 1]), d)
    return table[n - 1][m - 1]


def rotate(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return points @ np.array([[c, -s], [s, c]]).T


def letter_like() -> np.ndarray:
    """A closed, letter-sized curve (72, 2) in board units: a lopsided loop with a tail."""
    t = np.linspace(0.0, 2.0 * np.pi, 72)
    x = 30.0 + 6.0 * np.cos(t) + 2.0 * np.cos(2.0 * t)
    y = 30.0 + 9.0 * np.sin(t) + 1.5 * t
    return np.stack([x, y], axis=1)


@pytest.fixture(scope="module")
def fc_target() -> np.ndarray:
    return fc_cursor.fc_episode(3.0)


# ------------------------------------------------------------------ Fréchet


def test_frechet_matches_reference_on_random_unequal_curves() -> None:
    rng = np.random.default_rng(7)
    for _ in range(60):
        n, m = rng.integers(1, 40, size=2)
        dims = int(rng.integers(1, 4))
        p = rng.normal(0.0, 5.0, size=(n, dims))
        q = rng.normal(1.0, 5.0, size=(m, dims))
        assert scoring.frechet_distance(p, q) == pytest.approx(reference_frechet(p, q), abs=1e-9)


def test_frechet_known_values() -> None:
    assert scoring.frechet_distance([[0.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [1.0, 1.0]]) == pytest.approx(1.0)
    # A single point against a curve: the farthest curve point.
    assert scoring.frechet_distance([[0.0, 0.0]], [[3.0, 4.0], [0.0, 1.0]]) == pytest.approx(5.0)
    # Order matters: a curve against itself reversed is not 0.
    line = np.stack([np.arange(5.0), np.zeros(5)], axis=1)
    assert scoring.frechet_distance(line, line[::-1]) == pytest.approx(4.0)


def test_frechet_identity_and_symmetry() -> None:
    rng = np.random.default_rng(3)
    p = rng.random((50, 2)) * 60
    q = rng.random((37, 2)) * 60
    assert scoring.frechet_distance(p, p) == 0.0
    assert scoring.frechet_distance(p, q) == scoring.frechet_distance(q, p)
    # Non-contiguous and integer input is accepted.
    assert scoring.frechet_distance(p[::2], q.astype(int)) == pytest.approx(reference_frechet(p[::2], q.astype(int)))


@pytest.mark.parametrize(
    "p, q",
    [
        (np.zeros((0, 2)), np.zeros((3, 2))),
        (np.zeros((3, 2)), np.zeros((3, 3))),
        (np.zeros(3), np.zeros((3, 1))),
        (np.array([[0.0, np.nan]]), np.zeros((1, 2))),
    ],
)
def test_frechet_rejects_bad_input(p: np.ndarray, q: np.ndarray) -> None:
    with pytest.raises(ValueError):
        scoring.frechet_distance(p, q)


# ------------------------------------------------------------------ Procrustes


def sse(aligned: np.ndarray, target: np.ndarray) -> float:
    return float(((aligned - target) ** 2).sum())


def brute_force_sse(path, target, scale_bounds, rotation_bounds) -> float:
    """Best sum of squares over a fine angle grid (exact best scale and translation per angle)."""
    xc = path - path.mean(0)
    yc = target - target.mean(0)
    best = math.inf
    for angle in np.linspace(*rotation_bounds, 4001):
        rotated = rotate(xc, angle)
        s = max(float((rotated * yc).sum()) / float((xc * xc).sum()), 0.0)
        if scale_bounds is not None:
            s = min(max(s, scale_bounds[0]), scale_bounds[1])
        best = min(best, sse(s * rotated, yc))
    return best


def test_procrustes_recovers_a_known_transform(fc_target: np.ndarray) -> None:
    scale, angle, shift = 1.3, 0.4, np.array([2.0, -3.0])
    # path such that scale · R(angle) · path + shift = target
    path = rotate(fc_target - shift, -angle) / scale
    fit = scoring.procrustes_align(path, fc_target)
    assert fit.scale == pytest.approx(scale, abs=1e-12)
    assert fit.angle == pytest.approx(angle, abs=1e-12)
    np.testing.assert_allclose(fit.translation, shift, atol=1e-10)
    np.testing.assert_allclose(fit.aligned, fc_target, atol=1e-10)
    np.testing.assert_allclose(fit.apply(path), fit.aligned, atol=1e-12)


def test_procrustes_is_the_least_squares_optimum_and_excludes_reflections() -> None:
    rng = np.random.default_rng(11)
    target = rng.normal(30.0, 6.0, size=(40, 2))
    mirrored = target * np.array([-1.0, 1.0]) + rng.normal(0, 0.5, size=(40, 2))
    for path in (mirrored, rng.normal(30.0, 3.0, size=(40, 2))):
        fit = scoring.procrustes_align(path, target)
        assert sse(fit.aligned, target) <= brute_force_sse(path, target, None, (-math.pi, math.pi)) + 1e-6
        # The transform is a rotation (det +1) and a non-negative scale: aligned = s R x + b.
        np.testing.assert_allclose(fit.apply(path), fit.aligned, atol=1e-10)
        assert fit.scale >= 0.0


def test_procrustes_bounds_are_respected_and_optimal() -> None:
    rng = np.random.default_rng(5)
    scale_bounds, rotation_bounds = (0.8, 1.25), (-0.2, 0.3)
    for _ in range(10):
        target = rng.normal(30.0, 6.0, size=(30, 2))
        centre = target.mean(0)
        path = rotate(target - centre, rng.uniform(-math.pi, math.pi)) * rng.uniform(0.2, 5.0) + centre
        path += rng.normal(0.0, 1.0, size=path.shape)
        fit = scoring.procrustes_align(path, target, scale_bounds=scale_bounds, rotation_bounds=rotation_bounds)
        assert scale_bounds[0] <= fit.scale <= scale_bounds[1]
        assert rotation_bounds[0] <= fit.angle <= rotation_bounds[1]
        assert sse(fit.aligned, target) <= brute_force_sse(path, target, scale_bounds, rotation_bounds) + 1e-6
        # The translation is the best one for the clipped scale and angle: centroids coincide.
        np.testing.assert_allclose(fit.aligned.mean(0), target.mean(0), atol=1e-10)


def test_procrustes_translation_only(fc_target: np.ndarray) -> None:
    path = rotate(fc_target, 0.3) * 0.5
    fit = scoring.procrustes_align(path, fc_target, scale=False, rotation=False)
    assert fit.scale == 1.0 and fit.angle == 0.0
    np.testing.assert_allclose(fit.translation, fc_target.mean(0) - path.mean(0))
    np.testing.assert_allclose(fit.aligned, path + fit.translation)


def test_procrustes_motionless_path_lands_on_the_centroid(fc_target: np.ndarray) -> None:
    still = np.full_like(fc_target, 30.0)
    fit = scoring.procrustes_align(still, fc_target, scale_bounds=(0.5, 2.0))
    assert fit.scale == 1.0 and fit.angle == 0.0
    np.testing.assert_allclose(fit.aligned, np.broadcast_to(fc_target.mean(0), still.shape))


@pytest.mark.parametrize(
    "kwargs",
    [{"scale_bounds": (2.0, 1.0)}, {"scale_bounds": (-1.0, 1.0)}, {"rotation_bounds": (-4.0, 0.0)}],
)
def test_procrustes_rejects_bad_bounds(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        scoring.procrustes_align(np.zeros((3, 2)), np.ones((3, 2)), **kwargs)


def test_procrustes_rejects_unequal_lengths() -> None:
    with pytest.raises(ValueError):
        scoring.procrustes_align(np.zeros((3, 2)), np.ones((4, 2)))


# ------------------------------------------------------------------ similarity mapping


def test_similarity_mapping_endpoints_and_monotonicity() -> None:
    radius = 13.0
    assert scoring.similarity_from_distance(0.0, radius) == 1.0
    motionless = scoring.MOTIONLESS_DISTANCE_RATIO * radius
    assert scoring.similarity_from_distance(motionless, radius) == pytest.approx(scoring.MOTIONLESS_SIMILARITY)
    d = np.linspace(0.0, 3.0 * radius, 400)
    sim = scoring.similarity_from_distance(d, radius)
    assert np.all(np.diff(sim) < 0)
    assert np.all((sim >= 0.0) & (sim <= 1.0))
    # Depends on d only through d / R.
    assert scoring.similarity_from_distance(5.0, 10.0) == pytest.approx(scoring.similarity_from_distance(10.0, 20.0))
    with pytest.raises(ValueError):
        scoring.similarity_from_distance(-1.0, radius)


def test_target_radius_is_guarded(fc_target: np.ndarray) -> None:
    centred = fc_target - fc_target.mean(0)
    assert scoring.target_radius(fc_target) == pytest.approx(np.linalg.norm(centred, axis=1).max())
    still = np.full((10, 2), 30.0)
    assert scoring.target_radius(still) == scoring.MIN_TARGET_RADIUS
    assert scoring.score_absolute(still, still).similarity == 1.0
    assert scoring.score_shape(still, still).similarity == 1.0


# ------------------------------------------------------------------ rules


@pytest.mark.parametrize("rule", [scoring.score_absolute, scoring.score_shape])
def test_identity_scores_one(rule, fc_target: np.ndarray) -> None:
    for target in (fc_target, letter_like()):
        score = rule(target.copy(), target)
        assert isinstance(score, Score)
        assert score.similarity == pytest.approx(1.0, abs=1e-12)
        assert score.distance == pytest.approx(0.0, abs=1e-9)


def test_fc_similarity_drops_monotonically_with_a_shift(fc_target: np.ndarray) -> None:
    shifts = [0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0]
    direction = np.array([0.6, 0.8])
    scores = [scoring.score_absolute(fc_target + s * direction, fc_target) for s in shifts]
    sims = [score.similarity for score in scores]
    assert all(a > b for a, b in zip(sims, sims[1:]))
    for shift, score in zip(shifts, scores):
        assert score.distance <= shift + 1e-9
        assert score.details["distance_ratio"] == pytest.approx(score.distance / score.details["radius"])
    # With translation allowed the shift costs nothing.
    assert scoring.score_absolute(fc_target + 8.0 * direction, fc_target, translate=True).similarity == pytest.approx(1.0)


def test_fc_motionless_path_is_near_the_bottom(fc_target: np.ndarray) -> None:
    still = np.full_like(fc_target, 30.0)
    score = scoring.score_absolute(still, fc_target)
    # a constant path's Fréchet distance is its farthest target point; docs/scoring.md: motionless
    # d/R = 1.018 ± 0.044 and similarity 0.102 ± 0.019 over the calibration episodes
    assert score.distance == pytest.approx(np.linalg.norm(fc_target - 30.0, axis=1).max(), rel=1e-12)
    assert score.details["distance_ratio"] == pytest.approx(1.018, abs=0.044)
    assert score.similarity == pytest.approx(0.102, abs=0.019)
    assert score.similarity == pytest.approx(math.exp(-(score.details["distance_ratio"] / 0.6722) ** 2), rel=1e-3)


@pytest.mark.parametrize("factor", [1.5, 0.7])
@pytest.mark.parametrize("degrees", [20.0, -20.0])
def test_wesl_calibrates_size_and_slant(factor: float, degrees: float, fc_target: np.ndarray) -> None:
    for target in (letter_like(), fc_target):
        centre = target.mean(0)
        copy = factor * rotate(target - centre, math.radians(degrees)) + centre + np.array([3.0, -2.0])
        score = scoring.score_shape(copy, target)
        assert score.similarity == pytest.approx(1.0, abs=1e-9)
        assert score.details["scale"] == pytest.approx(1.0 / factor)
        assert score.details["angle"] == pytest.approx(-math.radians(degrees))
        # The absolute rule does not forgive the same copy.
        assert scoring.score_absolute(copy, target).similarity < 0.9


def test_wesl_degenerate_paths_stay_low() -> None:
    target = letter_like()
    rng = np.random.default_rng(2)
    still = np.full_like(target, 30.0)
    scribble = 30.0 + np.cumsum(rng.uniform(-0.05, 0.05, size=target.shape), axis=0)
    tiny_copy = 0.05 * (target - target.mean(0)) + 30.0
    s_still = scoring.score_shape(still, target)
    assert s_still.distance == pytest.approx(scoring.target_radius(target))  # moved onto the centroid
    assert s_still.similarity == pytest.approx(math.exp(-(1.0 / 0.6722) ** 2), abs=1e-4)  # 0.109 (docs/scoring.md)
    for path in (scribble, tiny_copy):
        score = scoring.score_shape(path, target)
        assert score.details["scale"] <= scoring.SHAPE_SCALE_BOUNDS[1]
        assert score.similarity < 0.2


def test_similarity_stays_in_unit_interval_for_any_path(fc_target: np.ndarray) -> None:
    rng = np.random.default_rng(9)
    for _ in range(20):
        path = rng.uniform(3.0, 57.0, size=fc_target.shape)
        for score in (scoring.score_absolute(path, fc_target), scoring.score_shape(path, fc_target)):
            assert 0.0 <= score.similarity <= 1.0
            assert score.distance >= 0.0
    corner = np.full_like(fc_target, 3.0)
    assert 0.0 <= scoring.score_absolute(corner, fc_target).similarity < 0.01


def test_rules_reject_mismatched_shapes() -> None:
    with pytest.raises(ValueError):
        scoring.score_absolute(np.zeros((4, 2)), np.zeros((5, 2)))
    with pytest.raises(ValueError):
        scoring.score_shape(np.zeros((4, 3)), np.zeros((4, 3)))
