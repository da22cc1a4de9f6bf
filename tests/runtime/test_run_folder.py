"""RunFolder: ownership and --force, the config refusal, carried fields, strict JSON, stage stamps;
and the executor interface's progress events and stop flag."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.executors import Event, LocalExecutor, SerialExecutor, run_ordered
from conbots_cli.runtime.run_folder import FolderMessages, RunFolder, differences, identity


def compare(old, new):
    return differences(identity(old["config"], ("units",)), identity(new["config"], ("units",)))


def folder(root: Path) -> RunFolder:
    return RunFolder(root, "toy-run", ("data", "table.csv"), messages=FolderMessages(label="toy folder", kind="toy"), required=("config",))


def test_claim_resume_refuse_and_force(tmp_path: Path):
    run = folder(tmp_path / "run")
    written, previous = run.claim({"format": "toy-run", "config": {"seed": 0, "units": 2}, "created": "then", "x": float("nan")}, False, compare=compare)
    assert previous is None and json.loads(run.manifest_path.read_text())["x"] == "nan", "strict JSON"
    written, previous = run.claim({"format": "toy-run", "config": {"seed": 0, "units": 5}, "created": "now"}, False, compare=compare)
    assert previous is not None and written["created"] == "then", "scope fields extend a run; created is carried"
    with pytest.raises(ConbotsError, match=r"created with a different config \(field seed: 0 vs 1\); use --force"):
        run.claim({"format": "toy-run", "config": {"seed": 1, "units": 5}}, False, compare=compare)
    (run.root / "data").mkdir()
    (run.root / "notes.txt").write_text("mine")
    run.claim({"format": "toy-run", "config": {"seed": 1}}, True, compare=compare)
    assert not (run.root / "data").exists() and (run.root / "notes.txt").read_text() == "mine", "--force removes only what the run owns"
    other = folder(tmp_path / "other")
    other.root.mkdir()
    (other.root / "x").write_text("1")
    with pytest.raises(ConbotsError, match="toy folder .*: exists, is not empty and has no manifest.json"):
        other.claim({"format": "toy-run", "config": {}}, False, compare=compare)
    other.claim({"format": "toy-run", "config": {}}, False, compare=compare, only_owned_block=True)
    with pytest.raises(ConbotsError, match="holds a run; pass --resume"):
        other.claim({"format": "toy-run", "config": {}}, False, compare=compare, resume=False)
    run.manifest_path.write_text(json.dumps({"format": "another"}))
    with pytest.raises(ConbotsError, match="not a toy manifest"):
        run.read_manifest()
    with pytest.raises(ConbotsError, match="not a toy manifest"):
        with run.lock():
            pass  # the lock checks the folder's kind before the block writes anything
    assert not (run.root / ".lock").exists()
    with other.lock() as held:
        assert held is other and (other.root / ".lock").is_file()
    assert not (other.root / ".lock").exists()


def test_stage_stamps(tmp_path: Path):
    run = folder(tmp_path)
    output = tmp_path / "out.txt"
    output.write_text("a")
    run.write_stamp("one", {"format": "s/1", "complete": True, "key": "k", "outputs": {"out": run.file_entry(output)}})
    assert run.finished_stamp("one", "s/1", "k") is not None
    assert run.finished_stamp("one", "s/1", "other key") is None and run.read_stamp("one", "s/2") is None
    output.write_text("changed")
    assert run.finished_stamp("one", "s/1", "k") is None, "a changed output redoes the stage"


def reporting_square(value: int, report, should_stop) -> int:
    report(Event("unit_done", value, "connected", 1))
    if value == 3:
        raise ValueError("three")
    return value * value


def test_run_ordered_carries_events_in_task_order():
    events: list[Event] = []
    assert run_ordered(SerialExecutor(), reporting_square, [2, 1, 0], events.append) == [4, 1, 0]
    assert [event.learner for event in events] == [2, 1, 0]


@pytest.mark.slow
def test_local_executor_carries_events_and_stops_on_a_failure():
    events: list[Event] = []
    with LocalExecutor(workers=2) as executor:
        assert run_ordered(executor, reporting_square, [0, 1, 2, 4], events.append) == [0, 1, 4, 16]
        assert sorted(event.learner for event in events) == [0, 1, 2, 4], "events from worker processes"
        with pytest.raises(ValueError, match="three"):
            run_ordered(executor, reporting_square, [1, 3, 2], None)
