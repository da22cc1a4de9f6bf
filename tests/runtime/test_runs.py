"""Run folders: config comparison, folder ownership, running jobs (the work list: tests/learners/test_chains.py)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conbots_cli.runtime import runs
from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.runs import Event, RunLayout


def test_flatten_and_differences_ignore_scope_and_teacher_spec():
    old = {"env": {"noise": {"kind": "normal", "level": 16.0}}, "learners": 10, "units": 7, "conditions": ["connected"], "teacher": "/a.zip", "seed": 0}
    new = {"env": {"noise": {"kind": "normal", "level": 8.0}}, "learners": 3, "units": 10, "conditions": ["alone"], "teacher": "/b.zip", "seed": 1}
    assert runs.flatten(old)["env.noise.level"] == 16.0
    assert runs.config_differences(old, new) == [("env.noise.level", 16.0, 8.0), ("seed", 0, 1)]
    same_work = {**old, "learners": 3, "units": 10, "teacher": "/moved/a.zip"}
    assert runs.config_differences(old, same_work) == []
    assert runs.config_digest(old) == runs.config_digest(same_work) != runs.config_digest(new)


def manifest_for(config: dict, checksum: str = "oracle") -> dict:
    return {"format": runs.RUN_FORMAT, "format_version": 1, "created": "then", "config": config, "teacher": {"spec": config["teacher"], "checksum": checksum}}


def test_prepare_run_checks_ownership_and_config(tmp_path):
    layout = RunLayout(tmp_path / "run")
    config = {"teacher": "oracle", "seed": 0, "units": 2}
    runs.prepare_run(layout, manifest_for(config), force=False)
    assert json.loads(layout.manifest.read_text())["created"] == "then"
    resumed = runs.prepare_run(layout, {**manifest_for({**config, "units": 5}), "created": "now"}, force=False)
    assert resumed["created"] == "then" and json.loads(layout.manifest.read_text())["config"]["units"] == 5
    with pytest.raises(ConbotsError, match=r"was created with a different config \(field seed: 0 vs 1\); use --force"):
        runs.prepare_run(layout, manifest_for({**config, "seed": 1}), force=False)
    with pytest.raises(ConbotsError, match=r"field teacher: oracle \(checksum oracle\) vs /t.zip \(checksum abc\)"):
        runs.prepare_run(layout, manifest_for({**config, "teacher": "/t.zip"}, "abc"), force=False)
    layout.snapshot_stem(0, "connected", 0).parent.mkdir(parents=True)
    layout.snapshot_stem(0, "connected", 0).with_suffix(".json").write_text("{}")
    (layout.root / "mine.txt").write_text("kept")
    runs.prepare_run(layout, manifest_for({**config, "seed": 1}), force=True)
    assert not layout.learners_dir.exists() and (layout.root / "mine.txt").read_text() == "kept"
    other = RunLayout(tmp_path / "other")
    other.root.mkdir()
    (other.root / "data.csv").write_text("1")
    with pytest.raises(ConbotsError, match="is not empty and has no manifest.json"):
        runs.prepare_run(other, manifest_for(config), force=False)
    layout.manifest.write_text("[1, 2")
    with pytest.raises(ConbotsError, match="manifest.json: not valid JSON"):
        runs.prepare_run(layout, manifest_for(config), force=False)


def _square(job: int, report, should_stop) -> int:
    report(Event("unit_done", job, "connected", 1))
    if job == 3:
        raise ConbotsError("job 3 failed")
    return job * job


def test_run_jobs_in_process_keeps_order_and_reports(tmp_path):
    events: list[Event] = []
    assert runs.run_jobs(_square, [0, 1, 2], workers=1, on_event=events.append) == [0, 1, 4]
    assert [event.learner for event in events] == [0, 1, 2]
    with pytest.raises(ConbotsError, match="job 3 failed"):
        runs.run_jobs(_square, [1, 3, 2], workers=1)
    with pytest.raises(ConbotsError, match="--workers 0"):
        runs.run_jobs(_square, [1], workers=0)


@pytest.mark.slow
def test_run_jobs_in_worker_processes_keeps_order_and_reraises():
    events: list[Event] = []
    assert runs.run_jobs(_square, [0, 1, 2, 4], workers=2, on_event=events.append) == [0, 1, 4, 16]
    assert sorted(event.learner for event in events) == [0, 1, 2, 4]
    with pytest.raises(ConbotsError, match="job 3 failed"):
        runs.run_jobs(_square, [1, 3, 2], workers=2)


def test_layout_names():
    layout = RunLayout(Path("/r"))
    assert layout.snapshot_stem(3, "alone", 7) == Path("/r/learners/learner-03/alone/unit-07")
    assert layout.part_path("fc", "none", 12, "connected", 0) == Path("/r/evaluations/fc-none/parts/learner-12/connected/unit-00.npz")
