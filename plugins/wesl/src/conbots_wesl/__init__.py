"""Write English script letters (WESL): the paper's generalisation task, as a conbots task plugin.

26 episodes, one per lowercase script letter a–z, each 72 points long (the paper's letters average
71.96), built from the single-stroke Hershey Script Simplex font; see :mod:`conbots_wesl.glyphs`
for the construction (font stroke order, pen-up gaps bridged by straight segments, y flipped so the
letters stand upright, arc-length resampling, scaled so the longer bounding-box side is 24 board
units, and by default placed so that each letter begins at the board's centre, where the pen
stands at reset).

* ``purpose="evaluate"``: the first ``count`` letters in alphabetical order (``count`` ≤ 26);
  the seed is not used (the set is fixed).
* ``purpose="train"``: ``count`` letters drawn uniformly with replacement by
  ``numpy.random.default_rng(seed)`` (learners are normally trained on FC; this is for
  experiments).
* ``options["placement"]``: ``"start"`` (default; each letter's first point on the board's
  centre, where the pen stands at reset) or ``"centre"`` (each letter's bounding box centred on
  the board). See :mod:`conbots_wesl.glyphs` for why ``"start"`` is the default.

Scoring: ``conbots_cli.tasks.score_shape`` — the paper calibrates size and slant of handwriting
before measuring, so the letters' rule aligns the path onto the letter by translation, a rotation
of at most ±30° and a scale of ×½ to ×2 (bounded, so a degenerate path is not blown up to the
letter's size).

H3 threshold: 0.5 on ``score_shape``'s scale (similarity exp(−(d/(κR))²), κ ≈ 0.672), i.e. a
Fréchet distance after the bounded alignment of at most about 0.56 of the letter's radius R. The
paper's θ_WESL = 0.75 sat, on its own scale, at what its connected learners reached after a few
game units and its unconnected ones rarely did: a competent writer. Measured on the 26 letters
(default placement; mean d/R and similarity over the letters, heuristic rows averaged over 5
noise seeds):

==================================================  =====  ==========
path                                                d/R    similarity
==================================================  =====  ==========
the letter itself                                   0.00   1.00
heuristic follower, no noise                        0.12   0.97
heuristic follower, normal noise σ = 4              0.34   0.78
the letter 5 steps late                             0.33   0.78
the letter 10 steps late                            0.61   0.45
heuristic follower, normal noise σ = 16             0.65   0.41
uniform random actions                              0.92   0.19
motionless at the centre                            1.00   0.11
==================================================  =====  ==========

0.5 lies above the heuristic follower of the teacher-training setting (σ = 16, 0.41), which
chases a noisy view without any skill, and below any follower that sees the letter with mild
noise or traces it with a short lag. It is the same threshold as FC's: both tasks measure d
relative to the target's own radius, so the same d/R means the same tracking competence (the
paper's lower θ_WESL belonged to its own, unknown scale).

H4 convergence unit: 3 (the paper's).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from conbots_cli.tasks import PluginError, Score, TaskFigureInput, TaskInfo, hookimpl, score_shape

from .glyphs import (
    ALPHABET,
    FONT_FACE,
    LETTER_EXTENT,
    LETTER_LENGTH,
    PLACEMENTS,
    build_letter,
    letters,
)

TASK_NAME = "wesl"
EVALUATION_SIZE = len(ALPHABET)
H4_CONVERGENCE_UNIT = 3
H3_THRESHOLD = 0.5
"""Similarity (on :func:`conbots_cli.tasks.score_shape`'s scale) above which WESL counts as
acquired (see the module docstring for the calibration)."""

FloatArray = NDArray[np.float64]


def episode_letters(purpose: str, count: int, seed: int) -> list[str]:
    """The letters of the ``count`` episodes for ``purpose`` (see the module docstring)."""
    if purpose == "evaluate":
        if count > EVALUATION_SIZE:
            raise PluginError(
                f"task {TASK_NAME!r}: {count} evaluation episodes asked for, but there are only "
                f"{EVALUATION_SIZE} letters (a-z): expected a count of at most {EVALUATION_SIZE}"
            )
        return list(ALPHABET[:count])
    if purpose == "train":
        picks = np.random.default_rng(seed).integers(0, EVALUATION_SIZE, size=count)
        return [ALPHABET[i] for i in picks]
    raise PluginError(f"task {TASK_NAME!r}: purpose {purpose!r}: expected 'train' or 'evaluate'")


@hookimpl
def conbots_tasks() -> Sequence[TaskInfo]:
    """Declare the WESL task."""
    return [
        TaskInfo(
            name=TASK_NAME,
            description="Write English script letters: trace a-z of a single-stroke script font.",
            evaluation_size=EVALUATION_SIZE,
            h3_threshold=H3_THRESHOLD,
            h4_convergence_unit=H4_CONVERGENCE_UNIT,
        )
    ]


@hookimpl
def conbots_task_episodes(
    task: str, purpose: str, count: int, seed: int, options: Mapping[str, Any]
) -> list[FloatArray] | None:
    """``count`` letter episodes ``(72, 2)`` in board units."""
    if task != TASK_NAME:
        return None
    placement = str(options.get("placement", "start")).strip().lower()
    if placement == "center":
        placement = "centre"
    if placement not in PLACEMENTS:
        raise PluginError(
            f"task {TASK_NAME!r}: option placement={options.get('placement')!r}: expected one of {', '.join(PLACEMENTS)}"
        )
    table = letters(placement)  # type: ignore[arg-type]
    return [table[letter] for letter in episode_letters(purpose, count, seed)]


@hookimpl
def conbots_task_score(task: str, path: FloatArray, target: FloatArray) -> Score | None:
    """Score a learner's path ``(T, 2)`` against a letter ``(T, 2)`` up to a bounded similarity
    transform (``conbots_cli.tasks.score_shape``)."""
    if task != TASK_NAME:
        return None
    return score_shape(path, target)


@hookimpl
def conbots_task_episode_names(task: str, purpose: str, count: int, seed: int, options: Any) -> list[str] | None:
    """The letters of the episodes (``conbots tasks show`` titles its panels with them)."""
    if task != TASK_NAME:
        return None
    return episode_letters(purpose, count, seed)


@hookimpl
def conbots_task_figure(task: str, figure_input: TaskFigureInput) -> Any:
    """The paper's Figure 3 (learning curve and letters) of a run, or ``None`` when no letter's
    paths were stored (:func:`conbots_wesl.figure.task_figure`)."""
    if task != TASK_NAME:
        return None
    from . import figure  # matplotlib is slow to import; the core loads plugins at CLI start-up

    names = episode_letters("evaluate", len(figure_input.targets), 0)
    return figure.task_figure(figure_input, names)


__all__ = [
    "ALPHABET",
    "EVALUATION_SIZE",
    "FONT_FACE",
    "H3_THRESHOLD",
    "H4_CONVERGENCE_UNIT",
    "LETTER_EXTENT",
    "LETTER_LENGTH",
    "PLACEMENTS",
    "TASK_NAME",
    "build_letter",
    "conbots_task_episodes",
    "conbots_task_figure",
    "conbots_task_score",
    "conbots_tasks",
    "episode_letters",
    "letters",
]
