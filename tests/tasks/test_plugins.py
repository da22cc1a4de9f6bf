"""The task plugin contract: discovery through entry points and the core's validation of what a
plugin returns (every error must name the plugin)."""

from __future__ import annotations

from importlib.metadata import entry_points

import numpy as np
import pytest

from conbots_cli.errors import ConbotsError
from conbots_cli.tasks import (
    ENTRY_POINT_GROUP,
    PluginError,
    Score,
    TaskInfo,
    TaskRegistry,
    get_registry,
    get_task,
    hookimpl,
    make_plugin_manager,
)


def good_episode(steps: int = 10) -> np.ndarray:
    return np.column_stack([np.linspace(20.0, 40.0, steps), np.full(steps, 30.0)])


class ToyPlugin:
    """A configurable in-test plugin with one task ``toy``; each attribute breaks one thing."""

    def __init__(self, *, info=None, episodes=None, score=None, tasks_error=None):
        self.info = info or TaskInfo(
            name="toy", description="toy", evaluation_size=2, h3_threshold=0.5, h4_convergence_unit=1
        )
        self._episodes = episodes
        self._score = score
        self._tasks_error = tasks_error

    @hookimpl
    def conbots_tasks(self):
        if self._tasks_error is not None:
            raise self._tasks_error
        return [self.info]

    @hookimpl
    def conbots_task_episodes(self, task, purpose, count, seed, options):
        if task != self.info.name:
            return None
        if self._episodes is not None:
            return self._episodes(count)
        return [good_episode() for _ in range(count)]

    @hookimpl
    def conbots_task_score(self, task, path, target):
        if task != self.info.name:
            return None
        return self._score if self._score is not None else Score(0.75, 1.0)


def registry_with(plugin: object, name: str = "broken-plugin") -> TaskRegistry:
    """A registry of the installed entry points plus ``plugin`` registered under ``name``."""
    manager = make_plugin_manager()
    manager.register(plugin, name=name)
    return TaskRegistry(manager)


# --- discovery --------------------------------------------------------------------------------


def test_fc_and_wesl_are_found_through_entry_points():
    names = {point.name for point in entry_points(group=ENTRY_POINT_GROUP)}
    assert {"fc", "wesl"} <= names
    registry = get_registry(refresh=True)
    assert {"fc", "wesl"} <= set(registry.names)
    assert registry.names == sorted(registry.names)
    fc, wesl = registry.get("fc"), registry.get("wesl")
    assert (fc.plugin, wesl.plugin) == ("fc", "wesl")
    assert (fc.info.evaluation_size, fc.info.h4_convergence_unit) == (50, 4)
    assert (wesl.info.evaluation_size, wesl.info.h4_convergence_unit) == (26, 3)
    for task in (fc, wesl):
        assert 0.0 < task.info.h3_threshold < 1.0
        assert task.info.description


def test_get_task_is_case_insensitive_and_unknown_names_list_the_installed_tasks():
    assert get_task("FC").name == "fc"
    with pytest.raises(PluginError, match=r"unknown task 'nope': installed tasks are .*fc.*wesl"):
        get_registry().get("nope")
    assert issubclass(PluginError, ConbotsError)


def test_an_extra_plugin_object_is_served_beside_the_entry_points():
    registry = TaskRegistry(make_plugin_manager([ToyPlugin()]))
    assert {"toy", "fc", "wesl"} <= set(registry.names)
    task = registry.get("toy")
    episodes = task.episodes("evaluate")
    assert len(episodes) == 2 and episodes[0].dtype == np.float64
    assert task.score(episodes[0], episodes[0]) == Score(0.75, 1.0, {})
    # the other plugins' hooks return None for "toy" and the toy's for theirs
    assert registry.get("fc").episodes("evaluate", count=1)[0].shape == (250, 2)


# --- validation of episodes -------------------------------------------------------------------


@pytest.mark.parametrize(
    ("episodes", "message"),
    [
        (lambda n: [np.zeros((10, 3)) + 30.0] * n, r"episode 0 has shape \(10, 3\), expected \(T, 2\)"),
        (lambda n: [np.full((1, 2), 30.0)] * n, r"shape \(1, 2\)"),
        (lambda n: [np.full(10, 30.0)] * n, r"shape \(10,\)"),
        (lambda n: [good_episode(), np.where(np.eye(10, 2) > 0, np.nan, 30.0)][:n], r"episode 1 holds NaN"),
        (lambda n: [good_episode(), good_episode() + [0.0, np.inf]][:n], r"episode 1 holds NaN or infinite"),
        (lambda n: [good_episode() + 25.0] * n, r"episode 0 leaves the board \(\[45\.00, 65\.00\]"),
        (lambda n: [good_episode() - 25.0] * n, r"leaves the board"),
        (lambda n: [good_episode()] * (n + 1), r"asked for 2 episodes, got 3"),
        (lambda n: [[["a", "b"]] * 3] * n, r"episode 0 is not numeric"),
        (lambda n: 42, r"episodes must be a list"),
    ],
)
def test_bad_episodes_are_reported_naming_the_plugin_and_task(episodes, message):
    task = registry_with(ToyPlugin(episodes=episodes)).get("toy")
    with pytest.raises(PluginError, match=message) as caught:
        task.episodes("evaluate")
    assert str(caught.value).startswith("plugin 'broken-plugin' (task 'toy'): ")
    assert "\n" not in str(caught.value)


