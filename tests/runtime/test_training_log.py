"""The per-update training log: columns, resume (rows after the resumed unit dropped), torn lines."""

from __future__ import annotations

import math

import pytest

from conbots_cli.runtime.training_log import LEARNER_COLUMNS, TrainingLog, read_training_log


def _rows(units: range, per_unit: int = 3) -> list[dict[str, float | int]]:
    rows = []
    for unit in units:
        for k in range(per_unit):
            step = (unit - 1) * per_unit + k + 1
            rows.append({"unit": unit, "steps": step * 5, "updates": step, "reward": 0.25 * step, "grad_norm": 1.5})
    return rows


def test_header_and_empty_cells(tmp_path):
    path = tmp_path / "log" / "training.csv"
    with TrainingLog(path) as log:
        log.write({"unit": 1, "steps": 5, "reward": 0.5, "episode_return": None, "entropy": float("nan")})
    lines = path.read_text().splitlines()
    assert lines[0] == ",".join(LEARNER_COLUMNS)
    cells = dict(zip(LEARNER_COLUMNS, lines[1].split(",")))
    assert cells["unit"] == "1" and cells["steps"] == "5" and cells["reward"] == "0.5"
    assert cells["episode_return"] == "" and cells["entropy"] == "" and cells["policy_loss"] == ""
    data = read_training_log(path)
    assert data["reward"] == [0.5] and math.isnan(data["entropy"][0])


def test_unknown_column_is_refused(tmp_path):
    with TrainingLog(tmp_path / "t.csv") as log, pytest.raises(ValueError, match="rewrd"):
        log.write({"unit": 1, "rewrd": 1.0})


def test_resume_drops_rows_after_the_resumed_unit(tmp_path):
    whole = tmp_path / "whole.csv"
    with TrainingLog(whole) as log:
        for row in _rows(range(1, 5)):
            log.write(row)
    resumed = tmp_path / "resumed.csv"
    with TrainingLog(resumed) as log:
        for row in _rows(range(1, 4)):  # units 1-3 written; unit 3's snapshot never saved
            log.write(row)
    with open(resumed, "a") as stream:
        stream.write("4,61,12,0.")  # a torn line from a crash in the middle of a write
    with TrainingLog(resumed, keep_through=2) as log:
        assert log.rows_kept == 6
        for row in _rows(range(3, 5))[0:]:
            log.write(row)
    assert resumed.read_bytes() == whole.read_bytes()


def test_new_log_replaces_an_old_one(tmp_path):
    path = tmp_path / "t.csv"
    with TrainingLog(path) as log:
        log.write({"unit": 1, "steps": 5})
    with TrainingLog(path) as log:
        pass
    assert path.read_text().splitlines() == [",".join(LEARNER_COLUMNS)]


def test_other_header_is_not_kept(tmp_path):
    path = tmp_path / "t.csv"
    path.write_text("unit,steps\n1,5\n")
    with TrainingLog(path, keep_through=3) as log:
        assert log.rows_kept == 0
    assert read_training_log(path)["unit"] == []


def test_closed_log_refuses_rows(tmp_path):
    log = TrainingLog(tmp_path / "t.csv")
    log.close()
    log.close()
    with pytest.raises(ValueError, match="closed"):
        log.write({"unit": 1})


