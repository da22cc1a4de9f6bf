"""Guided and retention evaluation of every snapshot, the teacher-hidden variant, the stored
teacher paths and the reference lines."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq
import pytest
from pydantic import ValidationError

from conbots_cli.board import physics
from conbots_cli.board.config import NoiseConfig
from conbots_cli.cli import main
from conbots_cli.errors import ConbotsError
from conbots_cli.evaluation import run_evaluation
from conbots_cli.evaluation.episodes import EvaluationSettings, evaluation_keys, evaluation_set
from conbots_cli.evaluation.references import compute_references, read_references
from conbots_cli.evaluation.rollout import rollout_pair
from conbots_cli.evaluation.scripted import CHASER_GAINS, FOLLOWER_GAINS, fitting_seed
from conbots_cli.evaluation.run_evaluation import evaluate_run
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.training import train_run
from conbots_cli.runtime.runs import RunLayout
from conbots_cli.tasks import get_task
from conbots_cli.teachers import OracleTeacher


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """2 learners × 2 conditions × 1 unit of 100 steps (+ unit 0), oracle teacher."""
    root = tmp_path_factory.mktemp("retention") / "run"
    train_run(root, LearnerRunConfig(learners=2, units=1, steps_per_unit=100))
    return root


@pytest.fixture()
def run(trained, tmp_path) -> Path:
    destination = tmp_path / "run"
    shutil.copytree(trained, destination)
    return destination


def _scores(run: Path) -> dict[tuple, tuple[float, float]]:
    table = pq.read_table(run / "scores.parquet").to_pydict()
    return {
        (table["coupling"][i], table["learner"][i], table["condition"][i], table["unit"][i], table["episode"][i]):
        (table["similarity"][i], table["distance"][i])
        for i in range(len(table["learner"]))
    }


def test_both_by_default_alone_shared_connected_differs(run):
    summary = evaluate_run(run, ["fc"], episodes=3)
    assert summary.evaluated == 2 * 2 * 2 * 3  # learners × conditions × units (0, 1) × the three views
    scores = _scores(run)
    alone = [k[1:] for k in scores if k[0] == "teacher" and k[2] == "alone"]
    connected = [k[1:] for k in scores if k[0] == "teacher" and k[2] == "connected"]
    assert len(alone) == len(connected) == 2 * 2 * 3
    assert all(scores[("teacher", *k)] == scores[("none", *k)] for k in alone)
    assert any(scores[("teacher", *k)] != scores[("none", *k)] for k in connected)
    layout = RunLayout(run)
    guided = np.load(layout.part_path("fc", "teacher", 0, "alone", 1))
    retention = np.load(layout.part_path("fc", "none", 0, "alone", 1))
    np.testing.assert_array_equal(guided["points"], retention["points"])
    assert str(guided["settings_digest"]) != str(retention["settings_digest"])  # each part is current for its own


def test_alone_retention_reuses_an_earlier_guided_part(run, monkeypatch):
    evaluate_run(run, ["fc"], episodes=2, coupling="teacher")
    rolled: list[tuple[str, str]] = []
    original = run_evaluation._rollout_units

    def spy(config, layout, condition, settings, *rest):
        rolled.append((condition, settings.key))
        return original(config, layout, condition, settings, *rest)

    monkeypatch.setattr(run_evaluation, "_rollout_units", spy)
    summary = evaluate_run(run, ["fc"], episodes=2, coupling="none")
    assert summary.evaluated == 8
    assert rolled and all(condition == "connected" for condition, _ in rolled)  # alone: read back, not rolled out
    scores = _scores(run)
    assert all(scores[("teacher", *k[1:])] == v for k, v in scores.items() if k[0] == "none" and k[2] == "alone")


def test_teacher_paths_are_stored_beside_the_learners(run):
    evaluate_run(run, ["fc"], episodes=2)
    with np.load(run / "paths" / "fc-none.npz") as data:
        assert data["teacher_paths"].shape == data["paths"].shape
        finite = ~np.isnan(data["paths"][..., 0])
        assert np.isfinite(data["teacher_paths"][finite]).all()
        assert not np.array_equal(data["teacher_paths"][finite], data["paths"][finite])
        # the oracle teacher sees the true target: its path is the same whatever learner is beside it when uncoupled
        rows = [i for i in range(len(data["learner"])) if data["episode"][i] == 0]
        np.testing.assert_array_equal(data["teacher_paths"][rows[0]], data["teacher_paths"][rows[-1]])


def test_reference_lines_are_stored_per_view_and_deterministic(run):
    evaluate_run(run, ["fc"], episodes=3)
    table = pa_csv.read_csv(run / "references.csv").to_pydict()
    assert set(table["reference"]) == {"motionless", "heuristic", "chaser", "follower", "teacher"}
    assert set(table["coupling"]) == {"teacher", "none", "none-hidden"}
    assert len(table["episode"]) == 3 * (5 + 5 + 4)  # no follower of the teacher where it is hidden
    layout = RunLayout(run)
    visible = read_references(layout.evaluation_dir("fc", "none"))
    hidden = read_references(layout.evaluation_dir("fc", "none-hidden"))
    guided = read_references(layout.evaluation_dir("fc", "teacher"))
    assert visible is not None and hidden is not None and guided is not None
    assert list(hidden) == ["motionless", "heuristic", "chaser", "teacher"]
    for name in ("motionless", "heuristic", "chaser"):  # no teacher information in them, no spring: the same lines
        np.testing.assert_array_equal(visible[name][1], hidden[name][1])
    # under guidance the spring moves even a motionless learner
    assert not np.array_equal(visible["motionless"][1], guided["motionless"][1])
    data = np.load(layout.evaluation_dir("fc", "none") / "references.npz")
    assert np.all(data["motionless_points"] == 30.0)  # never acts: stays at the centre
    assert int(data["references_version"]) == 2
    # the gains are fitted on episodes of another seed, then scored on the evaluation's own
    settings = json.loads((layout.evaluation_dir("fc", "none") / "settings.json").read_text())["settings"]
    assert int(data["fitting_seed"]) == fitting_seed(settings["seed"]) != settings["seed"]
    assert float(data["chaser_k"]) in CHASER_GAINS and float(data["follower_g"]) in FOLLOWER_GAINS
    assert float(data["chaser_k"]) > 0 and float(data["follower_g"]) > 0
    task = get_task("fc")
    lengths = data["lengths"]
    first = data["motionless_points"][: lengths[0]]
    with np.load(run / "paths" / "fc-none.npz") as paths:
        target = paths["targets"][0][: paths["target_lengths"][0]]
    assert task.score(first, target).distance == pytest.approx(visible["motionless"][1][0])
    # the heuristic follower, the scripted lines and the oracle teacher track the target far better than standing still
    for name in ("heuristic", "chaser", "follower", "teacher"):
        assert visible[name][1].mean() < visible["motionless"][1].mean()
    before = {name: np.load(layout.evaluation_dir("fc", "none") / "references.npz")[name].copy()
              for name in ("chaser_distance", "follower_distance")}
    (layout.evaluation_dir("fc", "none") / "references.npz").unlink()
    evaluate_run(run, ["fc"], episodes=3)
    again = np.load(layout.evaluation_dir("fc", "none") / "references.npz")
    for name, values in before.items():
        np.testing.assert_array_equal(again[name], values)


def test_evaluate_prints_the_reference_lines(run, capsys):
    assert main(["evaluate", str(run), "--task", "fc", "--episodes", "2"]) == 0
    out = capsys.readouterr().out
    assert "fc, with-demonstration (no spring, the teacher moves and is seen (the paper's alone condition)): median over learners of similarity" in out
    assert "fc, under-guidance (as trained: the spring acts on connected learners, the teacher is seen): reference lines motionless 0." in out
    assert "heuristic 0." in out and "teacher 0." in out


def test_compute_references_is_seeded():
    task = get_task("fc")
    settings = EvaluationSettings(task="fc", plugin=task.plugin, coupling="none", episodes=2,
                                  noise=NoiseConfig(kind="normal", level=16.0), seed=3)
    evaluation = evaluation_set(task, settings, "0")
    board = {"stiffness": physics.resolve_stiffness("LH"), "step_scale": 1.0}
    one = compute_references(task, evaluation, OracleTeacher(), settings, **board)
    two = compute_references(task, evaluation, OracleTeacher(), settings, **board)
    for key in one:
        np.testing.assert_array_equal(one[key], two[key])
    other = settings.model_copy(update={"seed": 4})
    three = compute_references(task, evaluation, OracleTeacher(), other, **board)
    assert not np.array_equal(one["heuristic_points"], three["heuristic_points"])  # its force draws follow the seed


class _Spy:
    """A batch policy of one that records what it sees and moves right."""

    count = 1

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def act(self, observations):
        self.seen.append(np.asarray(observations).copy())
        return np.tile([1.0, 0.0], (*np.shape(observations)[:-1], 1))


def test_teacher_hidden_puts_the_learner_in_the_teacher_slots():
    episodes = np.tile(np.column_stack([np.linspace(30, 50, 6), np.full(6, 40.0)])[None], (2, 1, 1))
    offsets = np.zeros_like(episodes)
    spy = _Spy()
    learner, teacher = rollout_pair(spy, OracleTeacher(), episodes, offsets, stiffness=physics.resolve_stiffness("LH"), connected=False,
                                    teacher_view="hidden")
    for seen in spy.seen:
        np.testing.assert_array_equal(seen[..., 0:2], seen[..., 2:4])
    visible = _Spy()
    learner_v, teacher_v = rollout_pair(visible, OracleTeacher(), episodes, offsets, stiffness=physics.resolve_stiffness("LH"),
                                        connected=False)
    assert any(not np.array_equal(s[..., 0:2], s[..., 2:4]) for s in visible.seen)
    np.testing.assert_array_equal(teacher, teacher_v)  # the teacher itself moves the same
    np.testing.assert_array_equal(learner, learner_v)  # the spy ignores its view
    with pytest.raises(ValueError, match="teacher_view"):
        rollout_pair(spy, OracleTeacher(), episodes, offsets, stiffness=physics.resolve_stiffness("LH"), connected=False, teacher_view="x")


def test_teacher_hidden_evaluation_is_recorded(run):
    evaluate_run(run, ["fc"], episodes=2, coupling="none", retention="teacher-hidden")
    layout = RunLayout(run)
    recorded = json.loads((layout.evaluation_dir("fc", "none-hidden") / "settings.json").read_text())
    assert recorded["settings"]["teacher_view"] == "hidden" and recorded["settings"]["coupling"] == "none"
    assert set(pq.read_table(run / "scores.parquet").to_pydict()["coupling"]) == {"none-hidden"}


def test_settings_digest_unchanged_for_the_default_view_and_bad_choices_refused():
    task = get_task("fc")
    settings = EvaluationSettings(task="fc", plugin=task.plugin, episodes=2, noise=NoiseConfig(kind="normal", level=16.0))
    assert "teacher_view" not in settings.model_dump(mode="json")
    assert settings.key == "teacher"
    hidden = settings.model_copy(update={"coupling": "none", "teacher_view": "hidden"})
    assert hidden.key == "none-hidden" and hidden.digest() != settings.digest()
    with pytest.raises(ValidationError, match="retention variant"):
        EvaluationSettings(task="fc", plugin=task.plugin, episodes=2, coupling="teacher", teacher_view="hidden",
                           noise=NoiseConfig(kind="normal", level=16.0))
    assert evaluation_keys("both") == [("teacher", "visible"), ("none", "visible")]
    assert evaluation_keys("both", "teacher-hidden") == [("teacher", "visible"), ("none", "hidden")]
    with pytest.raises(ConbotsError, match="--retention"):
        evaluation_keys("both", "blind")
    with pytest.raises(ConbotsError, match="--coupling"):
        evaluation_keys("spring")


def test_an_old_two_coupling_run_stays_readable_and_gains_only_skill_alone(run, capsys):
    old = evaluate_run(run, ["fc"], episodes=2, coupling="both")  # what evaluate ran before the three views
    assert old.evaluated == 16
    before = _scores(run)
    assert {k[0] for k in before} == {"teacher", "none"}
    added = evaluate_run(run, ["fc"], episodes=2)
    assert (added.evaluated, added.skipped) == (8, 16)  # only the skill-alone parts are new
    after = _scores(run)
    assert {k[0] for k in after} == {"teacher", "none", "none-hidden"}
    assert all(after[k] == v for k, v in before.items())
    # the hidden teacher changes a connected learner's path; each view on the same episodes and noise
    connected = [k[1:] for k in after if k[0] == "none" and k[2] == "connected" and k[3] == 0]  # unit 1 saturates
    assert any(after[("none-hidden", *k)] != after[("none", *k)] for k in connected)
    hidden = np.load(RunLayout(run).evaluation_dir("fc", "none-hidden") / "episodes.npz")
    visible = np.load(RunLayout(run).evaluation_dir("fc", "none") / "episodes.npz")
    np.testing.assert_array_equal(hidden["targets"], visible["targets"])
    np.testing.assert_array_equal(hidden["offsets"], visible["offsets"])


def test_evaluate_notes_the_deprecated_spelling_in_one_line(run, capsys):
    assert main(["evaluate", str(run), "--task", "fc", "--episodes", "2", "--coupling", "none"]) == 0
    lines = [line for line in capsys.readouterr().err.splitlines() if "deprecated" in line]
    assert len(lines) == 1 and "--view with-demonstration" in lines[0]
    assert set(pq.read_table(run / "scores.parquet").to_pydict()["coupling"]) == {"none"}
