"""The FC cursor formula (tasks.fc_cursor) against the reference page's formula written by hand."""

from __future__ import annotations

import math

import numpy as np

from conbots_cli.tasks import fc_cursor


def test_fc_target_formula_and_episode() -> None:
    s, alpha = 1, 3.0
    phi = s / 30 + alpha
    x = 3 * math.sin(1.8 * phi) + 3.4 * math.sin(1.8 * phi) + 2.5 * math.sin(1.82 * phi) + 4.3 * math.sin(2.34 * phi) + 30
    y = 3 * math.sin(1.1 * phi) + 3.2 * math.sin(3.6 * phi) + 3.8 * math.sin(2.5 * phi) + 4.8 * math.sin(1.48 * phi) + 30
    np.testing.assert_allclose(fc_cursor.fc_target(1, 3.0), [x, y], atol=1e-12)
    episode = fc_cursor.fc_episode(3.0)
    assert episode.shape == (250, 2)
    assert episode[0].tolist() == [31.0, 30.0]
    np.testing.assert_allclose(episode[1], [round(x, 2), round(y, 2)], atol=1e-12)
    assert episode.min() >= 4 and episode.max() <= 56
    batch = fc_cursor.fc_target(np.arange(1, 5)[:, None], np.array([0.0, 3.0]))
    assert batch.shape == (4, 2, 2)