def test_tensorboard_events_with_purge_on_resume(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    folder = tmp_path / "tb"
    with TrainingLog(tmp_path / "t.csv", tensorboard_dir=folder, tag_prefix="learner/") as log:
        for row in _rows(range(1, 3)):
            log.write(row)
    with TrainingLog(tmp_path / "t.csv", keep_through=1, tensorboard_dir=folder, tag_prefix="learner/") as log:
        for row in _rows(range(2, 3)):
            log.write({**row, "reward": -1.0})
    events = EventAccumulator(str(folder))
    events.Reload()
    assert "learner/reward" in events.Tags()["scalars"] and "learner/unit" not in events.Tags()["scalars"]
    scalars = [(event.step, event.value) for event in events.Scalars("learner/reward")]
    # the first run's unit-2 events are purged: each step once, unit 2 with the resumed values
    assert [step for step, _ in scalars] == [5, 10, 15, 20, 25, 30]
    assert [value for step, value in scalars if step > 15] == [-1.0, -1.0, -1.0]


# --------------------------------------------------------------------------------------------
# The learners' logs (SB3 callback + chains)


def _config(algo: str, units: int, **table):
    from conbots_cli.learners.config import LearnerRunConfig

    return LearnerRunConfig.model_validate(
        {"teacher": "oracle", "learners": 1, "units": units, "steps_per_unit": 40, "algo": algo, "conditions": ["connected"],
         "engine": "sb3", algo: table}  # the SB3 chains write the logs (the batched engine: not yet)
    )


@pytest.mark.parametrize(("algo", "table"), [("a2c", {}), ("sac", {"learning_starts": 10, "net_arch": [16]})])
def test_a_resumed_run_writes_the_log_of_an_uninterrupted_one(tmp_path, algo, table):
    from conbots_cli.learners.training import train_run

    train_run(tmp_path / "whole", _config(algo, 3, **table))
    train_run(tmp_path / "part", _config(algo, 1, **table))
    chain = "learners/learner-00/connected/training.csv"
    with open(tmp_path / "part" / chain, "a") as stream:
        stream.write("2,45,9,0.1,,0.3\n")  # rows of a unit whose snapshot never got written
    train_run(tmp_path / "part", _config(algo, 3, **table))
    whole = (tmp_path / "whole" / chain).read_text()
    assert (tmp_path / "part" / chain).read_text() == whole
    data = read_training_log(tmp_path / "whole" / chain)
    assert data["unit"][0] == 1 and data["unit"][-1] == 3 and data["steps"][-1] == 120
    assert all(b > a for a, b in zip(data["steps"], data["steps"][1:]))
    trained = [k for k, u in enumerate(data["updates"]) if u > 0]
    for column in ("reward", "action_mean", "action_std"):
        assert not any(math.isnan(v) for v in data[column])
    for column in ("policy_loss", "value_loss", "grad_norm"):
        assert trained and all(math.isfinite(data[column][k]) for k in trained)
    if algo == "a2c":  # one row per update, every 5 steps; the gradient norm before clipping at 0.5
        assert data["updates"] == [float(k) for k in range(1, 25)]
        assert max(data["grad_norm"]) > 0.5 and all(v > 0 for v in data["entropy"])
    else:  # one row per 5 steps; no update during the 10 warm-up steps
        assert data["steps"][:3] == [5.0, 10.0, 15.0] and data["updates"][:2] == [0.0, 0.0]
        assert all(math.isfinite(data["critic_grad_norm"][k]) and data["ent_coef"][k] > 0 for k in trained)


@pytest.mark.parametrize(("algo", "table"), [("a2c", {}), ("sac", {"learning_starts": 10, "net_arch": [16]})])
def test_logging_changes_no_number_of_the_training(algo, table):
    import torch

    from conbots_cli.learners.chains import build_learner

    config = _config(algo, 1, **table)
    states = []
    for log in (None, []):
        learner = build_learner(config, "connected", None, 7)
        learner.train_unit(40, 11, 13, None, log=None if log is None else log.append)
        states.append(learner.state().tensors)
        learner.close()
        if log is not None:
            assert len(log) == 8 and log[-1]["steps"] == 40
    assert sorted(states[0]) == sorted(states[1])
    for name, tensor in states[0].items():
        assert torch.equal(tensor, states[1][name]), name


def test_scalar_events_of_free_form_metrics(tmp_path):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from conbots_cli.runtime.training_log import ScalarEvents

    events = ScalarEvents(tmp_path / "tb", tag_prefix="teacher/")
    for i in (1, 2, 3):
        events.write({"iteration": i, "timesteps": 10 * i, "kl": 0.01 * i, "note": "x", "nan": float("nan")}, 10 * i)
    events.close()
    resumed = ScalarEvents(tmp_path / "tb", purge_step=21, tag_prefix="teacher/")  # iteration 3 redone
    resumed.write({"kl": 0.5}, 30)
    resumed.close()
    accumulator = EventAccumulator(str(tmp_path / "tb"))
    accumulator.Reload()
    assert accumulator.Tags()["scalars"] == ["teacher/kl"]
    assert [(e.step, round(e.value, 3)) for e in accumulator.Scalars("teacher/kl")] == [(10, 0.01), (20, 0.02), (30, 0.5)]
