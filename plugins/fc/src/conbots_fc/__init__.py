"""Follow-the-cursor (FC): the paper's training and evaluation task, as a conbots task plugin.

The cursor follows the reference formula (``conbots_cli.tasks.fc_cursor.fc_target``): with step counter
s and offset α, φ = s/30 + α and x, y are sums of four sines around the board's centre. An episode
is 250 steps (``conbots_cli.tasks.fc_cursor.fc_episode``): row 0 is the reset target (31, 30), row t ≥ 1
the cursor Ψ(t), clipped to [4, 56] and rounded to 2 decimals.

Offsets
-------
``purpose="train"`` follows ``options["offset"]``:

* ``"constant"`` (default): α = 3 for every episode (the paper's default);
* ``"random"``: α an integer drawn uniformly from 0..10 inclusive, one per episode, from
  ``numpy.random.default_rng(seed)``;
* a number (or a numeric string): that α for every episode.

``purpose="evaluate"`` ignores ``options["offset"]``: the paper evaluates on 50 "arbitrarily
generated" trajectories, so the evaluation set uses real-valued offsets drawn from
``numpy.random.default_rng(seed)``. The cursor's angular frequencies in φ (1.8, 1.82, 2.34, 1.1,
3.6, 2.5, 1.48) are all whole multiples of 1/50, so the motion repeats exactly after a period of
P = 100π in φ; offsets are drawn over one full period. Stratified: the period is cut into
``count`` equal slices, slice i gets one offset uniform in the middle half of the slice, and the
episodes come in a seeded random order. This covers the whole motion evenly and keeps offsets at
least P/(2·count) apart, so the ``count`` episodes are pairwise distinct (a plain uniform draw
could, rarely, give two offsets so close that the rounded episodes coincide).

Scoring and thresholds
----------------------
FC is about tracking the cursor where it is, so a path is scored by
``conbots_cli.tasks.score_absolute`` (absolute position kept, no scale or rotation fitted).

H3 threshold: 0.5 on ``score_absolute``'s scale (similarity exp(−(d/(κR))²), κ ≈ 0.672, R the
cursor's radius, 13–15 board units), i.e. a Fréchet distance of at most about 0.56 R (≈ 8 board
units). The paper's θ_FC = 0.9 sat, on its own scale, at what its connected learners reached after
a few game units and its unconnected ones rarely did: a competent tracker. Measured on the 50
evaluation episodes of seed 0 (mean d/R and similarity; heuristic rows averaged over 5 noise
seeds; the teacher's row is from the project's reference table):

==================================================  =====  ==========
path                                                d/R    similarity
==================================================  =====  ==========
the cursor itself                                   0.00   1.00
the cursor 5 steps late                             0.19   0.91
straight at the cursor at the action limit          0.23   0.87
heuristic follower, no noise                        0.25   0.86
the cursor 10 steps late                            0.36   0.73
heuristic follower, normal noise σ = 4              0.38   0.72
the published LH teacher's own path                 0.53   0.54
heuristic follower, normal noise σ = 16             0.66   0.40
motionless at the centre                            1.00   0.11
uniform random actions                              1.82   0.03
==================================================  =====  ==========

0.5 lies above the heuristic follower of the teacher-training setting (σ = 16, 0.40), which
chases a noisy view without any skill, about at the published teacher's own tracking (0.54), and
below a follower that sees the cursor with mild noise or follows it perfectly 10 steps late. WESL
uses the same threshold (both rules measure d relative to the target's radius).

H4 convergence unit: 4 (the paper's).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from conbots_cli.tasks import PluginError, Score, TaskInfo, hookimpl, score_absolute
from conbots_cli.tasks.fc_cursor import FC_EPISODE_STEPS, fc_episode

TASK_NAME = "fc"
EVALUATION_SIZE = 50
CONSTANT_OFFSET = 3.0
"""α of the ``constant`` strategy (the paper's default)."""
RANDOM_OFFSET_RANGE = (0, 10)
"""The ``random`` strategy draws a whole α from this inclusive range."""
PERIOD = 100.0 * math.pi
"""Period of the cursor's motion in φ: every angular frequency is a whole multiple of 1/50."""
H4_CONVERGENCE_UNIT = 4
H3_THRESHOLD = 0.5
"""Similarity (on :func:`conbots_cli.tasks.score_absolute`'s scale) above which FC counts as
acquired (see the module docstring for the calibration)."""

FloatArray = NDArray[np.float64]


def training_offsets(count: int, seed: int, offset: Any = "constant") -> FloatArray:
    """The ``count`` offsets α ``(count,)`` of training episodes under the strategy ``offset``.

    ``offset`` is ``"constant"``, ``"random"`` or a finite number (a numeric string is accepted,
    as config files may carry one). Raises :class:`PluginError` naming the option otherwise.
    """
    if isinstance(offset, str):
        strategy = offset.strip().lower()
        if strategy == "constant":
            return np.full(count, CONSTANT_OFFSET)
        if strategy == "random":
            low, high = RANDOM_OFFSET_RANGE
            return np.random.default_rng(seed).integers(low, high + 1, size=count).astype(np.float64)
        try:
            value = float(strategy)
        except ValueError:
            value = math.nan
    elif isinstance(offset, (int, float)) and not isinstance(offset, bool):
        value = float(offset)
    else:
        value = math.nan
    if not math.isfinite(value):
        raise PluginError(
            f"task {TASK_NAME!r}: option offset={offset!r}: expected 'constant', 'random' or a finite number"
        )
    return np.full(count, value)


def evaluation_offsets(count: int, seed: int) -> FloatArray:
    """The evaluation set's offsets α ``(count,)``: one per equal slice of the period ``PERIOD``,
    uniform within the slice's middle half, in an order shuffled by ``default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    width = PERIOD / count
    offsets = (np.arange(count) + 0.25 + 0.5 * rng.random(count)) * width
    return offsets[rng.permutation(count)]


@hookimpl
def conbots_tasks() -> Sequence[TaskInfo]:
    """Declare the FC task."""
    return [
        TaskInfo(
            name=TASK_NAME,
            description="Follow the cursor: track a target moving on sums of sines (the paper's task).",
            evaluation_size=EVALUATION_SIZE,
            h3_threshold=H3_THRESHOLD,
            h4_convergence_unit=H4_CONVERGENCE_UNIT,
        )
    ]


@hookimpl
def conbots_task_episodes(
    task: str, purpose: str, count: int, seed: int, options: Mapping[str, Any]
) -> list[FloatArray] | None:
    """``count`` FC episodes ``(250, 2)`` in board units (see the module docstring for offsets)."""
    if task != TASK_NAME:
        return None
    if purpose == "evaluate":
        offsets = evaluation_offsets(count, seed)
    elif purpose == "train":
        offsets = training_offsets(count, seed, options.get("offset", "constant"))
    else:
        raise PluginError(f"task {TASK_NAME!r}: purpose {purpose!r}: expected 'train' or 'evaluate'")
    return [fc_episode(float(alpha), steps=FC_EPISODE_STEPS) for alpha in offsets]


@hookimpl
def conbots_task_score(task: str, path: FloatArray, target: FloatArray) -> Score | None:
    """Score a learner's path ``(T, 2)`` against an FC episode ``(T, 2)`` by absolute position."""
    if task != TASK_NAME:
        return None
    return score_absolute(path, target)


__all__ = [
    "CONSTANT_OFFSET",
    "EVALUATION_SIZE",
    "H3_THRESHOLD",
    "H4_CONVERGENCE_UNIT",
    "PERIOD",
    "RANDOM_OFFSET_RANGE",
    "TASK_NAME",
    "conbots_task_episodes",
    "conbots_task_score",
    "conbots_tasks",
    "evaluation_offsets",
    "training_offsets",
]