def test_a_plugin_that_does_not_answer_for_its_own_task_is_reported():
    plugin = ToyPlugin(episodes=lambda n: None)
    with pytest.raises(PluginError, match=r"plugin 'broken-plugin' \(task 'toy'\): conbots_task_episodes returned nothing"):
        registry_with(plugin).get("toy").episodes("train", count=3, seed=1)


def test_episode_count_below_one_is_refused_before_asking_the_plugin():
    calls = []
    plugin = ToyPlugin(episodes=lambda n: calls.append(n) or [good_episode()] * n)
    with pytest.raises(PluginError, match="episode count 0: expected at least 1"):
        registry_with(plugin).get("toy").episodes("evaluate", count=0)
    assert calls == []


# --- validation of scores ---------------------------------------------------------------------


@pytest.mark.parametrize(
    ("score", "message"),
    [
        (Score(1.5, 0.0), r"similarity 1\.5 outside \[0, 1\]"),
        (Score(-0.1, 0.0), r"similarity -0\.1 outside \[0, 1\]"),
        (Score(float("nan"), 0.0), r"similarity nan outside"),
        (Score(0.5, -1.0), r"distance -1\.0: expected a finite value >= 0"),
        (Score(0.5, float("inf")), r"distance inf"),
        (0.5, r"conbots_task_score must return a Score, got float"),
    ],
)
def test_bad_scores_are_reported_naming_the_plugin(score, message):
    task = registry_with(ToyPlugin(score=score)).get("toy")
    episode = good_episode()
    with pytest.raises(PluginError, match=message) as caught:
        task.score(episode, episode)
    assert str(caught.value).startswith("plugin 'broken-plugin' (task 'toy'): ")


# --- validation of declarations ---------------------------------------------------------------


def test_a_task_name_declared_twice_is_reported_with_both_plugins():
    info = TaskInfo(name="fc", description="impostor", evaluation_size=1, h3_threshold=0.5, h4_convergence_unit=1)
    with pytest.raises(PluginError, match=r"task 'fc' is declared by both plugin '[\w-]+' and plugin '[\w-]+'") as caught:
        registry_with(ToyPlugin(info=info))
    assert "plugin 'fc'" in str(caught.value) and "plugin 'broken-plugin'" in str(caught.value)


@pytest.mark.parametrize(
    ("info", "message"),
    [
        (TaskInfo("Toy", "x", 1, 0.5, 1), r"task name 'Toy': expected a lowercase identifier"),
        (TaskInfo("", "x", 1, 0.5, 1), r"task name '': expected a lowercase identifier"),
        (TaskInfo("to y", "x", 1, 0.5, 1), r"task name 'to y'"),
        (TaskInfo("toy", "x", 0, 0.5, 1), r"task 'toy': evaluation_size 0: expected >= 1"),
        (TaskInfo("toy", "x", 1, 1.5, 1), r"task 'toy': h3_threshold 1\.5: expected within \[0, 1\]"),
        (TaskInfo("toy", "x", 1, 0.5, -1), r"task 'toy': h4_convergence_unit -1: expected >= 0"),
        ({"name": "toy"}, r"conbots_tasks must return TaskInfo objects, got dict"),
    ],
)
def test_bad_task_declarations_are_reported_naming_the_plugin(info, message):
    with pytest.raises(PluginError, match=message) as caught:
        registry_with(ToyPlugin(info=info))
    assert str(caught.value).startswith("plugin 'broken-plugin': ")


def test_a_crashing_declaration_becomes_a_plugin_error():
    with pytest.raises(PluginError, match=r"plugin 'broken-plugin': conbots_tasks failed: disk on fire"):
        registry_with(ToyPlugin(tasks_error=RuntimeError("disk on fire")))


def test_a_crashing_episode_or_score_hook_becomes_a_plugin_error():
    def explode(count):
        raise ZeroDivisionError("bad maths")

    task = registry_with(ToyPlugin(episodes=explode)).get("toy")
    with pytest.raises(PluginError, match=r"plugin 'broken-plugin' \(task 'toy'\): conbots_task_episodes failed: bad maths"):
        task.episodes("evaluate")

    class ScoreCrash(ToyPlugin):
        @hookimpl
        def conbots_task_score(self, task, path, target):
            raise KeyError("missing")

    task = registry_with(ScoreCrash()).get("toy")
    with pytest.raises(PluginError, match="conbots_task_score failed"):
        task.score(good_episode(), good_episode())
