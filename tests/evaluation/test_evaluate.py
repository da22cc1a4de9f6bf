"""Batched evaluation: exact equivalence with the gymnasium environment, common random numbers,
the score table and paths, resume, and the command's errors."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import torch

from conbots_cli.board import physics
from conbots_cli.tasks import get_task
from conbots_cli.tasks.environments import learner_env
from conbots_cli.cli import main
from conbots_cli.board.config import NoiseConfig
from conbots_cli.board.envs import draw_episode
from conbots_cli.evaluation.episodes import EvaluationSettings, episode_seed, evaluation_set
from conbots_cli.evaluation.rollout import rollout_episodes, sequential_paths
from conbots_cli.evaluation.run_evaluation import evaluate_run
from conbots_cli.evaluation.scores import SCORE_COLUMNS
from conbots_cli.learners.a2c import build_model
from conbots_cli.learners.chains import make_env
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.mlp_policy import MeanPolicy
from conbots_cli.learners.training import train_run
from conbots_cli.runtime.runs import RunLayout
from conbots_cli.learners.snapshots import read_card
from conbots_cli.teachers import OracleTeacher, load_archive_teacher
from reference_data import ARCHIVES
from error_lines import one_error_line as _error

HH = ARCHIVES / "HH_teacher.zip"


def perturbed_model(seed: int, scale: float = 0.3):
    """An SB3 A2C model whose actor weights were moved away from the initialisation, so that its
    mean actions are neither zero nor saturated."""
    config = LearnerRunConfig()
    model = build_model(config.a2c, make_env(config, "connected", OracleTeacher()), seed)
    generator = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for parameter in model.policy.parameters():
            parameter.add_(torch.randn(parameter.shape, generator=generator) * scale)
    return model


def policy_state(model) -> dict[str, np.ndarray]:
    return {name: tensor.detach().numpy().copy() for name, tensor in model.policy.state_dict().items()}


def tracking_state(seed: int) -> dict[str, np.ndarray]:
    """Actor weights (SB3 names) of a policy that heads for the target it sees, plus small random
    weights everywhere: its paths stay in the board's middle and its actions are rarely clipped."""
    state = policy_state(perturbed_model(seed, scale=0.05))
    first, second, out = "mlp_extractor.policy_net.0.weight", "mlp_extractor.policy_net.2.weight", "action_net.weight"
    for axis in (0, 1):  # hidden unit `axis` ≈ tanh((target − learner) / 40) on that axis
        state[first][axis, :] *= 0.1
        state[first][axis, 4 + axis], state[first][axis, 2 + axis] = 1.5, -1.5
        state[second][axis, :] *= 0.1
        state[second][axis, axis] = 1.5
        state[out][axis, :] *= 0.1
        state[out][axis, axis] = 2.5
    return state


def test_mean_policy_is_sb3_predict_and_batch_invariant():
    model = perturbed_model(1)
    policy = MeanPolicy.from_state_dicts([policy_state(model)])
    observations = np.random.default_rng(0).random((64, 6)).astype(np.float32)
    expected, _ = model.predict(observations, deterministic=True)
    batched = policy.act(observations)
    assert np.abs(batched - expected).max() < 1e-5
    assert np.abs(batched).max() <= physics.ACTION_LIMIT
    assert (np.abs(batched) < physics.ACTION_LIMIT).any()  # not all saturated: a real check
    rows = np.stack([policy.act(row) for row in observations])
    assert np.array_equal(rows, batched)  # one observation alone or among 64: the same action


def _evaluation(task: str, count: int, noise: str = "normal", level: float = 16.0):
    settings = EvaluationSettings(task=task, plugin=task, episodes=count, noise=NoiseConfig(kind=noise, level=level))
    return evaluation_set(get_task(task), settings, "constant")


