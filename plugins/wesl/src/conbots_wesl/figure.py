"""WESL's own report figure (the paper's Figure 3), drawn through the ``conbots_task_figure`` hook.

(A) the WESL learning curve (box plots per game unit, the report's style); (B) a grid of target
letters and the letters drawn after the last game unit by one connected and one lone learner
(those whose last-unit similarity is their condition's median), with their scores. Board units
throughout. This module imports matplotlib, so the plugin imports it only when the report asks
for the figure (the core loads plugins at CLI start-up).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from numpy.typing import ArrayLike, NDArray

from conbots_cli.board.config import CONDITIONS
from conbots_cli.reporting.figures import CONDITION_COLORS, CONDITION_LABELS, TARGET_COLOR, box_panel, legend_handles
from conbots_cli.tasks import TaskFigureInput

TEACHER_COLOR = "#e6550d"
"""The teacher's path (the report's colour of the teacher's reference line)."""

DEFAULT_LETTER_COUNT = 6
"""Letters shown when the user names none: spread evenly over the evaluation set."""


@dataclass(frozen=True)
class LetterDrawing:
    """One letter for the Figure 3 grid: the target and each condition's drawn path with its score.

    ``target`` and the paths are ``(T, 2)`` board coordinates; ``paths`` / ``similarity`` /
    ``distance`` are keyed by condition; ``who`` names the learner per condition (e.g. "seed 3").
    """

    name: str
    target: NDArray[np.float64]
    paths: Mapping[str, NDArray[np.float64]]
    similarity: Mapping[str, float]
    distance: Mapping[str, float]
    who: Mapping[str, str]
    teacher: Mapping[str, NDArray[np.float64]] = field(default_factory=dict)
    """The teacher's path in each condition's episode, when the evaluation stored it."""


def letter_drawings(figure_input: TaskFigureInput, names: Sequence[str]) -> list[LetterDrawing]:
    """The letters to draw: those of ``figure_input.selection`` (default: :data:`DEFAULT_LETTER_COUNT`
    spread over the episodes), keeping only letters with a stored path in every condition.

    ``names`` are the episodes' letters (``names[e]`` for episode ``e``).
    """
    n_targets = len(figure_input.targets)
    if figure_input.selection:
        index = [names.index(x) for x in figure_input.selection if x in names]
    else:
        count = min(DEFAULT_LETTER_COUNT, n_targets)
        index = sorted({int(round(i)) for i in np.linspace(0, n_targets - 1, count)})
    drawings = []
    for e in index:
        paths = {c: figure_input.paths[c][e] for c in CONDITIONS if c in figure_input.paths}
        if len(paths) < len(CONDITIONS) or any(p is None for p in paths.values()):
            continue
        teacher = {c: figure_input.teacher_paths[c][e] for c in CONDITIONS
                   if c in figure_input.teacher_paths and figure_input.teacher_paths[c][e] is not None}
        drawings.append(LetterDrawing(
            names[e], figure_input.targets[e], paths,
            {c: figure_input.similarity[c][e] for c in CONDITIONS},
            {c: figure_input.distance[c][e] for c in CONDITIONS},
            {c: figure_input.learners[c] for c in CONDITIONS},
            teacher,
        ))
    return drawings


def task_figure(figure_input: TaskFigureInput, names: Sequence[str]) -> Figure | None:
    """Figure 3 of ``figure_input`` (``None`` when no letter has paths in both conditions); its
    label (``Figure.get_label``) is the report's caption."""
    drawings = letter_drawings(figure_input, names)
    if not drawings:
        return None
    fig = wesl_figure(figure_input.curve, drawings, modality=figure_input.modality, unit=int(figure_input.unit),
                      units=figure_input.units)
    who = figure_input.learners
    teacher = ("the teacher's own path is drawn in orange" if any(d.teacher for d in drawings) else
               "the teacher's path is not drawn: this evaluation did not store it (evaluate again to store it)")
    fig.set_label(f"WESL (the paper's Figure 3): (A) learning curve (boxes: quartiles across learners, dots: "
                  f"learners); (B) letters drawn after game unit {figure_input.unit} by {who['connected']} "
                  f"(connected) and {who['alone']} (not connected), the learners with the median last-unit score "
                  "of their condition, beside the target letters, all on the same axes (board units); "
                  f"{teacher}; s = similarity, d_F = Fréchet distance (board units). {straight_strokes(drawings)}")
    return fig


