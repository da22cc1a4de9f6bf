"""Evaluation: rollouts of learner snapshots on task episodes and their scores."""
