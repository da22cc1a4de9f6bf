"""Reference data the tests check the code against, written from the documentation, not from the code.

* :data:`ARCHIVES`: where the tests look for the paper authors' published archives (never part of
  this repository); tests that need them skip cleanly when the folder is absent.
* :func:`replay_episode`: an independent plain-Python replay of the board, written from
  ``docs/dynamics.md`` (it imports nothing from ``conbots_cli``), so that a test can check
  ``LearnerEnv`` against the documented rules step by step over whole episodes.
* :func:`fc_rows`: the FC target episode from the formula of ``docs/dynamics.md``.
* The numbers ``docs/scoring.md`` promises: the similarity ↔ d/R table (:data:`SIMILARITY_TABLE`),
  κ (:data:`KAPPA`), the motionless FC row (:data:`MOTIONLESS_FC`) and the p-comparison row of the
  chosen p = 2 (:data:`P2_ROW`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

ARCHIVES = Path(__file__).resolve().parents[2] / "shared/reference/sax-eaai24"
"""``../shared/reference/sax-eaai24/`` beside the repository: ``{HH,HL,LL}_teacher.zip``."""

# --------------------------------------------------------------------------------------------
# docs/dynamics.md, transcribed

STIFFNESS = {"HH": (1.8, 1.8), "LL": (0.6, 0.6), "HL": (1.8, 0.6), "LH": (0.6, 1.8)}
"""Modality → (k on the teacher, k on the learner): 'the first letter is the stiffness acting on
the teacher, the second the stiffness acting on the learner'."""

Point = tuple[float, float]
Policy = Callable[[Point, Point, Point], Sequence[float]]
"""``policy(teacher, learner, target)`` → an action (2 numbers), positions in board units."""


def _clip_round(value: float, low: float, high: float) -> float:
    """Clip, then round to 2 decimals the way numpy's ``round`` does (half to even on 100·x, then
    ÷ 100), the rounding of the reference code. Python's ``round(x, 2)`` rounds the exact binary
    value instead and differs at exact-half cases (a few steps per episode: 37.135 → 37.14 vs 37.13)."""
    return round(min(max(value, low), high) * 100) / 100


def _agent(x: float, y: float) -> Point:  # teacher and learner: [3, 57], 2 decimals
    return _clip_round(x, 3.0, 57.0), _clip_round(y, 3.0, 57.0)


def _target(x: float, y: float) -> Point:  # target and noisy view: [4, 56], 2 decimals
    return _clip_round(x, 4.0, 56.0), _clip_round(y, 4.0, 56.0)


def _action(a: Sequence[float]) -> Point:  # Box(−2, 2), clipped
    return min(max(float(a[0]), -2.0), 2.0), min(max(float(a[1]), -2.0), 2.0)


@dataclass
class Replay:
    """What the replay saw: per step (1-based step t at index t − 1) the positions after the move,
    the target and view shown next, and the learner's reward (board units, reward units)."""

    teacher: list[Point] = field(default_factory=list)
    learner: list[Point] = field(default_factory=list)
    target: list[Point] = field(default_factory=list)
    seen: list[Point] = field(default_factory=list)
    reward: list[float] = field(default_factory=list)


def replay_episode(rows: Sequence[Point], offsets: Sequence[Point], teacher: Policy, learner: Policy, *,
                   stiffness: tuple[float, float], connected: bool, step_scale: float = 1.0) -> Replay:
    """One episode of the board by the rules of docs/dynamics.md ("Board and reset", "One step",
    "Episodes"). ``rows`` (T, 2) are the target rows, ``offsets`` (T, 2) the noise Ψ̃ − Ψ of each
    row's view; the teacher acts on the true target, the learner on its view."""
    k_t, k_l = stiffness
    tx, ty = lx, ly = 30.0, 30.0
    last = len(rows) - 1
    target = _target(*rows[0])
    seen = _target(target[0] + offsets[0][0], target[1] + offsets[0][1])
    out = Replay()
    for step in range(1, len(rows) + 1):
        at = _action(teacher((tx, ty), (lx, ly), target))
        al = _action(learner((tx, ty), (lx, ly), seen))
        if connected:
            ftx, fty = k_t * (lx - tx) / 100, k_t * (ly - ty) / 100
            flx, fly = k_l * (tx - lx) / 100, k_l * (ty - ly) / 100
        else:
            ftx = fty = flx = fly = 0.0
        tx, ty = _agent(tx + ftx + at[0], ty + fty + at[1])
        lx, ly = _agent(lx + (flx + al[0]) * step_scale, ly + (fly + al[1]) * step_scale)
        d = math.hypot(seen[0] - lx, seen[1] - ly)
        reached = d < 1.5
        d = max(d, 1e-12)
        if connected:
            d += 50 * math.hypot(flx, fly)
        out.reward.append(1 / d + 15 * reached)
        row = min(step, last)
        target = _target(*rows[row])
        seen = _target(target[0] + offsets[row][0], target[1] + offsets[row][1])
        out.teacher.append((tx, ty))
        out.learner.append((lx, ly))
        out.target.append(target)
        out.seen.append(seen)
    return out


def fc_rows(alpha: float = 3.0, steps: int = 250) -> list[Point]:
    """The FC episode: row 0 = (31, 30), row t = Ψ(t) with φ = t/30 + α (before clipping)."""
    rows: list[Point] = [(31.0, 30.0)]
    for s in range(1, steps):
        phi = s / 30 + alpha
        x = 3 * math.sin(1.8 * phi) + 3.4 * math.sin(1.8 * phi) + 2.5 * math.sin(1.82 * phi) + 4.3 * math.sin(2.34 * phi) + 30
        y = 3 * math.sin(1.1 * phi) + 3.2 * math.sin(3.6 * phi) + 3.8 * math.sin(2.5 * phi) + 4.8 * math.sin(1.48 * phi) + 30
        rows.append((x, y))
    return rows


# --------------------------------------------------------------------------------------------
# docs/scoring.md, transcribed

KAPPA = 0.6722
"""κ ≈ 0.6722 = 1.02 / √ln 10 ("The mapping")."""
SIMILARITY_TABLE = {0.99: 0.067, 0.95: 0.152, 0.9: 0.218, 0.75: 0.361, 0.5: 0.560, 0.25: 0.791,
                    0.1: 1.02, 0.05: 1.163, 0.01: 1.442}
"""similarity → d/R, printed to 3 decimals ("What a similarity means in distance")."""
MOTIONLESS_FC = {"d_over_r": 1.018, "similarity": 0.102, "shape_similarity": 0.109}
"""The calibration table's first FC row (50 random-offset episodes, mean): d_F/R abs, sim abs, sim shape."""
MOTIONLESS_SHAPE_SIMILARITY = 0.109
"""exp(−(1/κ)²): a motionless path under the WESL rule, 'for every letter'."""
P2_ROW = {"motionless": 0.102, "heuristic": 0.433, "lag 10": 0.722, "lag 5": 0.905, "exact": 1.0}
"""The p = 2 row of the p-comparison table (FC, mean similarity over the 50 calibration episodes)."""
CONSTANT_OFFSET_RADIUS = 13.02
"""R of the FC episode with the constant offset α = 3 ('R = 13.02 here too')."""
