"""conbots: virtual AI teachers of fine motor skills.

Importing the package registers the gymnasium environments ``conbots/Learner-v0`` (the learner is
the agent, a teacher is attached) and ``conbots/Teacher-v0`` (the teacher is the agent, the
heuristic learner is attached), on the factories of :mod:`conbots_cli.tasks.environments` (which
look the ``task`` up and hand the board its episodes). Registration is by entry-point string, so
``import conbots_cli`` does not import the environments' code until ``gymnasium.make`` asks for it.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("conbots")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

LEARNER_ENV_ID = "conbots/Learner-v0"
TEACHER_ENV_ID = "conbots/Teacher-v0"


def register_environments() -> None:
    """Register both environments with gymnasium (idempotent)."""
    import gymnasium

    if LEARNER_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=LEARNER_ENV_ID, entry_point="conbots_cli.tasks.environments:learner_env")
    if TEACHER_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=TEACHER_ENV_ID, entry_point="conbots_cli.tasks.environments:teacher_env")


register_environments()

__all__ = ["LEARNER_ENV_ID", "TEACHER_ENV_ID", "__version__", "register_environments"]
