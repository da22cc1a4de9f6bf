"""The follow-the-cursor (FC) cursor of the paper: the formula the ``fc`` task plugin's episodes
and the recorded (and simulated) human experiment's targets follow.

It lives in ``tasks/`` (not in the board's physics, which knows no task): the ``fc`` plugin builds
its episodes from :func:`fc_episode`, and ``data/`` uses :func:`fc_target` as the target of the
recorded experiment. Everything else reaches FC through the task registry (``get_task("fc")``).

Coordinates are board units (the board is 60 × 60, origin in a corner, y up).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from conbots_cli.board.physics import clip_round_targets

FloatArray = NDArray[np.float64]

FC_EPISODE_STEPS: int = 250
"""Steps of one FC episode (and samples of one recorded trial, less one)."""
RESET_TARGET: tuple[float, float] = (31.0, 30.0)
"""Where the FC target stands at reset (before the first step)."""


def fc_target(step: NDArray | int, offset: NDArray | float = 3.0) -> FloatArray:
    """The follow-the-cursor target at step counter ``step`` (1 after the first step).

    ``step`` and ``offset`` broadcast against each other; the result has their broadcast shape
    plus a trailing axis of 2 (x, y) in board units, *before* clipping to the target range.
    φ = s/30 + α; x and y are sums of four sines around the centre (30, 30).
    """
    phi = np.asarray(step, dtype=np.float64) / 30.0 + np.asarray(offset, dtype=np.float64)
    x = (
        3.0 * np.sin(1.8 * phi)
        + 3.4 * np.sin(1.8 * phi)
        + 2.5 * np.sin(1.82 * phi)
        + 4.3 * np.sin(2.34 * phi)
        + 30.0
    )
    y = (
        3.0 * np.sin(1.1 * phi)
        + 3.2 * np.sin(3.6 * phi)
        + 3.8 * np.sin(2.5 * phi)
        + 4.8 * np.sin(1.48 * phi)
        + 30.0
    )
    return np.stack([x, y], axis=-1)


def fc_episode(offset: float = 3.0, steps: int = FC_EPISODE_STEPS) -> FloatArray:
    """One FC target episode ``(steps, 2)``: row t is the target shown at step t + 1.

    Row 0 is the reset target (31, 30); row t ≥ 1 is Ψ(t) for the given offset, clipped and rounded
    like every target.
    """
    rows = np.empty((steps, 2))
    rows[0] = RESET_TARGET
    if steps > 1:
        rows[1:] = fc_target(np.arange(1, steps), offset)
    return clip_round_targets(rows)


__all__ = ["FC_EPISODE_STEPS", "RESET_TARGET", "fc_episode", "fc_target"]
