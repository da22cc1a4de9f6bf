"""Learner-side reward transforms: what an off-policy learner learns from, when it is not the
paper's reward itself (``reward_transform`` in the SAC and TD3 tables; default ``"none"``).

The environment's reward stays the paper's (:func:`conbots_cli.board.physics.learner_reward`:
r = 1/d + 15·[d < 1.5], d the distance to the seen target plus 50·‖F_L‖ when connected); a
transform only changes the number the learner's critic regresses on, the way DQN clips Atari
rewards. Every transform here is **strictly increasing** in r, so it ranks the actions of one
observation exactly as the paper's reward does: with ``gamma = 0`` (the learner maximises the
immediate reward, which in ``LearnerEnv`` is a deterministic function of the observation and the
action) the optimal policy is the paper's reward's own. Why a transform helps at all is measured in
docs/learners.md ("Recommended learner"): the paper's r is flat (≈ 0.05 at d ≈ 20, a slope of
≈ 0.0025 per board unit) beside the reach bonus's jump of 15, so a critic fitted by least squares
spends itself on the rare bonuses.

* ``"none"``: r itself.
* ``"negative-distance"``: r' = −1/(60·r). Without the bonus this is −d/60, minus the (effective)
  distance in board widths, with the same slope everywhere; a step with the bonus (r ≥ 15) maps to
  r' > −0.0012, above every step without it (r' ≤ −1/40). r > 0 always (d is floored at 1e−12).
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

RewardTransform = Literal["none", "negative-distance"]
"""The names ``reward_transform`` accepts."""

BOARD_WIDTHS = 60.0
"""The board's side (board units): ``negative-distance`` measures d in board widths."""


def transform_rewards(rewards: ArrayLike, transform: RewardTransform) -> NDArray[np.float64]:
    """The rewards ``(n,)`` (or any shape) the learner learns from, for the paper's rewards
    ``rewards`` (all > 0); float64."""
    values = np.asarray(rewards, dtype=np.float64)
    if transform == "none":
        return values
    if transform == "negative-distance":
        return -1.0 / (BOARD_WIDTHS * np.maximum(values, 1e-300))
    raise ValueError(f"reward_transform {transform!r}: expected 'none' or 'negative-distance'")


def wrap_env(env: Any, transform: RewardTransform) -> Any:
    """``env`` itself for ``"none"``, else a gymnasium ``TransformReward`` wrapper applying
    :func:`transform_rewards` to every step's reward (the SB3 engines' path)."""
    if transform == "none":
        return env
    import gymnasium as gym

    return gym.wrappers.TransformReward(env, lambda reward: float(transform_rewards(reward, transform)))


__all__ = ["BOARD_WIDTHS", "RewardTransform", "transform_rewards", "wrap_env"]
