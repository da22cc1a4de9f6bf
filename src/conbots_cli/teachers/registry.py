"""The teacher-algorithm registry: one protocol, GAIL its first entry.

A teacher algorithm is a :class:`TeacherAlgorithm`: a ``name`` (``algorithm = "gail"`` in a
train-teacher config), a one-line ``description``, a pydantic ``hyperparameters`` model whose
fields all have defaults (and which has a ``timesteps_per_iteration`` property), and
``make_trainer(config, expert, metric_fn, threads)`` returning an :class:`IterativeTrainer`. The
training loop over that protocol (:func:`conbots_cli.teachers.training.train_teacher`) owns the
output folder, the snapshots, the metrics and resume; the trainer only does one iteration at a
time and hands out its state.

Adding a BC teacher is one module (``teachers/bc.py``: its hyper-parameter model and its trainer)
plus one line in :data:`BUILT_IN` below. A third party adds one through the
``conbots_teacher_algorithms`` hook (:mod:`conbots_cli.teachers.hookspecs`) on the shared plugin
manager, with no change here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol

import torch as th

from conbots_cli.data.expert import ExpertDataset
from conbots_cli.runtime.plugins import PluginError, add_hookspecs, declarations, plugin_manager
from conbots_cli.teachers.gail.config import GailConfig
from conbots_cli.teachers.gail.trainer import GailTrainer
from conbots_cli.teachers.hookspecs import TeacherHookSpecs
from conbots_cli.teachers.policies import MlpTeacher

if TYPE_CHECKING:  # training_config looks algorithms up here at call time
    from conbots_cli.teachers.training_config import TeacherTrainingConfig

MetricFn = Callable[[MlpTeacher], dict[str, float]]


class IterativeTrainer(Protocol):
    """What the training loop drives (:class:`~conbots_cli.teachers.gail.trainer.GailTrainer` is one).

    ``iteration`` counts finished iterations (0 before the first), ``timesteps`` the environment
    steps taken. An iteration must depend only on the state at its start (seeds derived from the
    run's seed and the iteration), so that :meth:`load_state` of a snapshot resumes exactly.
    """

    iteration: int

    @property
    def timesteps(self) -> int: ...

    def pretrain(self) -> dict[str, float]:
        """Work before the first iteration (e.g. behaviour cloning); its metrics join iteration 1's."""
        ...

    def run_iteration(self, on_rollout: Callable[[int], None] | None = None) -> dict[str, Any]:
        """Run the next iteration; return its metrics (JSON-ready, with ``iteration``)."""
        ...

    def teacher(self, card: dict[str, Any] | None = None) -> MlpTeacher:
        """The current deterministic policy as a project teacher."""
        ...

    def state(self) -> tuple[dict[str, th.Tensor], dict[str, Any]]: ...

    def load_state(self, tensors: dict[str, th.Tensor], meta: dict[str, Any]) -> None: ...


@dataclass(frozen=True)
class TeacherAlgorithm:
    """One entry of the registry (module docstring)."""

    name: str
    description: str
    hyperparameters: type[Any]
    make_trainer: Callable[[TeacherTrainingConfig, ExpertDataset, MetricFn | None, int | None], IterativeTrainer]


BUILT_IN: tuple[TeacherAlgorithm, ...] = (
    TeacherAlgorithm(
        name="gail",
        description="GAIL with a TRPO generator (the paper's teachers), behaviour-cloning warm start",
        hyperparameters=GailConfig,
        make_trainer=GailTrainer,
    ),
)
"""The algorithms that ship with conbots (a new one: one line here)."""


def teacher_algorithms() -> dict[str, TeacherAlgorithm]:
    """Every teacher algorithm, built-in and from plugins, by name."""
    found = {entry.name: entry for entry in BUILT_IN}
    manager = plugin_manager()
    add_hookspecs(manager, TeacherHookSpecs)
    for plugin, declared in declarations(manager, "conbots_teacher_algorithms"):
        for entry in declared:
            if not isinstance(entry, TeacherAlgorithm):
                raise PluginError(
                    f"plugin {plugin!r}: conbots_teacher_algorithms must return TeacherAlgorithm objects, got {type(entry).__name__}"
                )
            if entry.name in found:
                raise PluginError(f"teacher algorithm {entry.name!r} of plugin {plugin!r} is declared twice")
            found[entry.name] = entry
    return found


def get_teacher_algorithm(name: str) -> TeacherAlgorithm:
    """The algorithm called ``name``; :class:`PluginError` listing the known ones otherwise."""
    algorithms = teacher_algorithms()
    try:
        return algorithms[name.lower()]
    except KeyError:
        raise PluginError(f"unknown teacher algorithm {name!r}: known are {', '.join(sorted(algorithms))}") from None


__all__ = ["BUILT_IN", "IterativeTrainer", "TeacherAlgorithm", "get_teacher_algorithm", "teacher_algorithms"]
