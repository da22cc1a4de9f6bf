"""Example third-party conbots task plugin: ``circle``, ``figure-eight`` and ``spiral``.

It uses only the public plugin contract: :data:`conbots_cli.tasks.hookimpl`,
:class:`conbots_cli.tasks.TaskInfo`, :class:`conbots_cli.tasks.Score` and the scoring rules
of :mod:`conbots_cli.tasks` (``score_absolute``, ``score_shape``). Copy it to write your own (see the README).

Every shape starts at the board's centre (30, 30), where the teacher–learner pair stands at reset,
so the first target needs no approach. Coordinates are board units (the board is 60 × 60, y up);
every point stays inside [6, 54], within the target range [4, 56]; the pen moves at most
about 1.3 board units per step (the action limit is 2), so a perfect follower can keep up.

* ``circle``: 120 steps, one full turn counter-clockwise of radius r, centred at r from the board's
  centre in direction φ (so the turn starts and ends on the centre). Evaluation episode i of n:
  φ = 2π·i/n, r cycles through 8, 10, 12. Training: r ~ U[6, 12], φ ~ U[0, 2π), direction ±1.
* ``figure-eight``: 160 steps of the lemniscate of Gerono x = a·sin θ, y = (a/2)·sin 2θ,
  θ ∈ [0, 2π], turned by ψ about the centre. Evaluation: ψ = π·i/n, a cycles through 10, 14.
  Training: a ~ U[8, 16], ψ ~ U[0, π).
* ``spiral``: 200 steps of an Archimedean spiral r = ρ·θ/θ_max out of the centre, three turns,
  starting angle β. θ = θ_max·√u for u evenly spaced in [0, 1], which makes the pen's speed
  nearly constant (the spiral's arc length grows like θ²). Evaluation: β = 2π·i/n, ρ cycles
  through 12, 16. Training: ρ ~ U[10, 16], β ~ U[0, 2π).

Scoring: ``circle`` and ``figure-eight`` are tracking tasks, scored where the path is
(:func:`conbots_cli.tasks.score_absolute`, as FC); ``spiral`` is a drawing task, scored by shape
after a bounded alignment (:func:`conbots_cli.tasks.score_shape`, as WESL). H3 threshold 0.5 for
all three (d ≤ about 0.56 of the target's radius; see the FC plugin for the calibration), H4
convergence unit 3.

The evaluation set of a given ``count`` is fixed (the seed is not used); any ``count`` works, the
parameters are spread evenly over the shape's range.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from conbots_cli.tasks import Score, TaskInfo, hookimpl, score_absolute, score_shape

FloatArray = NDArray[np.float64]
CENTRE = np.array([30.0, 30.0])
"""The board's centre, where every shape starts (board units)."""


def circle(radius: float, phase: float, direction: float = 1.0, steps: int = 120) -> FloatArray:
    """One turn ``(steps, 2)`` of a circle of ``radius`` through the centre; its middle lies in
    direction ``phase`` (radians) from the centre; ``direction`` +1 counter-clockwise, −1 not."""
    theta = np.linspace(0.0, 2.0 * math.pi, steps) * np.sign(direction)
    middle = CENTRE + radius * np.array([math.cos(phase), math.sin(phase)])
    angle = phase + math.pi + theta  # start on the far side from the middle: the board's centre
    return middle + radius * np.stack([np.cos(angle), np.sin(angle)], axis=1)


def figure_eight(size: float, turn: float, steps: int = 160) -> FloatArray:
    """A lemniscate of Gerono ``(steps, 2)`` of half-width ``size`` through the centre, turned by
    ``turn`` radians: x = a·sin θ, y = (a/2)·sin 2θ for θ in [0, 2π]."""
    theta = np.linspace(0.0, 2.0 * math.pi, steps)
    local = np.stack([size * np.sin(theta), 0.5 * size * np.sin(2.0 * theta)], axis=1)
    c, s = math.cos(turn), math.sin(turn)
    return CENTRE + local @ np.array([[c, s], [-s, c]])


