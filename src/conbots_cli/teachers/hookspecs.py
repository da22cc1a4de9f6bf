"""Hook specification for third-party teacher algorithms (added to the shared plugin manager,
:func:`conbots_cli.runtime.plugins.plugin_manager`, by :mod:`conbots_cli.teachers.registry`).

A plugin (an entry point in the group ``conbots``, like a task plugin) adds algorithms with::

    from conbots_cli.runtime.plugins import hookimpl
    from conbots_cli.teachers.registry import TeacherAlgorithm

    @hookimpl
    def conbots_teacher_algorithms():
        return [TeacherAlgorithm(name="bc", description="behaviour cloning",
                                 hyperparameters=BcConfig, make_trainer=BcTrainer)]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from conbots_cli.runtime.plugins import hookspec

if TYPE_CHECKING:  # the registry imports this module
    from conbots_cli.teachers.registry import TeacherAlgorithm


class TeacherHookSpecs:
    """Hook specifications of a teacher-algorithm plugin."""

    @hookspec
    def conbots_teacher_algorithms(self) -> Sequence[TeacherAlgorithm]:
        """Declare teacher algorithms: a sequence of
        :class:`~conbots_cli.teachers.registry.TeacherAlgorithm`. Names must be unique (the
        built-in ``gail`` included); a train-teacher config selects one with ``algorithm = "…"``
        and gives its hyper-parameters as ``[hyperparameters.<name>]``."""


__all__ = ["TeacherHookSpecs"]
