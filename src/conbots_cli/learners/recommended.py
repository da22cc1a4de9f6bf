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
    "sac-fast", SAC_ALGORITHM, "recommended: train_freq 4, gamma 0.9 (docs/learners.md)",
    train_freq=4, gradient_steps=1, gamma=0.9,
)

__all__ = ["SAC_FAST"]
