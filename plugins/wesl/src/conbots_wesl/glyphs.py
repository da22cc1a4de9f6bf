"""The 26 lowercase script letters a–z as target trajectories on the board.

Source: the Hershey **Script Simplex** face (``scripts``), the single-stroke cursive script of
A. V. Hershey's fonts, as shipped by the ``Hershey-Fonts`` package (``HersheyFonts``; the other
script faces are ``scriptc``, Script Complex, drawn with doubled strokes, and ``cursive``, a
derived connected-script face). Single-stroke glyphs are what a pen tip traces, so they serve as
"step-by-step instructions of how a letter should be written" (the paper's WESL episodes).

Construction of one letter (all deterministic, nothing cached on disk, all 26 letters in about 0.1 s):

1. **Strokes in font order.** Hershey glyphs list their strokes in the order they were digitised,
   which for the script face follows the pen (entry stroke, body, exit stroke; ``t``'s bar after
   its stem). The one exception a reader may notice is that the dots of ``i`` and ``j`` come
   *first* in the font; the font order is kept as is.
2. **Pen-up gaps bridged by straight segments.** The pen on the board cannot lift, so the end of
   one stroke is joined to the start of the next by a straight line (the gap is part of the
   trajectory and of its arc length). Repeated points are dropped.
3. **y flipped.** Font coordinates grow downwards; the board's y grows upwards, so y ← −y and the
   letters stand upright.
4. **Resampled by arc length** to :data:`LETTER_LENGTH` = 72 points equally spaced along the joined
   polyline, first and last points kept (the paper's letters average 71.96 points).
5. **Scaled and placed.** Each letter is scaled uniformly (aspect ratio kept) so that the longer
   side of its bounding box is :data:`LETTER_EXTENT` = 24 board units (about the span of the FC
   cursor's orbit, ±13 around the centre), then translated by one of two placements:

   * ``"start"`` (default): the letter's first point is put on the board's centre (30, 30),
     where the pen stands at reset, as a teacher puts the pupil's pen where the letter begins
     (FC's first target, too, is one unit from the centre). Letters then lie inside [6, 54]².
   * ``"centre"``: the bounding box is centred on (30, 30), so every letter lies inside
     [18, 42]², the region a learner trained on FC has seen. The pair then first has to travel to
     the letter's first point (up to 12 board units away); the Fréchet distance couples first
     points with first points, so that approach dominates the score: even a follower that moves
     straight at the target at the action limit, without noise, only reaches a mean similarity
     of 0.56 (d/R 0.50) instead of 1.0, which squeezes every learner into the bottom half of the
     scale. That is why ``"start"`` is the default.

   Either way the letter is well within the target range [4, 56], and the pen moves at most about
   1.3 board units per step (the action limit is 2), so a perfect follower can keep up.
6. Clipped to [4, 56] and rounded to 2 decimals like every target
   (``conbots_cli.board.physics.clip_round_targets``).

Arc-length resampling is three lines of :func:`numpy.interp`; it is written here rather than
taken from a library because no installed library resamples a polyline by arc length without
also smoothing it (splines would round the letters' corners).
"""

from __future__ import annotations

import string
from functools import lru_cache
from typing import Literal

import numpy as np
from HersheyFonts import HersheyFonts
from numpy.typing import NDArray

from conbots_cli.board.physics import BOARD_CENTRE, clip_round_targets

FloatArray = NDArray[np.float64]

FONT_FACE = "scripts"
"""The Hershey face used: Script Simplex (single stroke)."""
ALPHABET = string.ascii_lowercase
LETTER_LENGTH = 72
"""Points per letter episode (the paper's letters average 71.96)."""
LETTER_EXTENT = 24.0
"""Longer side of every letter's bounding box, in board units."""
Placement = Literal["start", "centre"]
PLACEMENTS: tuple[str, ...] = ("start", "centre")
"""Where a letter goes: its first point on (30, 30) (default), or its bounding box centred there."""


