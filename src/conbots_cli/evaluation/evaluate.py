"""``conbots evaluate``'s names in one place, for the callers written before the evaluation was split.

The evaluation lives in one module per job:

* :mod:`conbots_cli.evaluation.episodes` — evaluation settings and sets (episodes, noise, seeds);
* :mod:`conbots_cli.evaluation.rollout` — batched rollouts and the one rollout-then-score loop
  (:func:`~conbots_cli.evaluation.rollout.score_rollouts`);
* :mod:`conbots_cli.evaluation.parts` — the result files of one snapshot;
* :mod:`conbots_cli.evaluation.run_evaluation` — evaluating a run (:func:`evaluate_run`);
* :mod:`conbots_cli.evaluation.scores` — the tidy score table.

The deterministic A2C policy is :class:`conbots_cli.learners.mlp_policy.MeanPolicy`.
"""

from __future__ import annotations

from conbots_cli.evaluation.episodes import (
    COUPLINGS,
    EvaluationSet,
    EvaluationSettings,
    episode_seed,
    evaluation_noise,
    evaluation_set,
    load_episodes,
    save_episodes,
)
from conbots_cli.evaluation.parts import part_is_current, read_part
from conbots_cli.evaluation.rollout import ScoredRollouts, rollout, rollout_episodes, score_rollouts, sequential_paths
from conbots_cli.evaluation.run_evaluation import (
    EvalJob,
    EvaluateSummary,
    evaluate_chain,
    evaluate_run,
    open_evaluation,
    run_teacher_spec,
)
from conbots_cli.evaluation.scores import SCORE_COLUMNS, assemble_scores, unit_means
from conbots_cli.learners.mlp_policy import MeanPolicy

__all__ = [
    "COUPLINGS",
    "EvalJob",
    "EvaluateSummary",
    "EvaluationSet",
    "EvaluationSettings",
    "MeanPolicy",
    "SCORE_COLUMNS",
    "ScoredRollouts",
    "assemble_scores",
    "episode_seed",
    "evaluate_chain",
    "evaluate_run",
    "evaluation_noise",
    "evaluation_set",
    "load_episodes",
    "open_evaluation",
    "part_is_current",
    "read_part",
    "rollout",
    "rollout_episodes",
    "run_teacher_spec",
    "save_episodes",
    "score_rollouts",
    "sequential_paths",
    "unit_means",
]
