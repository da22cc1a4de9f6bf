"""Tasks: the plugin contract (hook specs), the task registry, and the scoring rules plugins use."""
