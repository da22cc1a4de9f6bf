"""``scoring.frechet_distance`` cross-checked against an outside implementation,
``similaritymeasures.frechet_dist`` (a declared test dependency), on random curves of unequal
lengths and dimensions, on board-like paths, and through both task rules."""

from __future__ import annotations

import numpy as np
import pytest

from conbots_cli.tasks import scoring

similaritymeasures = pytest.importorskip("similaritymeasures")


def test_frechet_equals_similaritymeasures_on_random_curves():
    rng = np.random.default_rng(2026)
    for _ in range(40):
        n, m = (int(v) for v in rng.integers(1, 60, size=2))
        dims = int(rng.integers(1, 4))
        p = rng.normal(0.0, rng.uniform(0.5, 10.0), size=(n, dims))
        q = rng.normal(rng.uniform(-3, 3), rng.uniform(0.5, 10.0), size=(m, dims))
        expected = similaritymeasures.frechet_dist(p, q)
        assert scoring.frechet_distance(p, q) == pytest.approx(expected, rel=1e-12, abs=1e-12)
        assert scoring.frechet_distance(q, p) == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_frechet_equals_similaritymeasures_on_board_paths():
    """Random walks on the board's scale (250 points, 2-D), the shape of every evaluation episode."""
    rng = np.random.default_rng(5)
    for _ in range(4):
        target = 30.0 + np.cumsum(rng.normal(0.0, 0.6, size=(250, 2)), axis=0)
        path = np.round(target + rng.normal(0.0, 2.0, size=(250, 2)).cumsum(axis=0) * 0.1, 2)
        assert scoring.frechet_distance(path, target) == pytest.approx(
            similaritymeasures.frechet_dist(path, target), rel=1e-12)


def test_rule_distances_equal_similaritymeasures_on_the_aligned_path():
    rng = np.random.default_rng(8)
    t = np.linspace(0.0, 2.0 * np.pi, 72)
    letter = np.stack([30 + 6 * np.cos(t) + 2 * np.cos(2 * t), 30 + 9 * np.sin(t) + 1.5 * t], axis=1)
    path = letter * 0.8 + rng.normal(0.0, 1.0, size=letter.shape) + 4.0
    absolute = scoring.score_absolute(path, letter)
    assert absolute.distance == pytest.approx(similaritymeasures.frechet_dist(path, letter), rel=1e-12)
    shape = scoring.score_shape(path, letter)
    fit = scoring.procrustes_align(path, letter, scale_bounds=scoring.SHAPE_SCALE_BOUNDS,
                                   rotation_bounds=scoring.SHAPE_ROTATION_BOUNDS)
    assert shape.distance == pytest.approx(similaritymeasures.frechet_dist(fit.aligned, letter), rel=1e-12)
    assert shape.distance < absolute.distance