def straight_strokes(drawings: Sequence[LetterDrawing]) -> str:
    """A sentence for the caption when a condition's paths barely depend on the letter (the same
    stroke for every letter: its policy ignores the target), else ``""``."""
    notes = []
    for condition in CONDITIONS:
        ends = [np.asarray(d.paths[condition], dtype=np.float64)[-1] for d in drawings if condition in d.paths]
        starts = [np.asarray(d.paths[condition], dtype=np.float64)[0] for d in drawings if condition in d.paths]
        if len(ends) < 2:
            continue
        moves = np.asarray(ends) - np.asarray(starts)
        spread = float(np.linalg.norm(moves - moves.mean(axis=0), axis=1).max())
        if spread < 3.0 and float(np.linalg.norm(moves.mean(axis=0))) > 10.0:
            dx, dy = moves.mean(axis=0)
            notes.append(f"The {CONDITION_LABELS[condition]} learner draws the same stroke for every letter "
                         f"(it moves by about ({dx:+.0f}, {dy:+.0f}) board units whatever the letter, the same to "
                         f"within {spread:.1f} board units): its policy has learned a drift toward the board's "
                         "edge, not to follow the target.")
    return " ".join(notes)


def shared_limits(drawings: Sequence[LetterDrawing]) -> tuple[tuple[float, float], tuple[float, float]]:
    """One square (x, y) range holding every target, path and teacher path of ``drawings``, so
    that all letter cells share their axes and shapes and sizes compare."""
    points = [np.asarray(d.target, dtype=np.float64) for d in drawings]
    points += [np.asarray(p, dtype=np.float64) for d in drawings for p in (*d.paths.values(), *d.teacher.values())]
    every = np.vstack([p for p in points if p.size])
    low, high = every.min(axis=0), every.max(axis=0)
    centre, half = (low + high) / 2, max(float((high - low).max()) / 2, 2.0) * 1.08
    return (centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half)


def _letter_cell(ax: plt.Axes, drawing: LetterDrawing, condition: str | None,
                 limits: tuple[tuple[float, float], tuple[float, float]] | None = None) -> None:
    target = np.asarray(drawing.target, dtype=np.float64)
    ax.plot(target[:, 0], target[:, 1], color=TARGET_COLOR, linestyle="--" if condition else "-",
            linewidth=1.0 if condition else 1.8, alpha=0.8 if condition else 1.0)
    ax.plot(target[0, 0], target[0, 1], marker="o", markersize=3, color=TARGET_COLOR)
    points = [target]
    if condition is not None and condition in drawing.teacher:
        teacher = np.asarray(drawing.teacher[condition], dtype=np.float64)
        ax.plot(teacher[:, 0], teacher[:, 1], color=TEACHER_COLOR, linewidth=1.0, alpha=0.8)
        points.append(teacher)
    if condition is not None:
        path = np.asarray(drawing.paths[condition], dtype=np.float64)
        ax.plot(path[:, 0], path[:, 1], color=CONDITION_COLORS[condition], linewidth=1.6)
        points.append(path)
        ax.text(0.97, 0.97, f"s={drawing.similarity[condition]:.2f}\nd_F={drawing.distance[condition]:.1f}",
                transform=ax.transAxes, ha="right", va="top", fontsize=7,
                bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "alpha": 0.8, "edgecolor": "none"})
    if limits is None:
        every = np.vstack(points)
        low, high = every.min(axis=0), every.max(axis=0)
        centre, half = (low + high) / 2, max(float((high - low).max()) / 2, 2.0) * 1.12
        limits = ((centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half))
    ax.set_xlim(*limits[0])
    ax.set_ylim(*limits[1])
    ax.set_aspect("equal")
    ax.tick_params(labelsize=8)


