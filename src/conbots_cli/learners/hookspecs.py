"""The hook specification through which a plugin adds learner algorithms.

A plugin is the same kind of object as a task plugin (:mod:`conbots_cli.tasks.hookspecs`): a module
or object with ``@hookimpl``-decorated functions, found through the ``conbots`` entry-point group
or registered on the shared plugin manager. The spec below *is* the API documentation; the
protocol an algorithm implements is :class:`conbots_cli.learners.registry.LearnerAlgorithm`.

Minimal plugin::

    # pyproject.toml
    [project.entry-points.conbots]
    my-learner = "conbots_my_learner"

    # conbots_my_learner.py
    from conbots_cli.runtime.plugins import hookimpl

    class MyAlgorithm:          # implements conbots_cli.learners.registry.LearnerAlgorithm
        name = "mine"
        source = "my package 1.0"
        hyperparameters = MyParams   # a pydantic model; its defaults are the algorithm's own
        ...

    @hookimpl
    def conbots_learner_algorithms():
        return [MyAlgorithm()]

A run then trains it with ``algo = "mine"`` in its config (its hyper-parameters in a table named
after the algorithm, ``[mine]``).

Worker processes (``--workers N`` > 1) start fresh and find plugins through their entry points
only: a plugin object registered at run time on the manager (as the tests do) is seen by work run
in the registering process (one worker), not by spawned workers.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from conbots_cli.runtime.plugins import hookspec


class LearnerHookSpecs:
    """Hook specifications of a learner-algorithm plugin."""

    @hookspec
    def conbots_learner_algorithms(self) -> Sequence[Any]:
        """Declare the learner algorithms this plugin provides.

        Returns a sequence of objects implementing
        :class:`conbots_cli.learners.registry.LearnerAlgorithm`. Names must be unique across the
        built-in algorithms and every installed plugin (lowercase, used as ``algo = NAME`` and as
        the name of the algorithm's hyper-parameter table).
        """


__all__ = ["LearnerHookSpecs"]
