"""Reference lines of an evaluation: the motionless path, the heuristic follower and the teacher's
own path, on the evaluation's own episodes and noise, scored by the task's rule.

* **motionless**: a learner that never acts (action 0): it stays at the board centre, where every
  episode starts;
* **heuristic**: the scripted follower of ``docs/dynamics.md`` (a = (Ψ̃ − Λ)/‖Ψ̃ − Λ‖ · f, f drawn
  from {1, 2} every step), acting on the same noisy view Ψ̃ as the learners; its draws come from
  :func:`heuristic_seed` (evaluation seed, task), so the line is the same on every rerun;
* **teacher**: the run's teacher's own path in the heuristic follower's rollout.

All three roll out *without* the spring (coupling ``none``) and with the teacher visible: they do
not depend on the evaluation's coupling. They are computed once per evaluation folder
(:func:`ensure_references`) and stored in ``references.npz`` beside ``episodes.npz`` (per reference
``<name>_similarity`` and ``<name>_distance`` ``(E,)``, ``<name>_points`` ``(ΣT_e, 2)``, the episode
``lengths`` ``(E,)`` and the ``settings_digest`` and ``teacher_checksum`` they are current for).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from conbots_cli.board import physics
from conbots_cli.board.observation import decode_observation
from conbots_cli.evaluation.episodes import EvaluationSet, EvaluationSettings, task_code
from conbots_cli.evaluation.parts import read_part, write_part
from conbots_cli.evaluation.rollout import score_rollouts
from conbots_cli.tasks import Task

FloatArray = NDArray[np.float64]
REFERENCES_FILE = "references.npz"
REFERENCE_NAMES: tuple[str, ...] = ("motionless", "heuristic", "teacher")
REFERENCE_LABELS: dict[str, str] = {
    "motionless": "motionless path",
    "heuristic": "heuristic follower",
    "teacher": "teacher's own path",
}
_HEURISTIC_STREAM = 0x48455552  # "HEUR": the heuristic's draws are a stream of their own


class MotionlessPolicy:
    """A :class:`~conbots_cli.learners.protocol.BatchPolicy` of one policy that never acts."""

    count = 1

    def act(self, observations: NDArray[Any]) -> FloatArray:
        """Zero actions ``(P, n, 2)`` for observations ``(P, n, 6)``."""
        return np.zeros((*np.shape(observations)[:-1], 2))


class HeuristicPolicy:
    """The heuristic follower (:func:`conbots_cli.board.physics.heuristic_learner_action`) as a
    batch policy of one, on the noisy target it sees; its force draws come from ``rng``."""

    count = 1

    def __init__(self, rng: np.random.Generator) -> None:
        self.rng = rng

    def act(self, observations: NDArray[Any]) -> FloatArray:
        """Actions ``(P, n, 2)`` for observations ``(P, n, 6)`` (positions decoded in float64)."""
        board = decode_observation(np.asarray(observations, dtype=np.float64))
        shape = np.shape(observations)[:-1]
        action = physics.heuristic_learner_action(board.target.reshape(-1, 2), board.learner.reshape(-1, 2), self.rng)
        return action.reshape(*shape, 2)


def heuristic_seed(evaluation_seed: int, task: str) -> int:
    """The seed of the heuristic follower's force draws on ``task``'s evaluation."""
    sequence = np.random.SeedSequence(int(evaluation_seed), spawn_key=(task_code(task), _HEURISTIC_STREAM))
    return int(sequence.generate_state(1, np.uint32)[0])


def compute_references(
    task: Task,
    evaluation: EvaluationSet,
    teacher: Any,
    settings: EvaluationSettings,
    *,
    stiffness: physics.Stiffness,
    step_scale: float = 1.0,
) -> dict[str, np.ndarray]:
    """The three reference lines (module docstring) as the arrays of ``references.npz``."""
    board = {"stiffness": stiffness, "connected": False, "step_scale": step_scale}
    motionless = score_rollouts(MotionlessPolicy(), teacher, task, evaluation, **board)
    rng = np.random.default_rng(heuristic_seed(settings.seed, task.name))
    heuristic = score_rollouts(HeuristicPolicy(rng), teacher, task, evaluation, **board)
    assert heuristic.teacher_paths is not None
    teacher_paths = [paths[0] for paths in heuristic.teacher_paths]
    teacher_scores = [task.score(path, episode) for path, episode in zip(teacher_paths, evaluation.episodes)]
    data: dict[str, np.ndarray] = {
        "lengths": np.asarray([len(e) for e in evaluation.episodes], dtype=np.int64),
        "settings_digest": np.asarray(settings.digest()),
    }
    for name, scored in (("motionless", motionless), ("heuristic", heuristic)):
        data[f"{name}_similarity"] = scored.similarity[0]
        data[f"{name}_distance"] = scored.distance[0]
        data[f"{name}_points"] = np.concatenate([paths[0] for paths in scored.paths])
    data["teacher_similarity"] = np.asarray([s.similarity for s in teacher_scores], dtype=np.float64)
    data["teacher_distance"] = np.asarray([s.distance for s in teacher_scores], dtype=np.float64)
    data["teacher_points"] = np.concatenate(teacher_paths)
    return data


def ensure_references(
    directory: Path,
    task: Task,
    evaluation: EvaluationSet,
    teacher: Any,
    settings: EvaluationSettings,
    teacher_checksum: str,
    *,
    stiffness: physics.Stiffness,
    step_scale: float = 1.0,
) -> bool:
    """Write ``directory/references.npz`` unless it is current for ``settings`` and the teacher;
    returns whether it was computed."""
    path = directory / REFERENCES_FILE
    current = read_part(path)
    if (
        current is not None
        and str(current.get("settings_digest", "")) == settings.digest()
        and str(current.get("teacher_checksum", "")) == teacher_checksum
    ):
        return False
    data = compute_references(task, evaluation, teacher, settings, stiffness=stiffness, step_scale=step_scale)
    data["teacher_checksum"] = np.asarray(teacher_checksum)
    write_part(path, data)
    return True


def read_references(directory: Path) -> dict[str, tuple[FloatArray, FloatArray]] | None:
    """Per reference name, its per-episode ``(similarity (E,), distance (E,))``; ``None`` when the
    evaluation folder has no readable references file."""
    data = read_part(directory / REFERENCES_FILE)
    if data is None or not all(f"{name}_similarity" in data for name in REFERENCE_NAMES):
        return None
    return {name: (data[f"{name}_similarity"], data[f"{name}_distance"]) for name in REFERENCE_NAMES}


__all__ = [
    "REFERENCES_FILE",
    "REFERENCE_LABELS",
    "REFERENCE_NAMES",
    "HeuristicPolicy",
    "MotionlessPolicy",
    "compute_references",
    "ensure_references",
    "heuristic_seed",
    "read_references",
]