@pytest.mark.parametrize("connected", [True, False])
def test_batched_rollout_equals_stepping_the_environment(connected):
    states = [tracking_state(seed) for seed in (2, 3)]
    evaluation = _evaluation("fc", 6)
    teacher = OracleTeacher()
    policy = MeanPolicy.from_state_dicts(states)
    batched = rollout_episodes(
        policy, teacher, evaluation.episodes, evaluation.offsets,
        stiffness=physics.MODALITIES["LH"], connected=connected, step_scale=1.0,
    )
    for index, state in enumerate(states):
        env = learner_env(task="fc", modality="LH", connected=connected, noise="normal", noise_level=16.0, teacher=teacher)
        single = MeanPolicy.from_state_dicts([state])
        sequential = sequential_paths(env, single, evaluation.episodes, evaluation.seeds)
        for episode in range(len(evaluation.episodes)):
            assert batched[episode][index].shape == (250, 2)
            np.testing.assert_array_equal(batched[episode][index], sequential[episode])
    moving = batched[0][0]
    assert np.ptp(moving, axis=0).min() > 1.0  # the learner really moved
    assert ((moving > physics.AGENT_LOW) & (moving < physics.AGENT_HIGH)).mean() > 0.9  # not pinned to a wall
    actions = np.abs(np.diff(moving, axis=0))
    assert ((actions > 0.05) & (actions < 1.9)).mean() > 0.3  # actions in the open interval, not just ±2


def test_batched_rollout_groups_episodes_of_different_lengths():
    state = tracking_state(4)
    fc = _evaluation("fc", 3)
    letters = _evaluation("wesl", 2)
    episodes = [fc.episodes[0][:40], letters.episodes[0], fc.episodes[1][:90], letters.episodes[1], fc.episodes[2][:40]]
    seeds = [11, 12, 13, 14, 15]
    offsets = [
        draw_episode(np.random.default_rng(seed), None, "uniform", 4.0, target=episode)[1]
        for episode, seed in zip(episodes, seeds)
    ]
    policy = MeanPolicy.from_state_dicts([state])
    batched = rollout_episodes(
        policy, OracleTeacher(), episodes, offsets, stiffness=physics.MODALITIES["HL"], connected=True, step_scale=0.5
    )
    assert [path.shape[1] for path in batched] == [40, 72, 90, 72, 40]
    env = learner_env(task="fc", modality="HL", connected=True, noise="uniform", noise_level=4.0, step_scale=0.5)
    sequential = sequential_paths(env, policy, episodes, seeds)
    for index in range(len(episodes)):
        np.testing.assert_array_equal(batched[index][0], sequential[index])


@pytest.mark.archives
@pytest.mark.skipif(not HH.is_file(), reason="published teacher archives not present")
def test_batched_rollout_with_the_published_teacher_equals_the_environment():
    state = tracking_state(5)
    evaluation = _evaluation("wesl", 4)
    teacher = load_archive_teacher(HH)
    policy = MeanPolicy.from_state_dicts([state])
    batched = rollout_episodes(
        policy, teacher, evaluation.episodes, evaluation.offsets, stiffness=physics.MODALITIES["HH"], connected=True
    )
    env = learner_env(task="wesl", modality="HH", connected=True, noise="normal", noise_level=16.0, teacher=teacher)
    sequential = sequential_paths(env, policy, evaluation.episodes, evaluation.seeds)
    for episode in range(4):
        np.testing.assert_array_equal(batched[episode][0], sequential[episode])


def test_episode_seeds_are_fixed_per_task_and_episode():
    assert episode_seed(0, "fc", 3) == episode_seed(0, "fc", 3)
    seeds = {episode_seed(0, task, index) for task in ("fc", "wesl") for index in range(50)}
    assert len(seeds) == 100
    assert episode_seed(1, "fc", 3) != episode_seed(0, "fc", 3)
    first, second = _evaluation("fc", 5), _evaluation("fc", 5)
    for a, b in zip(first.offsets, second.offsets):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first.offsets[0], first.offsets[1])


# --------------------------------------------------------------------------------------------
# A whole (tiny) run


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory) -> Path:
    """2 learners × 2 conditions × 1 unit of 100 steps (+ the untrained unit 0), oracle teacher."""
    root = tmp_path_factory.mktemp("run") / "run"
    config = LearnerRunConfig(learners=2, units=1, steps_per_unit=100)
    train_run(root, config)
    return root


@pytest.fixture()
def run_copy(trained_run, tmp_path) -> Path:
    destination = tmp_path / "run"
    shutil.copytree(trained_run, destination)
    return destination


