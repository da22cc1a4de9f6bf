"""``sac-fast``: the recommended learner (issue 10), SAC with fewer gradient steps and a shorter horizon.

SB3's SAC (:mod:`conbots_cli.learners.sac`) with three defaults changed, chosen from the screens in
``benchmarks/README.md`` (row "Learner candidates") and ``docs/learners.md`` ("Recommended
learner"):

* ``train_freq = 4``, ``gradient_steps = 1``: one gradient step every 4 environment steps instead
  of every step, ≈ 3× cheaper per step than SB3-default SAC on this machine (≈ 4 vs ≈ 13 ms);
  1500 is a multiple of 4, so a game unit still trains exactly 1500 steps;
* ``gamma = 0.9``: a shorter horizon, so the critic's targets carry less of the luck-driven reach
  bonus of later steps (the bonus is ≈ 99 % of the reward's variance: "Diagnosis: why A2C learners
  drift").

Everything else is SB3's (256-256 networks, batch 256, Adam 3e−4, learned entropy coefficient).
The paper's learner stays ``a2c`` (the default); ``sac-fast`` is used only when named
(``--algo sac-fast``, ``algo = "sac-fast"``, the quick preset).
"""

from __future__ import annotations

from conbots_cli.learners.named import named_algorithm
from conbots_cli.learners.sac import SAC_ALGORITHM

SAC_FAST = named_algorithm(
    "sac-fast", SAC_ALGORITHM, "train_freq 4, gamma 0.9 (the first recommendation, docs/learners.md)",
    train_freq=4, gradient_steps=1, gamma=0.9,
)

SAC_GREEDY = named_algorithm(
    "sac-greedy", SAC_ALGORITHM,
    "recommended: gamma 0, reward -1/(60 r), 64-64, batch 64, train_freq 4, ent_coef auto_0.01 (docs/learners.md)",
    gamma=0.0, reward_transform="negative-distance", net_arch=[64, 64], batch_size=64,
    learning_starts=500, train_freq=4, gradient_steps=1, ent_coef="auto_0.01",
)
"""The recommended learner (docs/learners.md, "Recommended learner"): SAC that learns the immediate
reward (γ = 0; in ``LearnerEnv`` the reward is a deterministic function of the observation and the
action) through a strictly increasing transform of it (:mod:`conbots_cli.learners.reward_transforms`),
so its optimum is the paper's reward's; small networks and batches, one gradient step per 4
environment steps, and a small initial entropy coefficient (SB3's ``auto_0.01``: with the default
1.0 the entropy term outweighs the transformed reward's differences and the mean action stays ≈ 0)."""

__all__ = ["SAC_FAST", "SAC_GREEDY"]
