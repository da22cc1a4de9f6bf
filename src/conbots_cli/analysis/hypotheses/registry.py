"""The hypothesis registry: the built-in H1–H4, then those of plugins (``conbots_hypotheses``).

Adding a built-in hypothesis: one module in this package with a ``HYPOTHESIS`` object following
:class:`~conbots_cli.analysis.hypotheses.protocol.Hypothesis`, plus one line in :data:`BUILTINS`.
"""

from __future__ import annotations

from collections.abc import Iterator

import pluggy

from conbots_cli.analysis.hookspecs import HypothesisHookSpecs
from conbots_cli.analysis.hypotheses import h1_units, h2_auc, h3_crossing, h4_variability
from conbots_cli.analysis.hypotheses.protocol import Hypothesis
from conbots_cli.runtime.plugins import PluginError, add_hookspecs, declarations, plugin_manager

BUILTINS: tuple[Hypothesis, ...] = (
    h1_units.HYPOTHESIS,
    h2_auc.HYPOTHESIS,
    h3_crossing.HYPOTHESIS,
    h4_variability.HYPOTHESIS,
)


def _check(entry: object, plugin: str) -> Hypothesis:
    if not isinstance(entry, Hypothesis) or not isinstance(getattr(entry, "name", None), str) or not entry.name:
        raise PluginError(f"plugin {plugin!r}: conbots_hypotheses returned {entry!r}, not a Hypothesis "
                          "(name, convention, per_unit, run, value_text, details)")
    return entry


class HypothesisRegistry:
    """Hypotheses in report order: :data:`BUILTINS`, then each plugin's in registration order."""

    def __init__(self, manager: pluggy.PluginManager | None = None) -> None:
        """``manager``: a plugin manager (default: the process's shared one,
        :func:`conbots_cli.runtime.plugins.plugin_manager`); the hypothesis hook specs are added to it."""
        manager = manager if manager is not None else plugin_manager()
        add_hookspecs(manager, HypothesisHookSpecs)
        self._entries: dict[str, Hypothesis] = {h.name: h for h in BUILTINS}
        for name, declared in declarations(manager, "conbots_hypotheses"):
            for entry in declared:
                entry = _check(entry, name)
                if entry.name in self._entries:
                    raise PluginError(f"hypothesis {entry.name!r} of plugin {name!r} is already registered")
                self._entries[entry.name] = entry

    @property
    def names(self) -> list[str]:
        """Names in report order."""
        return list(self._entries)

    def __iter__(self) -> Iterator[Hypothesis]:
        return iter(self._entries.values())

    def get(self, name: str) -> Hypothesis:
        """The hypothesis called ``name``."""
        try:
            return self._entries[name]
        except KeyError:
            raise PluginError(f"unknown hypothesis {name!r}: registered are {', '.join(self.names)}") from None


def get_hypotheses() -> HypothesisRegistry:
    """The hypotheses of the process's plugin manager (built-ins first); cheap, built per call so
    that a refreshed manager (``plugin_manager(refresh=True)``) is seen."""
    return HypothesisRegistry()


__all__ = ["BUILTINS", "HypothesisRegistry", "get_hypotheses"]