def test_evaluate_writes_a_tidy_table_and_paths(run_copy, capsys):
    assert main(["evaluate", str(run_copy), "--task", "fc", "--task", "wesl", "--episodes", "4"]) == 0
    output = capsys.readouterr().out
    assert "median over learners of similarity" in output and "connected" in output and "alone" in output
    table = pq.read_table(run_copy / "scores.parquet").to_pydict()
    # the console's numbers are the report's statistic: the median over learners of each learner's mean
    from conbots_cli.evaluation.scores import unit_medians

    medians = unit_medians(table)
    key = ("fc", "none-hidden", "connected", 1)
    per_learner = [np.mean([s for s, t, k, c, u, l in zip(table["similarity"], table["task"], table["coupling"],
                                                          table["condition"], table["unit"], table["learner"])
                            if (t, k, c, u, l) == (*key, learner)]) for learner in sorted(set(table["learner"]))]
    assert medians[key][0] == pytest.approx(float(np.median(per_learner)), abs=1e-12)
    assert f"{medians[key][0]:.3f} ({medians[key][1]:.1f})" in output
    assert tuple(table) == SCORE_COLUMNS
    assert len(table["learner"]) == 2 * 2 * 2 * (4 + 4) * 3  # the three views by default
    keys = set(zip(table["learner"], table["condition"], table["unit"], table["task"], table["episode"], table["coupling"]))
    assert len(keys) == len(table["learner"])  # one row per (learner, condition, unit, task, episode, coupling)
    assert set(table["coupling"]) == {"teacher", "none", "none-hidden"} and set(table["noise"]) == {"normal"}
    assert set(table["noise_level"]) == {16.0} and set(table["modality"]) == {"LH"}
    assert all(0.0 <= s <= 1.0 for s in table["similarity"]) and all(d >= 0 for d in table["distance"])
    assert set(table["steps"]) == {0, 100}
    assert (run_copy / "scores.csv").read_text().splitlines()[0].replace('"', "").split(",") == list(SCORE_COLUMNS)

    with np.load(run_copy / "paths" / "fc-teacher.npz", allow_pickle=False) as data:
        assert data["paths"].shape == (2 * 2 * 2 * 4, 250, 2)
        assert data["targets"].shape == (4, 250, 2)
        fc_rows = [i for i, task in enumerate(table["task"]) if task == "fc" and table["coupling"][i] == "teacher"]
        task = get_task("fc")
        for row, table_row in enumerate(fc_rows[:5]):
            assert data["learner"][row] == table["learner"][table_row]
            assert data["episode"][row] == table["episode"][table_row]
            rescored = task.score(data["paths"][row], data["targets"][data["episode"][row]])
            assert rescored.similarity == pytest.approx(table["similarity"][table_row], abs=1e-12)


def test_unit_zero_is_shared_by_both_conditions(trained_run):
    layout = RunLayout(trained_run)
    for learner in range(2):
        connected = read_card(layout.snapshot_stem(learner, "connected", 0))["weights"]["sha256"]
        alone = read_card(layout.snapshot_stem(learner, "alone", 0))["weights"]["sha256"]
        assert connected == alone  # paired seeds: the same untrained network
    assert read_card(layout.snapshot_stem(0, "connected", 0))["weights"]["sha256"] != read_card(
        layout.snapshot_stem(1, "connected", 0)
    )["weights"]["sha256"]


def test_coupling_none_removes_only_the_force(run_copy):
    teacher = evaluate_run(run_copy, ["fc"], episodes=3, coupling="teacher")
    none = evaluate_run(run_copy, ["fc"], episodes=3, coupling="none")
    assert teacher.evaluated == 8 and none.evaluated == 8
    table = pq.read_table(run_copy / "scores.parquet").to_pydict()
    scores: dict[tuple, float] = {}
    for i in range(len(table["learner"])):
        scores[table["coupling"][i], table["learner"][i], table["condition"][i], table["unit"][i], table["episode"][i]] = table["distance"][i]
    alone = [k[1:] for k in scores if k[0] == "teacher" and k[2] == "alone"]
    connected = [k[1:] for k in scores if k[0] == "teacher" and k[2] == "connected"]
    # alone learners have no force either way: the same episodes and noise give the same paths
    assert all(scores[("teacher", *k)] == scores[("none", *k)] for k in alone)
    assert any(scores[("teacher", *k)] != scores[("none", *k)] for k in connected)


