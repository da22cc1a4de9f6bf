"""The population engine through ``train_run`` with batched A2C: snapshots in the usual format,
resume after a kill and after a lost snapshot byte for byte, the split over workers irrelevant,
progress events per chain, and the engine choice (auto, explicit, an old run's manifest)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conbots_cli.cli.app import main
from conbots_cli.errors import ConbotsError
from conbots_cli.learners import snapshots
from conbots_cli.learners.a2c import A2C_ALGORITHM
from conbots_cli.learners.chains import ChainJob, chain_work
from conbots_cli.learners.config import LearnerRunConfig
from conbots_cli.learners.population import engine
from conbots_cli.learners.population.a2c import BatchedA2C
from conbots_cli.learners.training import build_manifest, teacher_identity, train_run
from conbots_cli.runtime import runs

TINY = dict(learners=2, units=3, steps_per_unit=50)


def weights_of(run: Path) -> dict[str, str]:
    return {
        str(card.relative_to(run)): snapshots.read_card(card.with_suffix(""))["weights"]["sha256"]
        for card in sorted((run / "learners").rglob("unit-*.json"))
    }


def cards_of(run: Path) -> dict[str, dict]:
    return {
        str(card.relative_to(run)): {k: v for k, v in json.loads(card.read_text()).items() if k != "timings"}
        for card in sorted((run / "learners").rglob("unit-*.json"))
    }


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    run = tmp_path_factory.mktemp("batched") / "run"
    train_run(run, LearnerRunConfig(**TINY))
    return run


def test_auto_is_batched_for_a2c_and_the_snapshots_are_a2c_snapshots(reference):
    manifest = json.loads((reference / "manifest.json").read_text())
    assert manifest["config"]["engine"] == "batched"
    assert len(weights_of(reference)) == 2 * 2 * 4
    card = snapshots.read_card(runs.RunLayout(reference).snapshot_stem(1, "alone", 3))
    assert (card["steps"], card["unit_steps"], card["updates"]) == (150, 50, 30)
    assert card["optimizer"]["class"] == "RMSprop" and card["config_digest"] == manifest["config_digest"]
    states = [snapshots.load_state(runs.RunLayout(reference).snapshot_stem(l, c, 3)).tensors for l in (0, 1) for c in ("connected", "alone")]
    assert A2C_ALGORITHM.batch_policy(states).count == 4  # evaluation reads them as it reads SB3's
    # paired seeds: unit 0 is the same network in both conditions, as with the sb3 engine
    layout = runs.RunLayout(reference)
    zero = {c: snapshots.read_card(layout.snapshot_stem(0, c, 0))["weights"]["sha256"] for c in ("connected", "alone")}
    assert zero["connected"] == zero["alone"]


def test_unit_zero_is_the_sb3_engines_unit_zero(reference, tmp_path):
    sb3 = tmp_path / "sb3"
    train_run(sb3, LearnerRunConfig(**{**TINY, "units": 1, "engine": "sb3"}))
    ours, theirs = weights_of(reference), weights_of(sb3)
    assert all(ours[key] == theirs[key] for key in theirs if key.endswith("unit-00.json"))


def test_resume_after_a_kill_is_byte_identical(reference, tmp_path, monkeypatch):
    original = BatchedA2C.train_unit
    calls = {"n": 0}

    def crashing(self, *args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt  # killed during the second round
        return original(self, *args, **kwargs)

    run = tmp_path / "run"
    monkeypatch.setattr(BatchedA2C, "train_unit", crashing)
    with pytest.raises(KeyboardInterrupt):
        train_run(run, LearnerRunConfig(**TINY))
    monkeypatch.setattr(BatchedA2C, "train_unit", original)
    assert len(weights_of(run)) == 2 * 2 * 2  # units 0 and 1 of every chain
    summary = train_run(run, LearnerRunConfig(**TINY))
    assert (summary.units_skipped, summary.units_trained) == (8, 8)
    assert weights_of(run) == weights_of(reference)
    assert cards_of(run) == cards_of(reference)


def test_chains_at_different_units_resume_together(reference, tmp_path):
    """One chain lost its unit 2 and 3, another only its unit 3: the first round trains them at
    different units, the last round is a smaller population; the snapshots are the same."""
    import shutil

    run = tmp_path / "run"
    shutil.copytree(reference, run)
    layout = runs.RunLayout(run)
    for learner, condition, unit in ((0, "alone", 2), (0, "alone", 3), (1, "connected", 3)):
        layout.snapshot_stem(learner, condition, unit).with_name(f"unit-0{unit}.json").unlink()
    summary = train_run(run, LearnerRunConfig(**TINY))
    assert summary.units_trained == 3
    assert weights_of(run) == weights_of(reference)


def test_the_split_over_workers_does_not_change_a_snapshot(reference, tmp_path):
    """Any share of the chains gives the same snapshots: here the 4 chains as 1, 2 and 3 populations."""
    config = LearnerRunConfig(**TINY)
    for shares in (2, 3):
        run = tmp_path / f"run-{shares}"
        teacher = teacher_identity(config.teacher)
        resolved = config.model_copy(update={"teacher": teacher["spec"], "engine": "batched"})
        manifest = build_manifest(resolved, teacher)
        runs.prepare_run(runs.RunLayout(run), manifest, False)
        work = chain_work(runs.RunLayout(run), 2, resolved.conditions, 3, 0, manifest["config_digest"])
        jobs = [ChainJob(str(run), manifest["config"], teacher["spec"], w.learner, w.condition, w.first_unit, w.last_unit, w.resume_from) for w in work]
        populations = engine.population_jobs(jobs, shares)
        assert len(populations) == shares and sum(len(p.chains) for p in populations) == 4
        for job in populations:
            engine.train_population(job, lambda event: None, lambda: False)
        assert weights_of(run) == weights_of(reference)


@pytest.mark.slow
def test_two_worker_processes_give_the_same_snapshots(reference, tmp_path):
    run = tmp_path / "run"
    train_run(run, LearnerRunConfig(**TINY), workers=2)
    assert weights_of(run) == weights_of(reference)


def test_progress_events_per_chain(tmp_path):
    events: list[runs.Event] = []
    train_run(tmp_path / "run", LearnerRunConfig(**{**TINY, "units": 1, "steps_per_unit": 500}), on_event=events.append)
    for learner in (0, 1):
        for condition in ("connected", "alone"):
            mine = [(e.kind, e.unit, e.value) for e in events if (e.learner, e.condition) == (learner, condition)]
            assert mine[0] == ("unit_done", 0, 0.0)
            assert mine[1] == ("unit_start", 1, 500.0)
            assert [value for kind, _, value in mine if kind == "steps"] == [250.0, 500.0]
            assert [kind for kind, _, _ in mine[-2:]] == ["unit_done", "chain_done"]


def test_an_existing_sb3_run_resumes_with_sb3(tmp_path):
    """A run whose manifest has no engine (made with sb3, or before the field existed) keeps its
    digest and resumes with sb3 when the engine is left to auto; --engine batched is refused."""
    run = tmp_path / "run"
    short, full = {**TINY, "learners": 1, "units": 1}, {**TINY, "learners": 1, "units": 2}
    train_run(run, LearnerRunConfig(**{**short, "engine": "sb3"}))
    manifest = json.loads((run / "manifest.json").read_text())
    assert "engine" not in manifest["config"]
    summary = train_run(run, LearnerRunConfig(**full))  # auto: takes sb3 from the manifest
    assert summary.units_trained == 2 and "engine" not in json.loads((run / "manifest.json").read_text())["config"]
    sb3 = tmp_path / "sb3"
    train_run(sb3, LearnerRunConfig(**{**full, "engine": "sb3"}))
    assert weights_of(run) == weights_of(sb3)
    with pytest.raises(ConbotsError, match="engine"):
        train_run(run, LearnerRunConfig(**{**full, "engine": "batched"}))


def test_engine_choice_and_errors(tmp_path, capsys):
    assert LearnerRunConfig().engine_name == "batched"
    assert LearnerRunConfig(algo="ppo").engine_name == "sb3"  # no batched implementation
    assert LearnerRunConfig(a2c={"use_rms_prop": False}).engine_name == "sb3"
    assert "engine" not in LearnerRunConfig(engine="sb3").to_data()
    with pytest.raises(ValueError, match="no batched implementation"):
        LearnerRunConfig(algo="heuristic", engine="batched")
    args = ["--learners", "1", "--units", "1", "--steps-per-unit", "20", "--conditions", "alone"]
    assert main(["train-learner", "--out", str(tmp_path / "a"), "--engine", "sb3", *args]) == 0
    assert "engine" not in json.loads((tmp_path / "a" / "manifest.json").read_text())["config"]
    assert main(["train-learner", "--out", str(tmp_path / "b"), "--engine", "fast", *args]) == 2
    assert "engine" in capsys.readouterr().err


def test_the_training_log_is_the_sb3_engines(reference, tmp_path):
    """Batched chains write training.csv with the sb3 engine's rows: the same steps, updates and
    (to float rounding, before any path parts) the same rewards, losses, entropies and norms."""
    from conbots_cli.runtime.training_log import read_training_log

    sb3 = tmp_path / "sb3"
    train_run(sb3, LearnerRunConfig(**{**TINY, "learners": 1, "units": 1, "engine": "sb3"}))
    for condition in ("connected", "alone"):
        ours = read_training_log(reference / f"learners/learner-00/{condition}/training.csv")
        theirs = read_training_log(sb3 / f"learners/learner-00/{condition}/training.csv")
        rows = len(theirs["steps"])
        assert rows == 10 and ours["steps"][:rows] == theirs["steps"] and ours["updates"][:rows] == theirs["updates"]
        for column in ("reward", "policy_loss", "value_loss", "entropy", "grad_norm", "action_mean", "action_std", "explained_variance"):
            assert ours[column][:rows] == pytest.approx(theirs[column], rel=1e-4, abs=1e-6, nan_ok=True), column
