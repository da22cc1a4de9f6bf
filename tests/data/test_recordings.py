"""Recording format, validation, resampling, board mapping, expert transitions and the expert
dataset files (all on hand-made data; no archive needed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conbots_cli.board import physics
from conbots_cli.cli import main
from conbots_cli.errors import ConbotsError
from conbots_cli.data.expert import ExpertDataset, card_path, load_expert_dataset, save_expert_dataset
from conbots_cli.data.board_mapping import Calibration, expert_transitions, to_board
from conbots_cli.data.import_writer import import_recording
from conbots_cli.data.recording_format import read_recording, write_recording
from conbots_cli.data.trials import resample, split_trials

HEADER = "session,trial,time,teacher_x,teacher_y,learner_x,learner_y,target_x,target_y,modality,teacher_subject,learner_subject"


def trial_rows(session: str = "s1", trial: int = 1, n: int = 12, modality: str = "HH", t0: float = 0.0) -> list[str]:
    """``n`` CSV rows of a straight-line trial (teacher moving +1 in x per second)."""
    rows = []
    for k in range(n):
        t = t0 + k * 0.5
        rows.append(f"{session},{trial},{t},{20 + k * 0.5},30,{19 + k * 0.5},31,{21 + k * 0.5},30,{modality},A,B")
    return rows


def write_csv(path: Path, rows: list[str], header: str = HEADER) -> Path:
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    return path


def import_error(path: Path) -> str:
    with pytest.raises(ConbotsError) as info:
        split_trials(read_recording(path))
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    return message


# ------------------------------------------------------------------------------------------
# validation


def test_missing_column_is_named(tmp_path: Path) -> None:
    header = HEADER.replace(",target_y", "")
    rows = [",".join(r.split(",")[:8] + r.split(",")[9:]) for r in trial_rows()]
    message = import_error(write_csv(tmp_path / "r.csv", rows, header))
    assert "missing column 'target_y'" in message


def test_nan_names_column_row_session_and_trial(tmp_path: Path) -> None:
    rows = trial_rows() + trial_rows(trial=2)
    parts = rows[14].split(",")
    parts[5] = "nan"  # learner_x of the 15th row (trial 2, third sample)
    rows[14] = ",".join(parts)
    message = import_error(write_csv(tmp_path / "r.csv", rows))
    assert "column 'learner_x'" in message
    assert "row 15" in message and "session 's1', trial 2" in message


def test_empty_cell_is_refused(tmp_path: Path) -> None:
    rows = trial_rows()
    parts = rows[3].split(",")
    parts[3] = ""
    rows[3] = ",".join(parts)
    message = import_error(write_csv(tmp_path / "r.csv", rows))
    assert "column 'teacher_x'" in message and "empty" in message and "row 4" in message


def test_unknown_modality(tmp_path: Path) -> None:
    rows = trial_rows() + trial_rows(trial=2, modality="XY")
    message = import_error(write_csv(tmp_path / "r.csv", rows))
    assert "unknown value 'XY'" in message and "row 13" in message and "HH, LL, HL" in message


def test_modality_is_case_insensitive(tmp_path: Path) -> None:
    trials = split_trials(read_recording(write_csv(tmp_path / "r.csv", trial_rows(modality="lh"))))
    assert trials[0].modality == "LH"


def test_modality_changing_within_a_trial(tmp_path: Path) -> None:
    rows = trial_rows()
    rows[5] = rows[5].replace(",HH,", ",LL,")
    message = import_error(write_csv(tmp_path / "r.csv", rows))
    assert "'modality'" in message and "changes within the trial" in message and "row 6" in message


def test_non_increasing_time(tmp_path: Path) -> None:
    rows = trial_rows()
    parts = rows[7].split(",")
    parts[2] = "3.0"  # row 7 has time 3.0 already (k = 6), so row 8 repeats it
    rows[7] = ",".join(parts)
    message = import_error(write_csv(tmp_path / "r.csv", rows))
    assert "column 'time'" in message and "row 8" in message and "increasing" in message


def test_too_short_trial(tmp_path: Path) -> None:
    rows = trial_rows() + trial_rows(session="s2", trial=4, n=6)
    message = import_error(write_csv(tmp_path / "r.csv", rows))
    assert "session 's2', trial 4" in message and "6 samples" in message and "at least 10" in message


def test_same_subject_in_both_roles(tmp_path: Path) -> None:
    rows = [r.replace(",A,B", ",A,A") for r in trial_rows()]
    message = import_error(write_csv(tmp_path / "r.csv", rows))
    assert "both 'A'" in message


def test_unparsable_number(tmp_path: Path) -> None:
    rows = trial_rows()
    rows[2] = rows[2].replace("s1,1,", "s1,one,", 1)
    with pytest.raises(ConbotsError, match="column .trial.: .*int64.*one"):
        read_recording(write_csv(tmp_path / "r.csv", rows))


def test_trials_are_split_by_session_and_trial_in_file_order(tmp_path: Path) -> None:
    rows = trial_rows("b", 2) + trial_rows("a", 2, modality="LL") + trial_rows("b", 1, modality="HL")
    trials = split_trials(read_recording(write_csv(tmp_path / "r.csv", rows)))
    assert [(t.session, t.trial, t.modality) for t in trials] == [("b", 2, "HH"), ("a", 2, "LL"), ("b", 1, "HL")]
    assert trials[1].rows.tolist() == list(range(12, 24))
    assert trials[0].teacher_subject == "A" and trials[0].learner_subject == "B"


# ------------------------------------------------------------------------------------------
# resampling, board mapping, transitions


def test_resample_linear_signal_exactly() -> None:
    time = np.array([0.0, 0.3, 1.1, 2.0, 3.0])
    values = np.stack([2.0 * time + 1.0, -time], axis=1)
    grid, out = resample(time, values, 251)
    assert grid.shape == (251,) and out.shape == (251, 2)
    assert grid[0] == 0.0 and grid[-1] == 3.0
    np.testing.assert_allclose(np.diff(grid), 3.0 / 250)
    np.testing.assert_allclose(out[:, 0], 2.0 * grid + 1.0)
    np.testing.assert_allclose(out[:, 1], -grid)


def test_resample_interpolates_between_samples() -> None:
    time = np.array([0.0, 1.0, 4.0])
    values = np.array([[0.0], [10.0], [40.0]])
    grid, out = resample(time, values, 5)  # 0, 1, 2, 3, 4
    np.testing.assert_allclose(out[:, 0], [0.0, 10.0, 20.0, 30.0, 40.0])


def test_calibration_ranges_map_workspace_onto_board(tmp_path: Path) -> None:
    sidecar = tmp_path / "cal.toml"
    sidecar.write_text('[calibration]\nworkspace_x = [-0.3, 0.3]\nworkspace_y = [0.3, -0.3]\nunits = "m"\n')
    cal = Calibration.from_file(sidecar)
    points = np.array([[-0.3, 0.3], [0.0, 0.0], [0.3, -0.3], [0.15, 0.15]])
    np.testing.assert_allclose(cal.apply(points), [[0, 0], [30, 30], [60, 60], [45, 15]])
    assert cal.to_dict()["units"] == "m" and cal.to_dict()["identity"] is False


def test_calibration_scale_offset_and_errors(tmp_path: Path) -> None:
    cal = Calibration.from_mapping({"scale": [100, 50], "offset": [30, 10]})
    np.testing.assert_allclose(cal.apply(np.array([[0.1, 0.2]])), [[40.0, 20.0]])
    with pytest.raises(ConbotsError, match="not both"):
        Calibration.from_mapping({"scale": [1, 1], "workspace_x": [0, 1], "workspace_y": [0, 1]})
    with pytest.raises(ConbotsError, match="workspace_x"):
        Calibration.from_mapping({"workspace_x": [1, 1], "workspace_y": [0, 1]})
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"scael": [1, 1]}))
    with pytest.raises(ConbotsError, match="bad.json.*scael"):
        Calibration.from_file(bad)


def test_to_board_resamples_maps_clips_and_rounds(tmp_path: Path) -> None:
    rows = [
        f"s,1,{k * 0.1},{k * 0.1 - 0.5},0.01,0.0,{0.123456 * (k % 2)},0.6,-0.6,HH,A,B" for k in range(11)
    ]
    trial = split_trials(read_recording(write_csv(tmp_path / "r.csv", rows)))[0]
    board = to_board(trial, Calibration.from_mapping({"scale": [60, 60], "offset": [30, 30]}), steps=20, decimals=2)
    assert board.teacher.shape == (21, 2) and board.time.shape == (21,)
    # teacher x runs from -0.5 → 0.5 workspace, i.e. 0 → 60 board: clipped to [3, 57]
    assert board.teacher[:, 0].min() == physics.AGENT_LOW and board.teacher[:, 0].max() == physics.AGENT_HIGH
    np.testing.assert_allclose(board.teacher[10, 0], 30.0)
    np.testing.assert_allclose(board.teacher[:, 1], 30.6)
    # the target (66, -6) is clipped to the target range
    np.testing.assert_allclose(board.target, np.tile([physics.TARGET_HIGH, physics.TARGET_LOW], (21, 1)))
    assert np.all(np.round(board.learner, 2) == board.learner)


def test_expert_transitions_of_a_hand_made_trial() -> None:
    teacher = np.array([[30.0, 30.0], [31.0, 30.5], [31.5, 32.0], [31.5, 32.0]])
    learner = np.array([[30.0, 30.0], [30.5, 30.0], [31.0, 31.0], [31.2, 31.5]])
    target = np.array([[31.0, 30.0], [32.0, 31.0], [32.0, 33.0], [31.0, 33.0]])
    obs, act = expert_transitions(teacher, learner, target, decimals=2)
    assert obs.shape == (3, 6) and act.shape == (3, 2)
    np.testing.assert_allclose(obs[1], np.array([31.0, 30.5, 30.5, 30.0, 32.0, 31.0]) / 60)
    np.testing.assert_allclose(act, [[1.0, 0.5], [0.5, 1.5], [0.0, 0.0]])
    assert not np.signbit(act).any()


def test_import_writes_datasets_and_manifest(tmp_path: Path) -> None:
    rows = trial_rows("s1", 1) + trial_rows("s1", 2, modality="LL") + trial_rows("s2", 1)
    source = write_csv(tmp_path / "rec.csv", rows)
    result = import_recording(source, tmp_path / "out", steps=10, command={"name": "test"})
    manifest = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert manifest["trajectories_per_modality"] == {"HH": 2, "LL": 1}
    assert manifest["transitions"] == 30 and manifest["synthetic"] is False
    assert manifest["source"]["trials"] == 3 and manifest["source"]["sessions"] == 2
    assert len(manifest["source"]["sha256"]) == 64
    assert manifest["resampling"]["steps"] == 10 and manifest["calibration"]["identity"] is True
    hh = load_expert_dataset(tmp_path / "out" / "expert_HH.npz")
    assert hh.n_trajectories == 2 and hh.n_transitions == 20
    assert hh.episode_starts.tolist() == [True] + [False] * 9 + [True] + [False] * 9
    # the straight-line teacher moves 5.5 units over 10 steps: 0.55 per step
    np.testing.assert_allclose(hh.actions, np.tile([0.55, 0.0], (20, 1)))
    np.testing.assert_allclose(hh.observations[0] * 60, [20, 30, 19, 31, 21, 30])
    assert manifest["datasets"]["HH"]["summary"] == pytest.approx(hh.summary())
    assert hh.metadata["trajectories"][1]["session"] == "s2"
    assert result.datasets["LL"].n_transitions == 10


def test_reimport_removes_stale_datasets(tmp_path: Path) -> None:
    both = write_csv(tmp_path / "both.csv", trial_rows() + trial_rows(trial=2, modality="LL"))
    import_recording(both, tmp_path / "out")
    assert (tmp_path / "out" / "expert_LL.npz").is_file()
    import_recording(write_csv(tmp_path / "hh.csv", trial_rows()), tmp_path / "out")
    assert not (tmp_path / "out" / "expert_LL.npz").exists() and not (tmp_path / "out" / "expert_LL.json").exists()
    assert (tmp_path / "out" / "expert_HH.npz").is_file()
    assert json.loads((tmp_path / "out" / "manifest.json").read_text())["trajectories_per_modality"] == {"HH": 1}


def test_drop_still_removes_zero_actions(tmp_path: Path) -> None:
    rows = [f"s,1,{k},{30 + (k // 2)},30,30,30,31,30,HH,A,B" for k in range(12)]  # moves every other step
    result = import_recording(write_csv(tmp_path / "r.csv", rows), tmp_path / "o", steps=11, decimals=0, drop_still=True)
    dataset = result.datasets["HH"]
    assert dataset.n_transitions == 5 and np.all(np.linalg.norm(dataset.actions, axis=1) > 0)
    np.testing.assert_allclose(dataset.actions, np.tile([1.0, 0.0], (5, 1)))


def test_csv_and_parquet_import_to_the_same_datasets(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    n = 40
    columns = {
        "session": np.array(["p1"] * 20 + ["p2"] * 20, dtype=object),
        "trial": np.array([1] * 20 + [7] * 20),
        "time": np.concatenate([np.cumsum(rng.uniform(0.05, 0.2, 20))] * 2),
        **{name: rng.uniform(5, 55, n) for name in ("teacher_x", "teacher_y", "learner_x", "learner_y", "target_x", "target_y")},
        "teacher_phi": rng.normal(size=n),
        "modality": np.array(["HL"] * 20 + ["LH"] * 20, dtype=object),
        "teacher_subject": np.array(["S1"] * 20 + ["S2"] * 20, dtype=object),
        "learner_subject": np.array(["S2"] * 20 + ["S1"] * 20, dtype=object),
    }
    write_recording(tmp_path / "r.csv", columns)
    write_recording(tmp_path / "r.parquet", columns)
    a = import_recording(tmp_path / "r.csv", tmp_path / "a").datasets
    b = import_recording(tmp_path / "r.parquet", tmp_path / "b").datasets
    assert sorted(a) == sorted(b) == ["HL", "LH"]
    for modality in a:
        np.testing.assert_array_equal(a[modality].observations, b[modality].observations)
        np.testing.assert_array_equal(a[modality].actions, b[modality].actions)
        np.testing.assert_array_equal(a[modality].episode_starts, b[modality].episode_starts)
    table = read_recording(tmp_path / "r.parquet")
    assert "teacher_phi" in table.columns and table.n_rows == n


# ------------------------------------------------------------------------------------------
# expert dataset files


def small_dataset() -> ExpertDataset:
    rng = np.random.default_rng(0)
    starts = np.zeros(7, dtype=bool)
    starts[[0, 4]] = True
    return ExpertDataset(rng.uniform(0, 1, (7, 6)), rng.integers(-2, 3, (7, 2)), starts, "lh", "test")


def test_expert_dataset_round_trip(tmp_path: Path) -> None:
    dataset = small_dataset()
    card = save_expert_dataset(dataset, tmp_path / "e.npz")
    assert card == card_path(tmp_path / "e.npz") == tmp_path / "e.json"
    loaded = load_expert_dataset(tmp_path / "e.npz")
    np.testing.assert_array_equal(loaded.observations, dataset.observations)
    np.testing.assert_array_equal(loaded.actions, dataset.actions)
    assert loaded.modality == "LH" and loaded.source == "test" and loaded.n_trajectories == 2
    assert [len(o) for o, _ in loaded.trajectories()] == [4, 3]
    info = json.loads(card.read_text())
    assert info["summary"]["trajectories"] == 2 and info["format"] == "conbots.expert-dataset"


def test_expert_summary_numbers() -> None:
    obs = np.zeros((3, 6))
    obs[:, 0:2] = np.array([[30, 30], [33, 34], [33, 34]]) / 60  # teacher
    obs[:, 4:6] = np.array([[30, 31], [33, 34], [36, 38]]) / 60  # target
    dataset = ExpertDataset(obs, np.array([[3.0, 4.0], [0.0, 0.0], [0.0, 1.0]]), np.array([True, False, False]), "HH", "x")
    s = dataset.summary()
    assert s["teacher_target_distance_mean"] == pytest.approx((1 + 0 + 5) / 3)
    assert s["action_magnitude_mean"] == pytest.approx(2.0) and s["action_magnitude_max"] == 5.0
    assert s["action_change_mean"] == pytest.approx((5.0 + 1.0) / 2)


def test_expert_dataset_validation(tmp_path: Path) -> None:
    with pytest.raises(ConbotsError, match=r"actions has shape \(3, 3\)"):
        ExpertDataset(np.zeros((3, 6)), np.zeros((3, 3)), np.array([True, False, False]), "HH", "x")
    with pytest.raises(ConbotsError, match="episode_starts\\[0\\]"):
        ExpertDataset(np.zeros((2, 6)), np.zeros((2, 2)), np.array([False, True]), "HH", "x")
    np.savez(tmp_path / "bad.npz", observations=np.zeros((4, 5)), actions=np.zeros((4, 2)),
             episode_starts=np.ones(4, dtype=bool), modality=np.array("HH"))
    with pytest.raises(ConbotsError, match=r"bad.npz: observations has shape \(4, 5\)"):
        load_expert_dataset(tmp_path / "bad.npz")
    np.savez(tmp_path / "obj.npz", observations=np.array([{"a": 1}], dtype=object), actions=np.zeros((1, 2)),
             episode_starts=np.ones(1, dtype=bool), modality=np.array("HH"))
    with pytest.raises(ConbotsError, match="obj.npz"):
        load_expert_dataset(tmp_path / "obj.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ConbotsError, match="junk.npz"):
        load_expert_dataset(tmp_path / "junk.npz")


# ------------------------------------------------------------------------------------------
# CLI


def test_cli_bad_input_exits_2_without_traceback(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rows = trial_rows() + trial_rows(trial=2, modality="QQ")
    source = write_csv(tmp_path / "r.csv", rows)
    assert main(["record-import", str(source), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "unknown value 'QQ'" in err and "Traceback" not in err
    assert not (tmp_path / "o" / "manifest.json").exists()
    assert main(["record-import", str(tmp_path / "absent.csv"), "--out", str(tmp_path / "o")]) == 2
    assert "not found" in capsys.readouterr().err


def test_cli_import_with_calibration(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rows = [f"s,1,{k * 0.1},{k * 0.01},0,0,0,0.02,0,LH,A,B" for k in range(11)]
    source = write_csv(tmp_path / "r.csv", rows)
    sidecar = tmp_path / "cal.json"
    sidecar.write_text(json.dumps({"scale": [100, 100], "offset": [30, 30]}))
    code = main(["record-import", str(source), "--calibration", str(sidecar), "--steps", "10", "--out", str(tmp_path / "o")])
    assert code == 0, capsys.readouterr().err
    dataset = load_expert_dataset(tmp_path / "o" / "expert_LH.npz")
    np.testing.assert_allclose(dataset.actions, np.tile([1.0, 0.0], (10, 1)))
    np.testing.assert_allclose(dataset.observations[0] * 60, [30, 30, 30, 30, 32, 30])
    manifest = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert manifest["calibration"]["scale"] == [100.0, 100.0] and manifest["command"]["arguments"]["steps"] == 10