def test_evaluation_does_not_depend_on_the_number_of_workers(run_copy, tmp_path):
    """In the default suite (≈ 3 s at low load: two spawned workers; 2 × 2 snapshots, 3 episodes per task)."""
    evaluate_run(run_copy, ["fc", "wesl"], episodes=3, workers=1)
    one = pq.read_table(run_copy / "scores.parquet").to_pydict()
    with np.load(run_copy / "paths" / "fc-teacher.npz") as data:
        one_paths = data["paths"].copy()
    other = tmp_path / "other"
    shutil.copytree(run_copy, other)
    evaluate_run(other, ["fc", "wesl"], episodes=3, workers=2, force=True)
    assert pq.read_table(other / "scores.parquet").to_pydict() == one
    with np.load(other / "paths" / "fc-teacher.npz") as data:
        np.testing.assert_array_equal(data["paths"], one_paths)


def test_rerun_skips_finished_work_and_force_redoes_it(run_copy):
    first = evaluate_run(run_copy, ["wesl"], episodes=2)
    before = pq.read_table(run_copy / "scores.parquet").to_pydict()
    again = evaluate_run(run_copy, ["wesl"], episodes=2)
    assert (first.evaluated, first.skipped) == (24, 0)  # the three views
    assert (again.evaluated, again.skipped) == (0, 24)
    assert pq.read_table(run_copy / "scores.parquet").to_pydict() == before
    part = RunLayout(run_copy).part_path("wesl", "teacher", 1, "alone", 1)
    part.unlink()
    resumed = evaluate_run(run_copy, ["wesl"], episodes=2)
    assert (resumed.evaluated, resumed.skipped) == (1, 23)
    assert pq.read_table(run_copy / "scores.parquet").to_pydict() == before
    forced = evaluate_run(run_copy, ["wesl"], episodes=2, force=True)
    assert (forced.evaluated, forced.skipped) == (24, 0)
    assert pq.read_table(run_copy / "scores.parquet").to_pydict() == before


def test_units_scores_only_those_snapshots_and_the_rest_is_added_later(run_copy, capsys):
    """``--score-units 1`` of a run with units 0..1: only unit 1 is scored; a plain evaluate then adds unit 0
    and keeps unit 1's parts (the same numbers as scoring both at once)."""
    assert main(["evaluate", str(run_copy), "--task", "wesl", "--episodes", "2", "--view", "skill-alone", "--score-units", "1"]) == 0
    capsys.readouterr()
    table = pq.read_table(run_copy / "scores.parquet").to_pydict()
    assert set(table["unit"]) == {1} and len(table["unit"]) == 2 * 2 * 2
    rest = evaluate_run(run_copy, ["wesl"], views=["skill-alone"], episodes=2)
    assert (rest.evaluated, rest.skipped, rest.missing_snapshots) == (4, 4, 0)
    both = pq.read_table(run_copy / "scores.parquet").to_pydict()
    assert set(both["unit"]) == {0, 1}
    whole = evaluate_run(run_copy, ["wesl"], views=["skill-alone"], episodes=2, force=True)
    assert whole.evaluated == 8 and pq.read_table(run_copy / "scores.parquet").to_pydict() == both
    assert main(["evaluate", str(run_copy), "--task", "wesl", "--episodes", "2", "--score-units", "0,7"]) == 2
    assert f"units to score 0,7: {run_copy} has snapshots of game units 0..1 only, not 7" in _error(capsys)
    assert main(["evaluate", str(run_copy), "--task", "wesl", "--episodes", "2", "--score-units", "one"]) == 2
    assert "--score-units 'one': expected game units: whole numbers >= 0, a comma list" in _error(capsys)


