"""Tests of the teachers (``conbots_cli.teachers``): oracle, MLP, archive and project formats."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conbots_cli.tasks.environments import learner_env
from conbots_cli.board import physics
from conbots_cli.tasks import fc_cursor
import conbots_cli.teachers as teachers
from conbots_cli.teachers.archive import ARCHIVE_PARAMETERS
from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.io import sha256_file
import fc_test_plugin
from reference_data import ARCHIVES

HH_ARCHIVE = ARCHIVES / "HH_teacher.zip"

needs_archives = pytest.mark.skipif(not HH_ARCHIVE.is_file(), reason=f"{HH_ARCHIVE} is absent")


@pytest.fixture
def test_task(monkeypatch):
    return fc_test_plugin.install(monkeypatch)


def _random_weights(seed: int = 0, dtype=np.float64) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {
        "w0": rng.normal(0, 0.8, (6, 64)).astype(dtype),
        "b0": rng.normal(0, 0.2, 64).astype(dtype),
        "w1": rng.normal(0, 0.2, (64, 64)).astype(dtype),
        "b1": rng.normal(0, 0.2, 64).astype(dtype),
        "w2": rng.normal(0, 1.0, (64, 2)).astype(dtype),
        "b2": rng.normal(0, 0.2, 2).astype(dtype),
        "logstd": rng.normal(0, 0.2, (1, 2)).astype(dtype),
    }


def _observations(n: int, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(3, 57, (n, 6)) / 60


def _npy(array: np.ndarray, allow_pickle: bool = False) -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, array, allow_pickle=allow_pickle)
    return buffer.getvalue()


def _write_archive(path: Path, members: dict[str, bytes], with_parameters: bool = True) -> Path:
    """A stable-baselines-like archive whose ``parameters`` member holds ``members``."""
    inner = io.BytesIO()
    with zipfile.ZipFile(inner, "w") as parameters:
        for name, raw in members.items():
            parameters.writestr(name, raw)
    with zipfile.ZipFile(path, "w") as archive:
        if with_parameters:
            archive.writestr("parameters", inner.getvalue())
        archive.writestr("data", json.dumps({"gamma": 0.99, "policy": {":serialized:": "xx"}}))
    return path


def _archive_members(weights: dict[str, np.ndarray]) -> dict[str, bytes]:
    return {f"{ARCHIVE_PARAMETERS[key]}.npy": _npy(value) for key, value in weights.items()}


# ---------------------------------------------------------------------------------------------
# oracle and the protocol


def test_oracle_moves_toward_the_true_target_clipped():
    oracle = teachers.OracleTeacher()
    positions = np.array(
        [
            [30, 30, 30, 30, 31, 30],  # one unit right
            [10, 10, 45, 45, 50, 5],  # far: clipped to (2, −2); the learner is irrelevant
            [20.5, 40, 3, 3, 19.75, 41.25],  # small move
            [56, 4, 30, 30, 4, 56],  # corner to corner
        ],
        dtype=np.float64,
    )
    observations = (positions / 60).astype(np.float32)  # as the environments provide them
    actions = oracle.act(observations)
    np.testing.assert_array_equal(actions, [[1.0, 0.0], [2.0, -2.0], [-0.75, 1.25], [-2.0, 2.0]])
    np.testing.assert_array_equal(oracle(observations[2]), [-0.75, 1.25])
    assert oracle(observations[2]).shape == (2,)
    assert oracle(observations).shape == (4, 2)


def test_protocol_rejects_bad_observation_shapes():
    with pytest.raises(ValueError, match=r"\(5,\)"):
        teachers.OracleTeacher()(np.zeros(5))
    with pytest.raises(ValueError, match=r"\(2, 7\)"):
        teachers.OracleTeacher().act(np.zeros((2, 7)))


def test_as_batch_teacher_wraps_callables_and_clips():
    wrapped = teachers.as_batch_teacher(lambda observation: [observation[0] * 100, -5.0])
    assert isinstance(wrapped, teachers.BatchTeacher)
    actions = wrapped.act(np.array([[0.01, 0, 0, 0, 0, 0], [0.5, 0, 0, 0, 0, 0]]))
    np.testing.assert_allclose(actions, [[1.0, -2.0], [2.0, -2.0]])
    np.testing.assert_allclose(wrapped(np.array([0.01, 0, 0, 0, 0, 0])), [1.0, -2.0])
    oracle = teachers.OracleTeacher()
    assert teachers.as_batch_teacher(oracle) is oracle
    with pytest.raises(ValueError, match="expected 2 numbers"):
        teachers.as_batch_teacher(lambda observation: [1.0, 2.0, 3.0]).act(np.zeros((1, 6)))
    with pytest.raises(ValueError, match="callable"):
        teachers.as_batch_teacher(3)


# ---------------------------------------------------------------------------------------------
# MLP


def test_mlp_forward_matches_torch_sequential():
    torch = pytest.importorskip("torch")
    weights = _random_weights()
    teacher = teachers.MlpTeacher(**weights)
    network = torch.nn.Sequential(
        torch.nn.Linear(6, 64), torch.nn.Tanh(), torch.nn.Linear(64, 64), torch.nn.Tanh(), torch.nn.Linear(64, 2)
    ).double()
    with torch.no_grad():
        for index, (w, b) in zip((0, 2, 4), (("w0", "b0"), ("w1", "b1"), ("w2", "b2"))):
            network[index].weight.copy_(torch.from_numpy(weights[w].T))
            network[index].bias.copy_(torch.from_numpy(weights[b]))
        observations = _observations(200)
        expected = network(torch.from_numpy(observations)).numpy()
    mean = teacher.mean(observations)
    np.testing.assert_allclose(mean, expected, atol=1e-6)
    assert np.abs(mean).max() > 2  # the clip below is exercised
    np.testing.assert_allclose(teacher.act(observations), np.clip(expected, -2, 2), atol=1e-6)
    # the safetensors names load straight into torch.nn.Linear layers (weight is (out, in))
    state = teacher.state_dict()
    mapping = {"pi_fc0": "0", "pi_fc1": "2", "pi": "4"}
    fresh = torch.nn.Sequential(
        torch.nn.Linear(6, 64), torch.nn.Tanh(), torch.nn.Linear(64, 64), torch.nn.Tanh(), torch.nn.Linear(64, 2)
    ).double()
    fresh.load_state_dict(
        {f"{mapping[key.split('.')[0]]}.{key.split('.')[1]}": torch.from_numpy(value) for key, value in state.items() if not key.endswith("logstd")}
    )
    with torch.no_grad():
        np.testing.assert_allclose(fresh(torch.from_numpy(observations)).numpy(), mean, atol=1e-6)


def test_mlp_rejects_wrong_shapes_and_nan():
    weights = _random_weights()
    with pytest.raises(ValueError, match="w1"):
        teachers.MlpTeacher(**{**weights, "w1": np.zeros((32, 64))})
    with pytest.raises(ValueError, match="b2"):
        teachers.MlpTeacher(**{**weights, "b2": np.zeros(3)})
    with pytest.raises(ValueError, match="w0"):
        teachers.MlpTeacher(**{**weights, "w0": np.zeros((5, 64))})
    with pytest.raises(ValueError, match="NaN"):
        teachers.MlpTeacher(**{**weights, "b0": np.full(64, np.nan)})


# ---------------------------------------------------------------------------------------------
# published archives


@needs_archives
@pytest.mark.archives
def test_hh_archive_loads_deterministically_with_actions_in_the_box():
    teacher = teachers.load_archive_teacher(HH_ARCHIVE)
    assert teacher.hidden_sizes == (64, 64)
    assert teacher.parameters["w0"].shape == (6, 64) and teacher.parameters["w0"].dtype == np.float32
    assert teacher.logstd.shape == (1, 2)
    observations = _observations(500)
    actions = teacher.act(observations)
    assert actions.shape == (500, 2)
    assert actions.min() >= -2 and actions.max() <= 2
    assert np.abs(teacher.mean(observations)).max() > 2  # the network's raw means do leave the box
    np.testing.assert_array_equal(actions, teacher.act(observations))
    np.testing.assert_array_equal(actions, teachers.load_archive_teacher(HH_ARCHIVE).act(observations))
    card = teacher.card
    assert card["modality"] == "HH" and card["stiffness"] == [1.8, 1.8]
    assert card["source"] == f"archive:HH_teacher.zip sha256:{sha256_file(HH_ARCHIVE)}"
    assert card["hyperparameters"]["gamma"] == 0.99 and card["hyperparameters"]["g_step"] == 3
    assert "expert_dataset" not in card["hyperparameters"]
    assert len(card["data_checksum"]) == 64


@needs_archives
@pytest.mark.archives
def test_hh_teacher_keeps_itself_near_the_fc_target(test_task):
    """The HH teacher attached to the learner env (HH springs) for one 250-step FC episode, with the
    heuristic learner that it was trained beside: the teacher stays within a few units."""
    teacher = teachers.load_archive_teacher(HH_ARCHIVE)
    env = learner_env(task=test_task, modality="HH", teacher=teacher)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    distances, truncated = [], False
    while not truncated:
        action = physics.heuristic_learner_action(env.state.seen_target, env.state.learner, rng)[0]
        _, _, _, truncated, info = env.step(action.astype(np.float32))
        distances.append(np.linalg.norm(info["teacher"] - info["target"]))
    mean_distance = float(np.mean(distances))
    print(f"HH teacher: mean distance teacher→target over {len(distances)} FC steps = {mean_distance:.2f}")
    assert len(distances) == fc_cursor.FC_EPISODE_STEPS
    assert mean_distance < 4.0
    # a motionless teacher at the centre would be much further away on average
    assert mean_distance < 0.5 * float(np.mean(np.linalg.norm(env.episode[1:] - 30.0, axis=1)))


@needs_archives
@pytest.mark.archives
def test_archive_through_resolve_and_checksum():
    teacher = teachers.resolve_teacher(str(HH_ARCHIVE))
    assert isinstance(teacher, teachers.MlpTeacher)
    assert teachers.teacher_checksum(str(HH_ARCHIVE)) == sha256_file(HH_ARCHIVE)


def test_synthetic_archive_loads_exactly(tmp_path):
    weights = _random_weights(dtype=np.float32)
    members = _archive_members(weights)
    members["model/vf/w:0.npy"] = _npy(np.zeros((64, 1), np.float32))  # leftovers are ignored
    path = _write_archive(tmp_path / "LH_teacher.zip", members)
    teacher = teachers.load_archive_teacher(path)
    for key, value in weights.items():
        np.testing.assert_array_equal(teacher.parameters[key], value)
    assert teacher.card["modality"] == "LH" and teacher.card["stiffness"] == [0.6, 1.8]
    assert teacher.card["hyperparameters"] == {"gamma": 0.99}


# ---------------------------------------------------------------------------------------------
# corrupt or missing archives


def test_archive_errors_name_the_file_and_the_problem(tmp_path):
    with pytest.raises(ConbotsError, match="not found"):
        teachers.load_archive_teacher(tmp_path / "absent.zip")
    text = tmp_path / "text.zip"
    text.write_text("not a zip")
    with pytest.raises(ConbotsError, match=r"text\.zip: not a zip archive"):
        teachers.load_archive_teacher(text)
    weights = _random_weights(dtype=np.float32)
    no_parameters = _write_archive(tmp_path / "empty.zip", {}, with_parameters=False)
    with pytest.raises(ConbotsError, match="no 'parameters' member"):
        teachers.load_archive_teacher(no_parameters)
    members = _archive_members(weights)
    del members["model/pi/b:0.npy"]
    with pytest.raises(ConbotsError, match=r"missing model/pi/b:0\.npy"):
        teachers.load_archive_teacher(_write_archive(tmp_path / "missing.zip", members))
    members = _archive_members({**weights, "w1": np.zeros((64, 32), np.float32)})
    with pytest.raises(ConbotsError, match=r"model/pi_fc1/w:0\.npy has shape \(64, 32\), expected \(64, 64\)"):
        teachers.load_archive_teacher(_write_archive(tmp_path / "shapes.zip", members))
    members = _archive_members(weights)
    members["model/pi/b:0.npy"] = _npy(np.array([object(), object()], dtype=object), allow_pickle=True)
    with pytest.raises(ConbotsError, match="not a plain .npy array"):
        teachers.load_archive_teacher(_write_archive(tmp_path / "pickled.zip", members))
    bad_inner = tmp_path / "inner.zip"
    with zipfile.ZipFile(bad_inner, "w") as archive:
        archive.writestr("parameters", b"garbage")
    with pytest.raises(ConbotsError, match="not a zip of .npy files"):
        teachers.load_archive_teacher(bad_inner)


# ---------------------------------------------------------------------------------------------
# the project's format


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_save_load_round_trip_is_exact(tmp_path, dtype):
    teacher = teachers.MlpTeacher(**_random_weights(dtype=dtype))
    card = {"modality": "LH", "stiffness": [0.6, 1.8], "source": "gail", "data_checksum": "ab" * 32,
            "hyperparameters": {"g_step": np.int64(3)}, "metrics": {"loss": np.float32(0.5)}, "snapshot": 4,
            "note": "extra keys are kept"}
    directory = teachers.save_teacher(teacher, tmp_path / "teacher-lh", card)
    assert sorted(p.name for p in directory.iterdir()) == ["teacher.json", "teacher.safetensors"]
    observations = _observations(50)
    for spec in (directory, directory / "teacher.json", directory / "teacher.safetensors", directory / "teacher"):
        loaded = teachers.load_teacher(spec)
        np.testing.assert_array_equal(loaded.act(observations), teacher.act(observations))
        for key, value in teacher.parameters.items():
            assert loaded.parameters[key].dtype == value.dtype
            np.testing.assert_array_equal(loaded.parameters[key], value)
    written = json.loads((directory / "teacher.json").read_text())
    assert written["format"] == "conbots-teacher" and written["format_version"] == 1 and written["kind"] == "mlp"
    assert written["modality"] == "LH" and written["snapshot"] == 4 and written["note"] == "extra keys are kept"
    assert written["hyperparameters"] == {"g_step": 3} and written["metrics"] == {"loss": 0.5}
    assert written["weights"]["sha256"] == sha256_file(directory / "teacher.safetensors")
    assert written["weights"]["layers"] == [6, 64, 64, 2]
    assert written["created"].endswith("+00:00")
    assert loaded.card["source"] == "gail"
    resolved = teachers.resolve_teacher(str(directory))
    np.testing.assert_array_equal(resolved.act(observations), teacher.act(observations))


def test_saving_again_replaces_and_changes_the_checksum(tmp_path):
    directory = tmp_path / "t"
    teachers.save_teacher(teachers.MlpTeacher(**_random_weights(0)), directory, {"created": "2024-01-01T00:00:00+00:00"})
    first = teachers.teacher_checksum(str(directory))
    assert first == teachers.teacher_checksum(str(directory / "teacher.json"))
    teachers.save_teacher(teachers.MlpTeacher(**_random_weights(1)), directory, {"created": "2024-01-01T00:00:00+00:00"})
    assert teachers.teacher_checksum(str(directory)) != first
    assert sorted(p.name for p in directory.iterdir()) == ["teacher.json", "teacher.safetensors"]  # no temp files
    np.testing.assert_array_equal(teachers.load_teacher(directory).parameters["w0"], _random_weights(1)["w0"])


@needs_archives
@pytest.mark.archives
def test_archive_teacher_converts_to_the_project_format(tmp_path):
    archive_teacher = teachers.load_archive_teacher(HH_ARCHIVE)
    directory = teachers.save_teacher(archive_teacher, tmp_path / "hh")
    loaded = teachers.load_teacher(directory)
    observations = _observations(100)
    np.testing.assert_array_equal(loaded.act(observations), archive_teacher.act(observations))
    assert loaded.card["source"] == archive_teacher.card["source"]
    assert loaded.card["modality"] == "HH"


def test_project_format_errors(tmp_path):
    with pytest.raises(ConbotsError, match="no card"):
        teachers.load_teacher(tmp_path / "absent")
    directory = teachers.save_teacher(teachers.MlpTeacher(**_random_weights()), tmp_path / "t", {})
    card_path, weights_path = directory / "teacher.json", directory / "teacher.safetensors"
    card = json.loads(card_path.read_text())

    # weights changed behind the card's back
    original = weights_path.read_bytes()
    weights_path.write_bytes(original[:-8] + b"\x00" * 8)
    with pytest.raises(ConbotsError, match="does not match the card"):
        teachers.load_teacher(directory)
    # corrupt weights whose checksum the card agrees with
    weights_path.write_bytes(b"\x00garbage")
    card_path.write_text(json.dumps({**card, "weights": {**card["weights"], "sha256": sha256_file(weights_path)}}))
    with pytest.raises(ConbotsError, match="not a readable safetensors"):
        teachers.load_teacher(directory)
    weights_path.write_bytes(original)
    # weights with a tensor missing
    from safetensors.numpy import save_file

    state = teachers.MlpTeacher(**_random_weights()).state_dict()
    del state["pi.bias"]
    save_file(state, str(weights_path))
    card_path.write_text(json.dumps({**card, "weights": {**card["weights"], "sha256": sha256_file(weights_path)}}))
    with pytest.raises(ConbotsError, match="'pi.bias' is missing"):
        teachers.load_teacher(directory)
    weights_path.write_bytes(original)
    card_path.write_text(json.dumps(card))
    teachers.load_teacher(directory)  # restored: loads again
    # broken cards
    card_path.write_text("{not json")
    with pytest.raises(ConbotsError, match="not valid JSON"):
        teachers.load_teacher(directory)
    card_path.write_text(json.dumps({**card, "format": "something-else"}))
    with pytest.raises(ConbotsError, match="'format'"):
        teachers.load_teacher(directory)
    card_path.write_text(json.dumps({**card, "format_version": 99}))
    with pytest.raises(ConbotsError, match="format_version 99"):
        teachers.load_teacher(directory)
    card_path.write_text(json.dumps({**card, "kind": "transformer"}))
    with pytest.raises(ConbotsError, match="kind 'transformer'"):
        teachers.load_teacher(directory)
    card_path.write_text(json.dumps(card))
    weights_path.unlink()
    with pytest.raises(ConbotsError, match="weights file .* not found"):
        teachers.load_teacher(directory)


def test_resolve_teacher_specs(tmp_path):
    assert isinstance(teachers.resolve_teacher("oracle"), teachers.OracleTeacher)
    assert isinstance(teachers.resolve_teacher("ORACLE"), teachers.OracleTeacher)
    assert teachers.teacher_checksum("oracle") == "oracle"
    with pytest.raises(ConbotsError, match="'nonsense'"):
        teachers.resolve_teacher("nonsense")
    with pytest.raises(ConbotsError, match="'nonsense'"):
        teachers.teacher_checksum("nonsense")
    with pytest.raises(ConbotsError, match="not found"):
        teachers.resolve_teacher(str(tmp_path / "missing.zip"))
    with pytest.raises(ConbotsError, match="not found"):
        teachers.teacher_checksum(str(tmp_path / "missing.zip"))


def test_save_teacher_refuses_non_mlp_and_file_destinations(tmp_path):
    with pytest.raises(ValueError, match="only MLP teachers"):
        teachers.save_teacher(teachers.OracleTeacher(), tmp_path / "o", {})
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ConbotsError, match="not a directory"):
        teachers.save_teacher(teachers.MlpTeacher(**_random_weights()), blocker, {})
