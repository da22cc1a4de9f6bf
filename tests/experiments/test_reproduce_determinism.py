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


@pytest.fixture(scope="module")
def changed_run(tmp_path_factory) -> Path:
    """A tiny pipeline, then the same folder with the learners' steps per unit changed."""
    out = tmp_path_factory.mktemp("reproduce") / "one"
    reproduce.run_pipeline(tiny(), out, workers=1)
    first = scores(out)
    result = reproduce.run_pipeline(tiny(steps_per_unit=80), out, workers=1)
    assert [result.status[s] for s in reproduce.STAGES][3:] == ["done", "done", "done"]
    assert scores(out) != first  # new learners, new scores
    return out


def test_changed_learner_settings_are_evaluated_afresh(changed_run: Path, tmp_path: Path):
    """The scores after the change are those of the new snapshots: a forced evaluation of a copy
    of the run folder with the same settings gives the same table."""
    copy = tmp_path / "run"
    shutil.copytree(changed_run / "run", copy)
    evaluate_run(copy, ["fc"], episodes=2, force=True)
    assert pq.read_table(copy / "scores.parquet").to_pydict() == scores(changed_run)


def test_reproduce_does_not_depend_on_the_number_of_workers(changed_run: Path, tmp_path: Path):
    out = tmp_path / "two"
    reproduce.run_pipeline(tiny(steps_per_unit=80), out, workers=2)
    assert scores(out) == scores(changed_run)
    assert report_numbers(out) == report_numbers(changed_run)