def test_a_report_of_a_run_scored_at_some_units_says_so_and_its_command_scores_the_rest(run_copy, capsys):
    import shlex

    from conbots_cli.reporting.report import build_report

    evaluate_run(run_copy, ["fc"], views=["skill-alone"], episodes=2, seed=3, units=[1])
    result = build_report(run_copy)
    note = next(note for note in result.notes if note.startswith("scored at game units 1 of the run's 0..1"))
    command = note.split("`")[1]
    assert command == f"conbots evaluate {run_copy} --view skill-alone --episodes fc=2 --eval-seed 3"
    assert main(shlex.split(command)[1:]) == 0  # the same settings: evaluate takes them, and adds unit 0
    capsys.readouterr()
    assert set(pq.read_table(run_copy / "scores.parquet").column("unit").to_pylist()) == {0, 1}
    assert not any(note.startswith("scored at game units") for note in build_report(run_copy).notes)


def test_eval_noise_override_is_recorded(run_copy):
    evaluate_run(run_copy, ["fc"], episodes=2, noise="none")
    table = pq.read_table(run_copy / "scores.parquet").to_pydict()
    assert set(table["noise"]) == {"none"} and set(table["noise_level"]) == {0.0}


def test_evaluate_errors_are_one_line(run_copy, tmp_path, capsys):
    assert main(["evaluate", str(run_copy), "--task", "nope"]) == 2
    assert "unknown task 'nope'" in _error(capsys)
    assert main(["evaluate", str(tmp_path / "missing"), "--task", "fc"]) == 2
    assert "not found" in _error(capsys)
    assert main(["evaluate", str(tmp_path), "--task", "fc"]) == 2
    assert "no manifest.json" in _error(capsys)
    assert main(["evaluate", str(run_copy), "--task", "fc", "--episodes", "2"]) == 0
    capsys.readouterr()
    assert main(["evaluate", str(run_copy), "--task", "fc", "--episodes", "3"]) == 2
    assert "was created with different settings (field episodes: 2 vs 3); use --force" in _error(capsys)
    assert main(["evaluate", str(run_copy), "--task", "fc", "--noise", "loud"]) == 2
    assert "--noise 'loud': Input should be 'normal', 'uniform', 'uniform-redraw' or 'none'" in _error(capsys)
    assert main(["evaluate", str(run_copy), "--task", "fc", "--noise-level", "-1"]) == 2
    assert "--noise-level -1.0: Input should be greater than or equal to 0" in _error(capsys)
    assert main(["evaluate", str(run_copy), "--task", "fc", "--coupling", "spring"]) == 2
    assert "--coupling 'spring'" in _error(capsys)
    assert main(["evaluate", str(run_copy), "--task", "fc", "--view", "retention"]) == 2
    assert "view 'retention': expected one of skill-alone, with-demonstration, under-guidance" in _error(capsys)
    assert main(["evaluate", str(run_copy), "--task", "fc", "--view", "skill-alone", "--coupling", "none"]) == 2
    assert "--view cannot be combined" in _error(capsys)
    manifest = run_copy / "manifest.json"
    manifest.write_text("{not json")
    assert main(["evaluate", str(run_copy), "--task", "fc"]) == 2
    assert "manifest.json: not valid JSON" in _error(capsys)


def test_corrupt_snapshot_is_reported(run_copy, capsys):
    weights = RunLayout(run_copy).snapshot_stem(0, "alone", 1).with_suffix(".safetensors")
    weights = weights.with_name("unit-01.safetensors")
    weights.write_bytes(weights.read_bytes()[:-7] + b"garbage")
    assert main(["evaluate", str(run_copy), "--task", "fc", "--episodes", "2"]) == 0
    output = capsys.readouterr().out
    assert "1 snapshot(s) damaged and skipped" in output and "unit-01.json" in output, "damaged, not missing (issue 13)"
    assert "missing (training unfinished?)" not in output
    table = pq.read_table(run_copy / "scores.parquet").to_pydict()
    assert (0, "alone", 1) not in set(zip(table["learner"], table["condition"], table["unit"]))


