"""``conbots reproduce`` on a tiny config: a change of the learners' settings re-evaluates (no stale
scores), and the numbers do not depend on the number of workers (1 vs 2).

Kept tiny (2 learners, 1 game unit of 60 steps, 2 FC episodes, oracle teacher) so that both run in
the default suite; the cost of the 2-worker run is mostly the two spawned workers' imports.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from conbots_cli.evaluation.run_evaluation import evaluate_run
from conbots_cli.experiments import reproduce

TINY = {
    "name": "tiny",
    "modality": "LH",
    "recordings": {"source": "simulate", "pairs": 1, "trials_per_modality": 2},
    "teacher": {"kind": "oracle"},
    "learners": {"learners": 2, "units": 1, "steps_per_unit": 60},
    "evaluation": {"tasks": ["fc"], "episodes": 2},
}


def tiny(**learners) -> reproduce.ReproduceConfig:
    data = json.loads(json.dumps(TINY))
    data["learners"].update(learners)
    return reproduce.ReproduceConfig.model_validate(data)


def scores(out: Path) -> dict:
    return pq.read_table(out / "run" / "scores.parquet").to_pydict()


def report_numbers(out: Path) -> dict:
    """report.json without what may differ between two folders (paths, titles, timings)."""
    data = json.loads((out / "report" / "report.json").read_text())
    return {"tasks": data["tasks"]}


def forced_scores(run: Path, copy: Path) -> dict:
    """The scores of a forced evaluation of a copy of ``run`` (in ``copy``) with the pipeline's settings."""
    shutil.copytree(run, copy)
    evaluate_run(copy, ["fc"], episodes=2, force=True)
    return pq.read_table(copy / "scores.parquet").to_pydict()


@pytest.fixture(scope="module")
def changed_run(tmp_path_factory) -> dict:
    """A tiny pipeline; the same folder with one more learner (a change of scope: the run is
    extended, its old snapshots and scores kept); then with the steps per unit changed (a new
    experiment: the run is redone). After each change, the scores the pipeline left and those of a
    forced evaluation of a copy of the run folder."""
    root = tmp_path_factory.mktemp("reproduce")
    out = root / "one"
    reproduce.run_pipeline(tiny(), out, workers=1)
    first = scores(out)
    more = reproduce.run_pipeline(tiny(learners=3), out, workers=1)
    assert [more.status[s] for s in reproduce.STAGES][3:] == ["done", "done", "done"]
    extended = {"pipeline": scores(out), "forced": forced_scores(out / "run", root / "copy-1")}
    changed = reproduce.run_pipeline(tiny(learners=3, steps_per_unit=80), out, workers=1)
    assert [changed.status[s] for s in reproduce.STAGES][3:] == ["done", "done", "done"]
    redone = {"pipeline": scores(out), "forced": forced_scores(out / "run", root / "copy-2")}
    return {"out": out, "first": first, "extended": extended, "redone": redone}


def test_an_added_learner_is_evaluated_and_the_others_kept(changed_run):
    extended = changed_run["extended"]
    assert set(changed_run["first"]["learner"]) == {0, 1}
    assert set(extended["pipeline"]["learner"]) == {0, 1, 2}
    assert extended["pipeline"] == extended["forced"]


def test_changed_learner_settings_are_evaluated_afresh(changed_run):
    redone = changed_run["redone"]
    assert redone["pipeline"] != changed_run["extended"]["pipeline"]  # new learners, new scores
    assert redone["pipeline"] == redone["forced"]


def test_reproduce_does_not_depend_on_the_number_of_workers(changed_run, tmp_path: Path):
    two = tmp_path / "two"
    reproduce.run_pipeline(tiny(learners=3, steps_per_unit=80), two, workers=2)
    assert scores(two) == scores(changed_run["out"])
    assert report_numbers(two) == report_numbers(changed_run["out"])
