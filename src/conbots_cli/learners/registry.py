"""The learner-algorithm registry: the built-in algorithms and those of plugins, by name.

Every algorithm implements :class:`~conbots_cli.learners.protocol.LearnerAlgorithm` (re-exported
here with the other protocol types). The training loop (:mod:`conbots_cli.learners.chains`), the
snapshots (:mod:`conbots_cli.learners.snapshots`) and the evaluation (:mod:`conbots_cli.evaluation`)
only use that protocol, so adding an algorithm is one module plus one entry in
:data:`BUILTIN_ALGORITHMS`, or, from outside the package, a plugin implementing the
``conbots_learner_algorithms`` hook (:mod:`conbots_cli.learners.hookspecs`).
"""

from __future__ import annotations

import pluggy

from conbots_cli.errors import ConbotsError
from conbots_cli.learners.a2c import A2C_ALGORITHM
from conbots_cli.learners.hookspecs import LearnerHookSpecs
from conbots_cli.learners.ppo import PPO_ALGORITHM
from conbots_cli.learners.protocol import BatchPolicy, Learner, LearnerAlgorithm, LearnerState, Progress
from conbots_cli.learners.recommended import SAC_FAST, SAC_GREEDY
from conbots_cli.learners.references import HEURISTIC_ALGORITHM, MOTIONLESS_ALGORITHM
from conbots_cli.learners.sac import SAC_ALGORITHM
from conbots_cli.learners.td3 import TD3_ALGORITHM
from conbots_cli.runtime.plugins import PluginError, add_hookspecs, declarations, plugin_manager as shared_plugin_manager

DEFAULT_ALGORITHM = "a2c"
"""The paper's learner (SB3-default A2C); a run config without ``algo`` uses it."""

BUILTIN_ALGORITHMS: dict[str, LearnerAlgorithm] = {
    A2C_ALGORITHM.name: A2C_ALGORITHM,
    PPO_ALGORITHM.name: PPO_ALGORITHM,
    SAC_ALGORITHM.name: SAC_ALGORITHM,
    TD3_ALGORITHM.name: TD3_ALGORITHM,
    SAC_FAST.name: SAC_FAST,
    SAC_GREEDY.name: SAC_GREEDY,
    HEURISTIC_ALGORITHM.name: HEURISTIC_ALGORITHM,
    MOTIONLESS_ALGORITHM.name: MOTIONLESS_ALGORITHM,
}
"""The algorithms conbots ships, by name (one line per algorithm; a named entry with other
defaults is one :func:`conbots_cli.learners.named.named_algorithm` line)."""


def plugin_manager() -> pluggy.PluginManager:
    """The process's shared plugin manager (:func:`conbots_cli.runtime.plugins.plugin_manager`)
    with :class:`~conbots_cli.learners.hookspecs.LearnerHookSpecs` added; register a plugin object
    on it to add algorithms at run time."""
    manager = shared_plugin_manager()
    add_hookspecs(manager, LearnerHookSpecs)
    return manager


def algorithms(manager: pluggy.PluginManager | None = None) -> dict[str, LearnerAlgorithm]:
    """Every available algorithm by name: the built-in ones, then those of plugins.

    Raises :class:`ConbotsError` naming the plugin when two algorithms share a name or a plugin's
    hook fails.
    """
    return {name: algorithm for name, (algorithm, _) in algorithm_plugins(manager).items()}


def algorithm_plugins(manager: pluggy.PluginManager | None = None) -> dict[str, tuple[LearnerAlgorithm, str | None]]:
    """Every available algorithm by name with the plugin that declares it (``None`` when built
    in), in :func:`algorithms`' order and with its errors."""
    if manager is None:
        manager = plugin_manager()
    else:
        add_hookspecs(manager, LearnerHookSpecs)
    found: dict[str, tuple[LearnerAlgorithm, str | None]] = {name: (a, None) for name, a in BUILTIN_ALGORITHMS.items()}
    for plugin, declared in declarations(manager, "conbots_learner_algorithms"):
        for algorithm in declared:
            name = getattr(algorithm, "name", None)
            if not isinstance(name, str) or not name or name != name.lower():
                raise PluginError(f"plugin {plugin!r}: a learner algorithm has no lowercase name ({name!r})")
            if name in found:
                raise PluginError(f"learner algorithm {name!r} of plugin {plugin!r} is already defined")
            found[name] = (algorithm, plugin)
    return found


def get_algorithm(name: str) -> LearnerAlgorithm:
    """The algorithm called ``name``; :class:`ConbotsError` listing the available ones otherwise."""
    if name.lower() in BUILTIN_ALGORITHMS:  # no plugin may take a built-in name: skip loading plugins
        return BUILTIN_ALGORITHMS[name.lower()]
    available = algorithms()
    try:
        return available[name.lower()]
    except KeyError:
        raise ConbotsError(f"unknown learner algorithm {name!r}: available are {', '.join(sorted(available))}") from None


__all__ = [
    "BUILTIN_ALGORITHMS",
    "DEFAULT_ALGORITHM",
    "BatchPolicy",
    "Learner",
    "LearnerAlgorithm",
    "LearnerState",
    "Progress",
    "algorithm_plugins",
    "algorithms",
    "get_algorithm",
    "plugin_manager",
]