@pytest.mark.archives
@pytest.mark.skipif(not HH.is_file(), reason="published teacher archives not present")
def test_moved_or_different_teacher_is_refused(tmp_path, capsys):
    teacher = tmp_path / "HH_teacher.zip"
    shutil.copy(HH, teacher)
    run = tmp_path / "run"
    config = LearnerRunConfig(learners=1, units=1, steps_per_unit=50, conditions=("connected",), teacher=str(teacher))
    train_run(run, config)
    moved = tmp_path / "moved.zip"
    teacher.rename(moved)
    assert main(["evaluate", str(run), "--task", "wesl", "--episodes", "2"]) == 2
    assert "not found (recorded in the manifest; pass --teacher PATH if it moved)" in _error(capsys)
    assert main(["evaluate", str(run), "--task", "wesl", "--episodes", "2", "--teacher", str(moved)]) == 0
    capsys.readouterr()
    other = ARCHIVES / "HL_teacher.zip"
    if other.is_file():
        assert main(["evaluate", str(run), "--task", "wesl", "--episodes", "2", "--teacher", str(other)]) == 2
        assert "differs from the one the run was trained with" in _error(capsys)
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["teacher"]["modality"] == "HH"


@pytest.mark.parametrize("teacher_kind", ["oracle", "archive"])
def test_padded_batch_of_all_lengths_equals_one_batch_per_length(teacher_kind):
    """Episodes of many lengths (FC episodes cut short, a task plugin's may differ so) in one padded
    batch give the paths that one batch per length gives (the evaluation before episodes were
    padded), byte for byte: three policies, guided and not, the teacher hidden too."""
    from conbots_cli.evaluation.rollout import rollout_episode_pairs, rollout_pair

    if teacher_kind == "archive" and not HH.is_file():
        pytest.skip("published teacher archives not present")
    teacher = OracleTeacher() if teacher_kind == "oracle" else load_archive_teacher(HH)
    full = _evaluation("fc", 12)
    cuts = [40, 250, 72, 90, 40, 133, 250, 61, 90, 200, 17, 72]
    evaluation = type(full)(**{**full.__dict__, "episodes": [e[:n] for e, n in zip(full.episodes, cuts)],
                               "offsets": [o[:n] for o, n in zip(full.offsets, cuts)]})
    policy = MeanPolicy.from_state_dicts([tracking_state(seed) for seed in (1, 2, 3)])
    for connected, view in ((True, "visible"), (False, "visible"), (True, "hidden")):
        board = {"stiffness": physics.MODALITIES["LH"], "connected": connected, "teacher_view": view}
        paths, teacher_paths = rollout_episode_pairs(policy, teacher, evaluation.episodes, evaluation.offsets, **board)
        for length in sorted({len(episode) for episode in evaluation.episodes}):
            members = [i for i, episode in enumerate(evaluation.episodes) if len(episode) == length]
            alone, alone_teacher = rollout_pair(
                policy, teacher, np.stack([evaluation.episodes[i] for i in members]),
                np.stack([evaluation.offsets[i] for i in members]), **board,
            )
            for position, index in enumerate(members):
                assert paths[index].tobytes() == np.ascontiguousarray(alone[:, position]).tobytes()
                assert teacher_paths[index].tobytes() == np.ascontiguousarray(alone_teacher[:, position]).tobytes()


@pytest.mark.archives
@pytest.mark.skipif(not HH.is_file(), reason="published teacher archives not present")
def test_one_blas_thread_gives_the_same_paths_as_two():
    """The evaluation limits numpy's BLAS to one thread (speed); the paths do not change."""
    from conbots_cli.teachers.torch_threads import blas_threads

    teacher = load_archive_teacher(HH)
    evaluation = _evaluation("fc", 20)
    policy = MeanPolicy.from_state_dicts([tracking_state(seed) for seed in (1, 2, 3, 4)])
    board = {"stiffness": physics.MODALITIES["LH"], "connected": True}
    paths = {}
    for threads in (1, 2):
        with blas_threads(threads):
            paths[threads] = rollout_episodes(policy, teacher, evaluation.episodes, evaluation.offsets, **board)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(paths[1], paths[2]))