def _letters_grid(fig: Figure, grid, drawings: Sequence[LetterDrawing]) -> None:
    """Rows: target, connected learner, not connected learner; one column per letter."""
    rows: list[str | None] = [None, *[c for c in CONDITIONS if all(c in d.paths for d in drawings)]]
    sub = grid.subgridspec(len(rows), len(drawings), wspace=0.12, hspace=0.3)
    limits = shared_limits(drawings)
    for j, drawing in enumerate(drawings):
        for i, condition in enumerate(rows):
            ax = fig.add_subplot(sub[i, j])
            _letter_cell(ax, drawing, condition, limits)
            if j:
                ax.tick_params(labelleft=False)
            if i < len(rows) - 1:
                ax.tick_params(labelbottom=False)
            if i == 0:
                ax.set_title(f"'{drawing.name}'", fontsize=9)
            if j == 0:
                label = "target" if condition is None else f"{CONDITION_LABELS[condition]}\n{drawing.who[condition]}"
                ax.set_ylabel(f"{label}\ny (board units)", fontsize=7)
            if i == len(rows) - 1:
                ax.set_xlabel("x (board units)", fontsize=7)
    handles = [plt.Line2D([], [], color=TARGET_COLOR, linestyle="--", label="target letter")]
    handles += [plt.Line2D([], [], color=CONDITION_COLORS[c], linewidth=1.6, label=CONDITION_LABELS[c])
                for c in rows if c is not None]
    if any(d.teacher for d in drawings):
        handles.append(plt.Line2D([], [], color=TEACHER_COLOR, linewidth=1.0, label="teacher's path"))
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)


def letters_figure(drawings: Sequence[LetterDrawing], unit: int) -> Figure:
    """The paper's Figure 3 (B) alone: target letters and two learners' drawings with scores."""
    if not drawings:
        raise ValueError("letters_figure: no letter to draw")
    fig = plt.figure(figsize=(1.7 * len(drawings) + 0.8, 5.6))
    grid = fig.add_gridspec(1, 1, bottom=0.12)
    _letters_grid(fig, grid[0, 0], drawings)
    fig.suptitle(f"WESL letters after game unit {unit} (s = similarity, d_F = Fréchet distance, board units)",
                 fontsize=10)
    return fig


def wesl_figure(
    curve: Mapping[str, ArrayLike], drawings: Sequence[LetterDrawing], *, modality: str, unit: int,
    units: Sequence[int] | None = None,
) -> Figure:
    """The paper's Figure 3: (A) the WESL learning curve, (B) the letters grid.

    ``curve[condition]`` is ``(n_learners, n_units)`` over the game ``units`` (default 1..n; the
    report passes 0..U with the untrained unit 0); ``drawings`` come from one connected and one
    not connected learner at game ``unit``.
    """
    if not drawings:
        raise ValueError("wesl_figure: no letter to draw")
    fig = plt.figure(figsize=(4.8 + 1.6 * len(drawings), 5.4))
    outer = fig.add_gridspec(1, 2, width_ratios=[4.2, 1.6 * len(drawings)], wspace=0.18, bottom=0.14)
    ax = fig.add_subplot(outer[0, 0])
    box_panel(ax, curve, f"(A) WESL learning curve, {modality}", units=units)
    present = [c for c in CONDITIONS if c in curve]
    ax.legend(handles=legend_handles(present), loc="best", fontsize=8, framealpha=0.9)
    _letters_grid(fig, outer[0, 1], drawings)
    fig.text(0.62, 0.915, f"(B) letters drawn after game unit {unit}", ha="center", fontsize=10)
    fig.suptitle("Learner performance on WESL (s = similarity, d_F = Fréchet distance in board units)",
                 fontsize=11, y=1.02)
    return fig


__all__ = ["DEFAULT_LETTER_COUNT", "LetterDrawing", "letter_drawings", "letters_figure", "task_figure", "wesl_figure"]
