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
