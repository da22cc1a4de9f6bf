"""A tiny FC-like task plugin (task ``"testfc"``) for tests that must not depend on the real FC
plugin being installed; :func:`install` makes it the only task of the default registry."""

from __future__ import annotations

import numpy as np
import pluggy

from conbots_cli.runtime.plugins import PROJECT_NAME
from conbots_cli.tasks import TaskHookSpecs, TaskInfo, TaskRegistry, fc_cursor, hookimpl
from conbots_cli.tasks import registry as task_registry

TASK = "testfc"


class TestFcPlugin:
    """FC episodes straight from ``fc_cursor.fc_episode``; offsets like the FC plugin's
    (``constant`` α = 3, ``random`` α ∈ {0, …, 10} from the seed, or a number)."""

    __test__ = False  # not a test class despite its name

    @hookimpl
    def conbots_tasks(self):
        return [TaskInfo(name=TASK, description="FC for tests", evaluation_size=3, h3_threshold=0.5, h4_convergence_unit=2)]

    @hookimpl
    def conbots_task_episodes(self, task, purpose, count, seed, options):
        if task != TASK:
            return None
        rng = np.random.default_rng(seed)
        offset = options.get("offset", "constant")
        episodes = []
        for _ in range(count):
            alpha = 3.0 if offset == "constant" else float(rng.integers(0, 11)) if offset == "random" else float(offset)
            episodes.append(fc_cursor.fc_episode(alpha))
        return episodes


def install(monkeypatch) -> str:
    """Make :class:`TestFcPlugin` the default registry's only plugin (undone by ``monkeypatch``);
    returns the task's name."""
    manager = pluggy.PluginManager(PROJECT_NAME)
    manager.add_hookspecs(TaskHookSpecs)
    manager.register(TestFcPlugin(), name="test-fc")
    monkeypatch.setattr(task_registry, "_default_registry", TaskRegistry(manager))
    return TASK
