"""Batched SAC through the population engine (``train-learner --engine batched --algo sac``): the
run's snapshots are SB3's format and close to the sb3 engine's, a killed run resumes byte for
byte, the numbers do not depend on the number of workers, and ``sac-fast`` has the hook too."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from conbots_cli.learners import snapshots
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.population import has_population
from conbots_cli.learners.population.sac import BatchedSAC
from conbots_cli.learners.registry import get_algorithm
from conbots_cli.learners.training import train_run
from conbots_cli.runtime.executors import LocalExecutor

SMALL = {"learning_starts": 15, "batch_size": 8, "buffer_size": 100, "net_arch": [16, 16]}


def config_of(engine: str, **fields) -> LearnerRunConfig:
    data = {"learners": 2, "units": 2, "steps_per_unit": 40, "engine": engine, "algo": "sac", "sac": SMALL, **fields}
    return LearnerRunConfig.model_validate(data)


def states_of(run: Path) -> dict[str, dict]:
    return {
        str(card.relative_to(run)): snapshots.load_state(card.with_suffix("")).tensors
        for card in sorted((run / "learners").rglob("unit-*.json"))
    }


def weights_of(run: Path) -> dict[str, str]:
    return {
        str(card.relative_to(run)): snapshots.read_card(card.with_suffix(""))["weights"]["sha256"]
        for card in sorted((run / "learners").rglob("unit-*.json"))
    }


def test_sac_entries_have_the_batched_engine():
    for name in ("sac", "sac-fast"):
        algorithm = get_algorithm(name)
        params = algorithm.hyperparameters()
        assert has_population(algorithm, params)
        assert isinstance(algorithm.population(params.model_copy(update={"net_arch": [4]}), [1]), BatchedSAC)
    assert not has_population(get_algorithm("td3"), get_algorithm("td3").hyperparameters())


def test_a_batched_run_resumes_byte_identically_and_is_close_to_the_sb3_engine(tmp_path, monkeypatch):
    config = config_of("batched")
    reference = tmp_path / "reference"
    train_run(reference, config)
    sb3 = tmp_path / "sb3"
    train_run(sb3, config_of("sb3"))
    ours, theirs = states_of(reference), states_of(sb3)
    assert sorted(ours) == sorted(theirs) and len(ours) == 2 * 2 * 3
    for key, tensors in theirs.items():
        assert sorted(ours[key]) == sorted(tensors), key
        for name, value in tensors.items():
            torch.testing.assert_close(ours[key][name], value, rtol=1e-4, atol=1e-4, msg=f"{key} {name}")

    original = BatchedSAC.train_unit
    calls = {"n": 0}

    def crashing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return original(self, *args, **kwargs)

    run = tmp_path / "run"
    monkeypatch.setattr(BatchedSAC, "train_unit", crashing)
    with pytest.raises(KeyboardInterrupt):
        train_run(run, config)
    monkeypatch.setattr(BatchedSAC, "train_unit", original)
    assert len(weights_of(run)) == 2 * 2 * 2  # units 0 and 1 of every chain
    summary = train_run(run, config)
    assert summary.units_trained == 4
    assert weights_of(run) == weights_of(reference)


def test_batched_sac_does_not_depend_on_the_number_of_workers(tmp_path):
    """~10 s: two spawned workers import torch and SB3."""
    config = config_of("batched", units=1, conditions=("connected", "alone"))
    train_run(tmp_path / "one", config, workers=1)
    with LocalExecutor(workers=2) as executor:
        train_run(tmp_path / "two", config, executor=executor)
    one, two = weights_of(tmp_path / "one"), weights_of(tmp_path / "two")
    assert one == two and len(one) == 2 * 2 * 2
