"""The task figure hook: a task may contribute its own report figure (``conbots_task_figure``);
``Task.figure`` returns ``None`` for a task without one and validates what a plugin returns."""

from __future__ import annotations

import numpy as np
import pytest

from conbots_cli.runtime.plugins import new_plugin_manager
from conbots_cli.tasks import (
    PluginError,
    TaskFigureInput,
    TaskInfo,
    TaskRegistry,
    hookimpl,
    make_plugin_manager,
)

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")


def _episode(steps: int = 12) -> np.ndarray:
    return np.column_stack([np.linspace(20.0, 40.0, steps), np.full(steps, 30.0)])


def figure_input(task: str = "drawn") -> TaskFigureInput:
    """A two-episode run: one learner per condition, three game units."""
    targets = (_episode(), _episode(8))
    return TaskFigureInput(
        task=task,
        modality="LH",
        coupling="teacher",
        units=(0, 1, 2),
        curve={"connected": np.full((2, 3), 0.6), "alone": np.full((2, 3), 0.4)},
        unit=2,
        learners={"connected": "learner 0", "alone": "learner 1"},
        episode_names=("episode 0", "episode 1"),
        targets=targets,
        paths={"connected": (targets[0] + 0.5, None), "alone": (targets[0] - 0.5, targets[1])},
        similarity={"connected": (0.9, float("nan")), "alone": (0.8, 0.7)},
        distance={"connected": (0.5, float("nan")), "alone": (0.5, 0.0)},
    )


class DrawingPlugin:
    """A task ``drawn`` that draws its targets and the connected learner's paths."""

    def __init__(self, result=None, error: Exception | None = None):
        self.received: list[TaskFigureInput] = []
        self._result = result
        self._error = error

    @hookimpl
    def conbots_tasks(self):
        return [TaskInfo(name="drawn", description="draws", evaluation_size=2, h3_threshold=0.5, h4_convergence_unit=1)]

    @hookimpl
    def conbots_task_figure(self, task, figure_input):
        if task != "drawn":
            return None
        self.received.append(figure_input)
        if self._error is not None:
            raise self._error
        if self._result is not None:
            return self._result
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots()
        for e, target in enumerate(figure_input.targets):
            ax.plot(*target.T, color="grey")
            path = figure_input.paths["connected"][e]
            if path is not None:
                ax.plot(*path.T)
        return fig


def registry_with(plugin: object) -> TaskRegistry:
    manager = make_plugin_manager()
    manager.register(plugin, name="drawing-plugin")
    return TaskRegistry(manager)


def test_a_task_draws_its_own_figure_from_the_figure_input():
    from matplotlib.figure import Figure
    import matplotlib.pyplot as plt

    plugin = DrawingPlugin()
    registry = registry_with(plugin)
    data = figure_input()
    fig = registry.get("drawn").figure(data)
    assert isinstance(fig, Figure) and len(fig.axes[0].lines) == 3
    assert plugin.received == [data] and data.n_episodes == 2
    plt.close(fig)


def test_a_task_without_the_hook_has_no_figure():
    registry = registry_with(DrawingPlugin())
    assert registry.get("fc").figure(figure_input("fc")) is None


def test_the_figure_input_is_frozen():
    data = figure_input()
    with pytest.raises(AttributeError):
        data.unit = 3  # type: ignore[misc]


@pytest.mark.parametrize(
    ("plugin", "message"),
    [
        (DrawingPlugin(result="a picture"), r"conbots_task_figure must return a matplotlib Figure or None, got str"),
        (DrawingPlugin(error=RuntimeError("no ink")), r"conbots_task_figure failed: no ink"),
    ],
)
def test_a_bad_figure_is_a_plugin_error_naming_the_plugin(plugin, message):
    task = registry_with(plugin).get("drawn")
    with pytest.raises(PluginError, match=message) as caught:
        task.figure(figure_input())
    assert str(caught.value).startswith("plugin 'drawing-plugin' (task 'drawn'): ")


def test_an_implementation_with_wrong_argument_names_is_reported_when_the_spec_is_added():
    class Misspelt:
        @hookimpl
        def conbots_task_figure(self, task, data):
            return None

    manager = new_plugin_manager([])
    manager.register(Misspelt(), name="misspelt")
    with pytest.raises(PluginError, match=r"plugin 'misspelt': .*conbots_task_figure"):
        TaskRegistry(manager)
