"""Hook specifications of a hypothesis plugin (the API documentation of that extension point).

A third party adds a hypothesis by shipping a plugin (an entry point in the group ``conbots``,
like a task plugin: :mod:`conbots_cli.runtime.plugins`) with::

    from conbots_cli.runtime.plugins import hookimpl

    @hookimpl
    def conbots_hypotheses():
        return [MyHypothesis()]   # objects following conbots_cli.analysis.hypotheses.Hypothesis

The report then runs it on every task, writes its result under its name in report.json and
shows it in the summary table, in its own row (or per-unit table) and in the summary lines.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from conbots_cli.runtime.plugins import hookspec


class HypothesisHookSpecs:
    """Hook specifications of a hypothesis plugin."""

    @hookspec
    def conbots_hypotheses(self) -> Sequence[Any]:
        """Declare hypotheses: a sequence of objects following
        :class:`conbots_cli.analysis.hypotheses.protocol.Hypothesis`. Names must be unique (the
        built-in H1–H4 included)."""


__all__ = ["HypothesisHookSpecs"]
