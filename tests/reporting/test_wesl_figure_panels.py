"""WESL's Figure 3 letter panels: shared axes, readable ticks, the teacher's path, the straight-stroke caption."""

from __future__ import annotations

import numpy as np

from conbots_wesl.figure import LetterDrawing, letters_figure, shared_limits, straight_strokes


def _drawing(name, shift, alone_same=True, teacher=False):
    t = np.linspace(0, 1, 20)[:, None]
    target = np.hstack([30 + 8 * np.sin(6 * t + shift), 30 + 8 * np.cos(6 * t)])
    alone = np.hstack([30 + 8 * t, 30 + 28 * t]) if alone_same else target + shift
    paths = {"connected": target + 0.5, "alone": alone}
    extra = {"connected": target + 1.0} if teacher else {}
    return LetterDrawing(name, target, paths, {"connected": 0.4, "alone": 0.1}, {"connected": 3.0, "alone": 12.0},
                         {"connected": "learner 1", "alone": "learner 2"}, extra)


def test_letter_cells_share_their_axes_and_ticks_are_readable():
    drawings = [_drawing("a", 0.0), _drawing("b", 1.0)]
    (x0, x1), (y0, y1) = shared_limits(drawings)
    assert y1 >= 58.0 and y0 <= 22.0 and abs((x1 - x0) - (y1 - y0)) < 1e-9  # holds the alone stroke; square
    fig = letters_figure(drawings, 3)
    cells = [ax for ax in fig.axes if ax.get_xlim() != (0.0, 1.0)]
    assert len({(ax.get_xlim(), ax.get_ylim()) for ax in cells}) == 1
    assert all(label.get_fontsize() >= 8 for ax in cells for label in ax.get_xticklabels())


def test_teacher_path_is_drawn_when_stored():
    fig = letters_figure([_drawing("a", 0.0, teacher=True)], 3)
    colours = {line.get_color() for ax in fig.axes for line in ax.get_lines()}
    assert "#e6550d" in colours
    fig = letters_figure([_drawing("a", 0.0)], 3)
    assert "#e6550d" not in {line.get_color() for ax in fig.axes for line in ax.get_lines()}


def test_the_same_stroke_for_every_letter_is_explained():
    text = straight_strokes([_drawing("a", 0.0), _drawing("b", 1.0), _drawing("c", 2.0)])
    assert "not connected (alone) learner draws the same stroke for every letter" in text and "(+8, +28)" in text
    assert straight_strokes([_drawing("a", 0.0, alone_same=False), _drawing("b", 3.0, alone_same=False)]) == ""
