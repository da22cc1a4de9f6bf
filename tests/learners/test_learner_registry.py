"""The learner-algorithm registry: A2C built in, and a toy algorithm added from outside the package
through the ``conbots_learner_algorithms`` hook, trained, resumed and evaluated like A2C."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch
from pydantic import Field

from conbots_cli.errors import ConbotsError
from conbots_cli.evaluation.run_evaluation import evaluate_run
from conbots_cli.learners import snapshots
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.protocol import LearnerState
from conbots_cli.learners.registry import BUILTIN_ALGORITHMS, algorithms, get_algorithm
from conbots_cli.learners.training import train_run
from conbots_cli.runtime.config import StrictModel, build_config
from conbots_cli.runtime.plugins import hookimpl, plugin_manager
from conbots_cli.runtime.runs import RunLayout


class ToyParams(StrictModel):
    speed: float = Field(0.5, ge=0, le=2)


class ToyPolicy:
    """Moves every learner by ``speed`` board units along +x, whatever it sees."""

    def __init__(self, speeds: Sequence[float]) -> None:
        self.speeds = np.asarray(speeds, dtype=np.float64)

    @property
    def count(self) -> int:
        return len(self.speeds)

    def act(self, observations: np.ndarray) -> np.ndarray:
        actions = np.zeros(observations.shape[:-1] + (2,))
        actions[..., 0] = self.speeds[:, None]
        return actions


class ToyLearner:
    """Steps its environment with the toy policy; its only state is the steps counter and speed."""

    def __init__(self, env: Any, params: ToyParams) -> None:
        self.env, self.speed, self._steps = env, params.speed, 0

    @property
    def steps(self) -> int:
        return self._steps

    def train_unit(self, steps: int, torch_seed: int, env_seed: int, progress: Any = None) -> int:
        self.env.reset(seed=env_seed)
        for done in range(1, steps + 1):
            _, _, terminated, truncated, _ = self.env.step(np.array([self.speed, 0.0], dtype=np.float32))
            if terminated or truncated:
                self.env.reset()
            if progress is not None:
                progress(done)
        self._steps += steps
        return steps

    def state(self) -> LearnerState:
        return LearnerState({"toy.speed": torch.tensor([self.speed], dtype=torch.float64)}, {"steps": self._steps, "updates": 0})

    def load_state(self, state: LearnerState, where: str) -> None:
        if "toy.speed" not in state.tensors:
            raise ConbotsError(f"{where}: not a toy learner")
        self.speed = float(state.tensors["toy.speed"][0])
        self._steps = int(state.card["steps"])

    def close(self) -> None:
        self.env.close()


class ToyAlgorithm:
    name = "toy"
    source = "tests/learners/test_registry.py"
    hyperparameters = ToyParams

    def unit_granularity(self, params: ToyParams) -> int:
        return 1

    def build(self, env: Any, params: ToyParams, seed: int) -> ToyLearner:
        return ToyLearner(env, params)

    def batch_policy(self, states: Sequence[Mapping[str, Any]]) -> ToyPolicy:
        return ToyPolicy([float(np.asarray(state["toy.speed"])[0]) for state in states])


class ToyPlugin:
    """A third party's plugin object: only the public hook."""

    @hookimpl
    def conbots_learner_algorithms(self):
        return [ToyAlgorithm()]


@pytest.fixture
def toy_plugin():
    plugin = ToyPlugin()
    manager = plugin_manager()
    manager.register(plugin, name="toy-plugin")
    yield plugin
    plugin_manager().unregister(plugin)


def test_a2c_is_built_in_and_unknown_names_are_refused():
    assert BUILTIN_ALGORITHMS["a2c"].source == "stable-baselines3 A2C"
    assert get_algorithm("A2C") is BUILTIN_ALGORITHMS["a2c"]
    with pytest.raises(ConbotsError, match="unknown learner algorithm 'nope': available are a2c"):
        get_algorithm("nope")
    with pytest.raises(ConbotsError, match="algo"):
        build_config(LearnerRunConfig, None, algo="nope")


def test_a2c_run_data_is_unchanged_by_the_algo_field():
    data = LearnerRunConfig.model_validate({"a2c": {"n_steps": 10}, "engine": "sb3"}).to_data()
    assert "algo" not in data and "hyperparameters" not in data and "engine" not in data and data["a2c"]["n_steps"] == 10
    assert list(data)[-1] == "a2c"  # where runs made before the registry have it
    assert LearnerRunConfig.model_validate(data).params.n_steps == 10
    # the batched engine (the default for a2c) adds only its name, after the table
    batched = LearnerRunConfig.model_validate({"a2c": {"n_steps": 10}}).to_data()
    assert batched == {**data, "engine": "batched"}


def test_a_plugin_algorithm_is_trained_resumed_and_evaluated(toy_plugin, tmp_path):
    assert "toy" in algorithms()
    config = LearnerRunConfig.model_validate(
        {"algo": "toy", "toy": {"speed": 0.25}, "learners": 2, "units": 2, "steps_per_unit": 40, "conditions": "alone"}
    )
    assert config.params == ToyParams(speed=0.25)
    data = config.to_data()
    assert data["algo"] == "toy" and data["toy"] == {"speed": 0.25} and "a2c" not in data
    run = tmp_path / "run"
    summary = train_run(run, config)
    assert summary.units_trained == 2 * 3  # units 0, 1, 2 of two learners
    card = snapshots.read_card(RunLayout(run).snapshot_stem(1, "alone", 2))
    assert (card["steps"], card["unit_steps"], card["tensors"]) == (80, 40, ["toy.speed"])
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["config"]["algo"] == "toy"
    again = train_run(run, config)  # resumes: nothing left to do
    assert again.units_trained == 0 and again.units_skipped == 6

    evaluated = evaluate_run(run, ["fc"], coupling="teacher", episodes=3)
    assert evaluated.evaluated == 6
    means = {key: value for key, value in evaluated.means.items() if key[0] == "fc"}
    assert set(key[3] for key in means) == {0, 1, 2}
    # the toy policy does not learn: every unit scores the same
    assert len({round(value[1], 9) for value in means.values()}) == 1


def test_a_broken_plugin_is_named(tmp_path):
    class Broken:
        @hookimpl
        def conbots_learner_algorithms(self):
            raise RuntimeError("boom")

    plugin = Broken()
    plugin_manager().register(plugin, name="broken-plugin")
    try:
        with pytest.raises(ConbotsError, match="broken-plugin.*boom"):
            algorithms()
    finally:
        plugin_manager().unregister(plugin)
