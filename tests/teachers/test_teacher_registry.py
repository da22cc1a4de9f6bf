"""The teacher-algorithm registry: GAIL is built in, and a toy algorithm registered from outside the
package (a plain object on the shared plugin manager, as an entry point would) trains through the
common training loop (folder, metrics, snapshots, final teacher)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import torch as th

from conbots_cli.data.expert import ExpertDataset
from conbots_cli.runtime.config import StrictModel
from conbots_cli.runtime.plugins import PluginError, hookimpl, plugin_manager
from conbots_cli.teachers import MlpTeacher, load_teacher
from conbots_cli.teachers.gail import GailConfig, GailTrainer
from conbots_cli.teachers.registry import TeacherAlgorithm, get_teacher_algorithm, teacher_algorithms
from conbots_cli.teachers.training import train_teacher
from conbots_cli.teachers.training_config import TeacherTrainingConfig


class ToyConfig(StrictModel):
    steps_per_iteration: int = 10
    bias: float = 0.5

    @property
    def timesteps_per_iteration(self) -> int:
        return self.steps_per_iteration


class ToyTrainer:
    """A 'trainer' whose teacher is a zero network with output bias ``bias × iteration``."""

    def __init__(self, config: TeacherTrainingConfig, expert: ExpertDataset, metric_fn=None, threads=None) -> None:
        self.hp = config.algorithm_config()
        self.iteration = 0

    @property
    def timesteps(self) -> int:
        return self.iteration * self.hp.steps_per_iteration

    def pretrain(self) -> dict[str, float]:
        return {"toy_pretrained": 1.0}

    def run_iteration(self, on_rollout=None) -> dict[str, Any]:
        self.iteration += 1
        return {"iteration": self.iteration, "timesteps": self.timesteps, "toy_bias": self.hp.bias * self.iteration}

    def teacher(self, card: dict[str, Any] | None = None) -> MlpTeacher:
        zeros = np.zeros
        return MlpTeacher(zeros((6, 4)), zeros(4), zeros((4, 4)), zeros(4), zeros((4, 2)),
                          np.full(2, self.hp.bias * self.iteration), card=card)

    def state(self) -> tuple[dict[str, th.Tensor], dict[str, Any]]:
        return {"toy.iteration": th.tensor([float(self.iteration)])}, {"iteration": self.iteration}

    def load_state(self, tensors: dict[str, th.Tensor], meta: dict[str, Any]) -> None:
        self.iteration = int(meta["iteration"])


class ToyPlugin:
    @hookimpl
    def conbots_teacher_algorithms(self):
        return [TeacherAlgorithm(name="toy", description="a toy", hyperparameters=ToyConfig, make_trainer=ToyTrainer)]


@pytest.fixture
def toy_registered():
    manager = plugin_manager()
    manager.register(ToyPlugin(), name="toy-teacher")
    try:
        yield
    finally:
        manager.unregister(name="toy-teacher")


def expert() -> ExpertDataset:
    observations = np.full((4, 6), 0.5)
    return ExpertDataset(observations=observations, actions=np.zeros((4, 2)), episode_starts=np.array([1, 0, 1, 0], dtype=bool),
                         modality="HH", source="test")


def test_gail_is_the_built_in_entry():
    gail = get_teacher_algorithm("gail")
    assert gail.hyperparameters is GailConfig and gail.make_trainer is GailTrainer
    with pytest.raises(PluginError, match="unknown teacher algorithm 'nope': known are .*gail"):
        get_teacher_algorithm("nope")


def test_a_toy_algorithm_from_outside_trains_through_the_common_loop(toy_registered, tmp_path):
    assert "toy" in teacher_algorithms()
    config = TeacherTrainingConfig.model_validate(
        {"algorithm": "toy", "hyperparameters": {"toy": {"bias": 0.25}}, "timesteps": 40, "snapshots": 2}
    )
    assert config.iterations == 4 and config.snapshot_iterations() == [2, 4]
    result = train_teacher(config, expert(), tmp_path / "out", data_checksum="x")
    assert [m["toy_bias"] for m in result.metrics] == [0.25, 0.5, 0.75, 1.0]
    assert result.metrics[0]["toy_pretrained"] == 1.0
    final = load_teacher(result.teacher_dir)
    np.testing.assert_allclose(final.act(np.zeros((1, 6))), [[1.0, 1.0]])
    assert final.card["hyperparameters"]["algorithm"] == "toy"
    resumed = train_teacher(config, expert(), tmp_path / "out", data_checksum="x", resume=True)
    assert resumed.resumed_from == 4