def spiral(radius: float, start: float, turns: float = 3.0, steps: int = 200) -> FloatArray:
    """An Archimedean spiral ``(steps, 2)`` out of the centre to ``radius`` in ``turns`` turns,
    starting in direction ``start`` (radians), at nearly constant pen speed."""
    theta_max = 2.0 * math.pi * turns
    theta = theta_max * np.sqrt(np.linspace(0.0, 1.0, steps))
    r = radius * theta / theta_max
    return CENTRE + r[:, None] * np.stack([np.cos(start + theta), np.sin(start + theta)], axis=1)


def _circle_episodes(purpose: str, count: int, rng: np.random.Generator) -> list[FloatArray]:
    if purpose == "evaluate":
        return [circle((8.0, 10.0, 12.0)[i % 3], 2.0 * math.pi * i / count) for i in range(count)]
    return [
        circle(rng.uniform(6.0, 12.0), rng.uniform(0.0, 2.0 * math.pi), rng.choice([-1.0, 1.0]))
        for _ in range(count)
    ]


def _figure_eight_episodes(purpose: str, count: int, rng: np.random.Generator) -> list[FloatArray]:
    if purpose == "evaluate":
        return [figure_eight((10.0, 14.0)[i % 2], math.pi * i / count) for i in range(count)]
    return [figure_eight(rng.uniform(8.0, 16.0), rng.uniform(0.0, math.pi)) for _ in range(count)]


def _spiral_episodes(purpose: str, count: int, rng: np.random.Generator) -> list[FloatArray]:
    if purpose == "evaluate":
        return [spiral((12.0, 16.0)[i % 2], 2.0 * math.pi * i / count) for i in range(count)]
    return [spiral(rng.uniform(10.0, 16.0), rng.uniform(0.0, 2.0 * math.pi)) for _ in range(count)]


Builder = Callable[[str, int, np.random.Generator], list[FloatArray]]
Rule = Callable[[FloatArray, FloatArray], Score]

TASKS: dict[str, tuple[TaskInfo, Builder, Rule]] = {
    "circle": (
        TaskInfo(
            name="circle",
            description="Track a pen going once round a circle through the centre (example plugin).",
            evaluation_size=9,
            h3_threshold=0.5,
            h4_convergence_unit=3,
        ),
        _circle_episodes,
        score_absolute,
    ),
    "figure-eight": (
        TaskInfo(
            name="figure-eight",
            description="Track a pen along a figure of eight through the centre (example plugin).",
            evaluation_size=6,
            h3_threshold=0.5,
            h4_convergence_unit=3,
        ),
        _figure_eight_episodes,
        score_absolute,
    ),
    "spiral": (
        TaskInfo(
            name="spiral",
            description="Draw a three-turn spiral out of the centre, scored by shape (example plugin).",
            evaluation_size=6,
            h3_threshold=0.5,
            h4_convergence_unit=3,
        ),
        _spiral_episodes,
        score_shape,
    ),
}
"""Task name → (what it declares, how its episodes are built, how a path is scored)."""


@hookimpl
def conbots_tasks() -> Sequence[TaskInfo]:
    """Declare the three tasks."""
    return [info for info, _, _ in TASKS.values()]


@hookimpl
def conbots_task_episodes(
    task: str, purpose: str, count: int, seed: int, options: Mapping[str, Any]
) -> list[FloatArray] | None:
    """``count`` episodes ``(T, 2)`` of one of this plugin's tasks, rounded to 2 decimals like
    every target; ``None`` for any other plugin's task (pluggy then asks the next plugin)."""
    if task not in TASKS:
        return None
    _, build, _ = TASKS[task]
    return [np.round(episode, 2) for episode in build(purpose, count, np.random.default_rng(seed))]


@hookimpl
def conbots_task_score(task: str, path: FloatArray, target: FloatArray) -> Score | None:
    """Score ``path`` ``(T, 2)`` against ``target`` ``(T, 2)`` with the task's rule."""
    if task not in TASKS:
        return None
    _, _, rule = TASKS[task]
    return rule(path, target)