@lru_cache(maxsize=1)
def _font() -> HersheyFonts:  # the face is decompressed once per process (about 20 ms)
    font = HersheyFonts()
    font.load_default_font(FONT_FACE)
    return font


def font_strokes(letter: str) -> list[FloatArray]:
    """The strokes of ``letter`` in font order, each ``(k, 2)`` in font units (y downwards)."""
    glyphs = list(_font().glyphs_for_text(letter))
    if len(glyphs) != 1:
        raise ValueError(f"letter {letter!r}: expected one character")
    return [np.asarray(stroke, dtype=np.float64) for stroke in glyphs[0].strokes]


def join_strokes(strokes: list[FloatArray]) -> FloatArray:
    """One polyline ``(m, 2)`` through all ``strokes`` in order: consecutive strokes are joined by
    the straight segment from one's end to the next one's start; repeated points are dropped."""
    points = np.concatenate(strokes, axis=0)
    keep = np.ones(len(points), dtype=bool)
    keep[1:] = np.any(np.diff(points, axis=0) != 0.0, axis=1)
    return points[keep]


def resample(polyline: FloatArray, length: int = LETTER_LENGTH) -> FloatArray:
    """``length`` points ``(length, 2)`` equally spaced by arc length along ``polyline`` ``(m, 2)``
    (m ≥ 2, no repeated consecutive points); the first and last points are kept."""
    steps = np.linalg.norm(np.diff(polyline, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(steps)])
    where = np.linspace(0.0, arc[-1], length)
    return np.stack([np.interp(where, arc, polyline[:, 0]), np.interp(where, arc, polyline[:, 1])], axis=1)


def place_on_board(
    points: FloatArray, extent: float = LETTER_EXTENT, placement: Placement = "start"
) -> FloatArray:
    """Scale ``points`` ``(n, 2)`` (y upwards) uniformly so the longer bounding-box side is
    ``extent`` board units, then put the first point (``placement="start"``) or the bounding
    box's centre (``"centre"``) on the board's centre (30, 30)."""
    low, high = points.min(axis=0), points.max(axis=0)
    scaled = (points - (low + high) / 2.0) * (extent / float(np.max(high - low)))
    if placement == "start":
        scaled = scaled - scaled[0]
    elif placement != "centre":
        raise ValueError(f"placement {placement!r}: expected one of {', '.join(PLACEMENTS)}")
    return scaled + np.asarray(BOARD_CENTRE)


def build_letter(
    letter: str,
    length: int = LETTER_LENGTH,
    extent: float = LETTER_EXTENT,
    placement: Placement = "start",
) -> FloatArray:
    """The episode ``(length, 2)`` of one lowercase ``letter`` in board units (see the module
    docstring for the construction)."""
    polyline = join_strokes(font_strokes(letter))
    polyline = polyline * np.array([1.0, -1.0])  # font y grows downwards, the board's upwards
    return clip_round_targets(place_on_board(resample(polyline, length), extent, placement))


@lru_cache(maxsize=len(PLACEMENTS))
def _all_letters(placement: Placement) -> tuple[tuple[str, FloatArray], ...]:
    items = []
    for letter in ALPHABET:
        array = build_letter(letter, placement=placement)
        array.setflags(write=False)
        items.append((letter, array))
    return tuple(items)


def letters(placement: Placement = "start") -> dict[str, FloatArray]:
    """All 26 letter episodes, ``{"a": (72, 2) array, …, "z": …}`` in alphabetical order, board
    units, placed by ``placement`` (``"start"`` or ``"centre"``). The arrays are fresh copies
    (built once per process and placement, in memory only)."""
    if placement not in PLACEMENTS:
        raise ValueError(f"placement {placement!r}: expected one of {', '.join(PLACEMENTS)}")
    return {letter: array.copy() for letter, array in _all_letters(placement)}
