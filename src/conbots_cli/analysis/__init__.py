"""Analysis: the hypothesis tests on per-learner, per-unit scores and the paper's numbers."""
