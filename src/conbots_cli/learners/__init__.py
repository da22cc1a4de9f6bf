"""Learners: the learner algorithms, their training game unit by game unit, and snapshots."""
