"""Errors that recognise the wrong kind of file and name a command that works; one-line usage errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conbots_cli.cli.app import main
from conbots_cli.runtime.file_kinds import identify, wrong_kind_hint

RECORDING_HEADER = "session,trial,time,teacher_x,teacher_y,learner_x,learner_y,target_x,target_y,modality\n"


@pytest.fixture
def files(tmp_path):
    recording = tmp_path / "pairs.csv"
    recording.write_text(RECORDING_HEADER + "s,1,0,30,30,30,30,31,31,LH\n")
    expert_dir = tmp_path / "expert"
    expert_dir.mkdir()
    expert = expert_dir / "expert_LH.npz"
    np.savez(expert, observations=np.zeros((2, 6)), actions=np.zeros((2, 2)), episode_starts=np.array([True, False]),
             modality=np.array("LH"))
    (expert_dir / "manifest.json").write_text(json.dumps({"kind": "conbots.record-import"}))
    teacher_out = tmp_path / "teacher_out"
    (teacher_out / "teacher").mkdir(parents=True)
    (teacher_out / "manifest.json").write_text(json.dumps({"format": "conbots.train-teacher"}))
    (teacher_out / "metrics.jsonl").write_text("")
    (teacher_out / "teacher" / "teacher.json").write_text("{}")
    repro = tmp_path / "repro"
    (repro / "run").mkdir(parents=True)
    (repro / "teacher").mkdir()
    (repro / "reproduce.json").write_text("{}")
    return {"recording": recording, "expert": expert, "expert-folder": expert_dir, "teacher-training": teacher_out,
            "teacher": teacher_out / "teacher", "reproduce": repro}


def test_identify(files):
    for kind, path in files.items():
        assert identify(path) == kind, kind
    assert identify(files["recording"].parent / "missing") is None


def test_hints_name_a_command_that_works(files):
    assert "conbots record-import" in wrong_kind_hint(files["recording"], "expert")
    assert f"--expert {files['expert-folder']}/expert_LH.npz" in wrong_kind_hint(files["expert-folder"], "expert")
    assert "conbots train-teacher --expert" in wrong_kind_hint(files["expert"], "teacher")
    assert f"--teacher {files['teacher-training']}/teacher" in wrong_kind_hint(files["teacher-training"], "teacher")
    assert f"conbots report {files['reproduce']}/run" in wrong_kind_hint(files["reproduce"], "learner-run")
    assert wrong_kind_hint(files["expert"], "expert") == ""


def _error(capsys, argv):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and not err.startswith("\n"), err
    return err


def test_recording_as_expert(capsys, files, tmp_path):
    err = _error(capsys, ["train-teacher", "--expert", str(files["recording"]), "--out", str(tmp_path / "t")])
    assert "is a recording" in err and "--recordings" in err and "allow_pickle" not in err


def test_expert_as_teacher(capsys, files, tmp_path):
    err = _error(capsys, ["train-learner", "--teacher", str(files["expert"]), "--out", str(tmp_path / "r")])
    assert "is an expert dataset" in err and "conbots train-teacher --expert" in err and "nothing found" not in err


def test_teacher_folder_as_run(capsys, files):
    for command in ("report", "evaluate"):
        err = _error(capsys, [command, str(files["teacher-training"])])
        assert "train-teacher folder" in err and "conbots train-learner --teacher" in err
        assert f"conbots evaluate {files['teacher-training']} " not in err


def test_usage_errors_are_one_line_and_repeat_the_value(capsys, tmp_path):
    err = _error(capsys, ["train-learner", "--learners", "three", "--out", str(tmp_path / "r")])
    assert err.startswith("error: --learners 'three': ") and "(see " in err and "train-learner -h)" in err
    err = _error(capsys, ["evaluate"])
    assert "Missing argument 'RUN'" in err