def test_parts_round_trip_at_the_fast_compression_level(tmp_path):
    from conbots_cli.evaluation.parts import read_part, write_part

    data = {"similarity": np.linspace(0, 1, 5), "points": np.round(np.random.default_rng(0).uniform(3, 57, (40, 2)), 2),
            "lengths": np.arange(5, dtype=np.int64), "snapshot_sha": np.asarray("ab" * 32)}
    write_part(tmp_path / "part.npz", data)
    back = read_part(tmp_path / "part.npz")
    assert back is not None and sorted(back) == sorted(data)
    for name, value in data.items():
        assert back[name].dtype == value.dtype and back[name].tobytes() == value.tobytes()
    with np.load(tmp_path / "part.npz", allow_pickle=False) as plain:  # numpy's own reader
        assert plain["points"].tobytes() == data["points"].tobytes()


def test_group_jobs_keeps_conditions_and_evaluations_apart_and_feeds_every_worker():
    from conbots_cli.evaluation.run_evaluation import EvalJob, group_jobs

    work = (({"task": "fc"}, (1, 2)),)
    jobs = [EvalJob("run", {}, "oracle", learner, condition, work) for condition in ("connected", "alone") for learner in range(5)]
    jobs.append(EvalJob("run", {}, "oracle", 9, "alone", (({"task": "wesl"}, (1,)),)))
    groups = group_jobs(jobs, workers=1)
    assert [[(j.learner, j.condition) for j in g.jobs] for g in groups] == [
        [(k, "connected") for k in range(5)], [(k, "alone") for k in range(5)], [(9, "alone")]]
    assert [len(g.jobs) for g in group_jobs(jobs, workers=2)] == [3, 2, 3, 2, 1]
    assert [len(g.jobs) for g in group_jobs(jobs, workers=4)] == [2, 2, 1, 2, 2, 1, 1]
    assert [len(g.jobs) for g in group_jobs(jobs, workers=1, largest=2)] == [2, 2, 1, 2, 2, 1, 1]
    assert group_jobs([], workers=2) == []


def test_chains_rolled_out_together_give_the_parts_of_chains_rolled_out_alone(run_copy, tmp_path, monkeypatch):
    """The grouped evaluation (both learners of a condition in one batch) writes the bytes that one
    chain at a time writes, in every view (guided rollouts included)."""
    from conbots_cli.evaluation import run_evaluation

    single = tmp_path / "single"
    shutil.copytree(run_copy, single)
    evaluate_run(run_copy, ["fc", "wesl"], episodes=3)
    original = run_evaluation.group_jobs
    monkeypatch.setattr(run_evaluation, "group_jobs", lambda jobs, workers: original(jobs, workers, largest=1))
    evaluate_run(single, ["fc", "wesl"], episodes=3)
    parts = sorted(path.relative_to(run_copy) for path in (run_copy / "evaluations").rglob("*.npz"))
    assert len(parts) > 2 * 2 * 2 * 6
    for part in parts:
        with np.load(run_copy / part) as grouped, np.load(single / part) as alone:
            assert sorted(grouped.files) == sorted(alone.files)
            for name in grouped.files:
                np.testing.assert_array_equal(grouped[name], alone[name], err_msg=f"{part}: {name}")
    assert (run_copy / "scores.parquet").read_bytes() == (single / "scores.parquet").read_bytes()


def test_repeat_flags_give_back_every_recorded_setting(run_copy):
    from conbots_cli.evaluation.recorded import repeat_flags
    from conbots_cli.runtime.runs import require_manifest

    evaluate_run(run_copy, ["fc", "wesl"], views=["with-demonstration", "skill-alone"], episodes={"fc": 2, "wesl": 3},
                 noise="uniform", noise_level=4.0, task_options={"fc": {"offset": "random"}})
    flags = repeat_flags(run_copy, require_manifest(RunLayout(run_copy)))
    assert flags == ["--task", "fc,wesl", "--view", "skill-alone,with-demonstration", "--episodes", "fc=2,wesl=3",
                     "--noise", "uniform", "--noise-level", "4", "--task-option", "fc.offset=random"]
    again = main(["evaluate", str(run_copy), *flags])
    assert again == 0
    rerun = evaluate_run(run_copy, ["fc", "wesl"], views=["with-demonstration", "skill-alone"], episodes={"fc": 2, "wesl": 3},
                         noise="uniform", noise_level=4.0, task_options={"fc": {"offset": "random"}})
    assert rerun.evaluated == 0  # the flags asked for exactly what was there
    assert repeat_flags(run_copy / "nowhere", {}) == []
