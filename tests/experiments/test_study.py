"""``conbots study``: the study file, its cells, a study run on serial and local executors (the
same bytes), each cell a normal learner run, resume cell by cell, the dry run, one-line errors.

Tiny grids (1–2 seeds, 1–2 units of 40 steps, 2 FC episodes); the same study on Ray is in
``tests/experiments/test_study_ray.py``.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest
from pydantic import ValidationError

from conbots_cli.cli import main
from conbots_cli.errors import ConbotsError
from conbots_cli.evaluation.run_evaluation import evaluate_run
from conbots_cli.experiments.study import StudyConfig, cell_config, read_study, run_study, study_cells
from conbots_cli.experiments.study.cells import Cell
from conbots_cli.experiments.study.runner import StudyLayout, population_shares
from conbots_cli.learners.training import train_run
from conbots_cli.runtime.executors import LocalExecutor, SerialExecutor
from error_lines import one_error_line

TINY = """
name = "tiny"
seeds = {seeds}
[run]
teacher = "oracle"
units = {units}
steps_per_unit = 40
[axes]
modality = ["HH", "LL"]
[evaluate]
tasks = ["fc"]
episodes = 2
"""


def write_study(folder: Path, seeds: int = 1, units: int = 1, text: str | None = None) -> Path:
    path = folder / "study.toml"
    path.write_text(text if text is not None else TINY.format(seeds=seeds, units=units), encoding="utf-8")
    return path


CLOCKS = ("timings", "created", "updated", "saved", "seconds")


def without_clocks(data: object) -> object:
    """``data`` without the keys that hold a time (when or how long: they differ between runs)."""
    if isinstance(data, dict):
        return {k: without_clocks(v) for k, v in data.items() if k not in CLOCKS}
    if isinstance(data, list):
        return [without_clocks(v) for v in data]
    return data


def cell_bytes(out: Path) -> dict[str, str]:
    """SHA-256 of every result file of every cell: snapshots (weights; cards without their
    clocks), training logs, evaluation parts and score tables."""
    found = {}
    for path in sorted((out / "cells").rglob("*")):
        if not path.is_file() or path.name == "manifest.json":
            continue
        data = path.read_bytes()
        if path.suffix == ".json":
            data = json.dumps(without_clocks(json.loads(data)), sort_keys=True).encode()
        if path.name in ("training.csv",) or path.suffix in (".safetensors", ".json", ".csv", ".parquet", ".npz"):
            found[str(path.relative_to(out))] = hashlib.sha256(data).hexdigest()
    return found


def test_cells_are_the_product_of_the_axes_in_file_order(tmp_path: Path) -> None:
    study = StudyConfig.model_validate({"axes": {"modality": ["HH", "LL"], "noise_level": [4, 8],
                                                 "setting": [{"noise": "uniform", "seed": 3}]}})
    cells = study_cells(study)
    assert [c.label for c in cells] == [
        "modality-HH__noise_level-4__setting-noise=uniform+seed=3", "modality-HH__noise_level-8__setting-noise=uniform+seed=3",
        "modality-LL__noise_level-4__setting-noise=uniform+seed=3", "modality-LL__noise_level-8__setting-noise=uniform+seed=3",
    ]
    config = cell_config(study, cells[3], tmp_path, tmp_path)
    assert (config.env.coupling.modality, config.env.noise.level, config.env.noise.kind, config.seed) == ("LL", 8.0, "uniform", 3)
    assert config.learners == study.seeds


def test_any_run_config_field_is_an_axis(tmp_path: Path) -> None:
    study = StudyConfig.model_validate({"run": {"units": 2}, "axes": {
        "algo": ["a2c", "sac-greedy"], "objective": ["true-target"], "conditions": [["connected", "alone", "solo"]],
        "steps_per_unit": [30], "task_options.fc.offset": ["random"], "a2c.learning_rate": [0.001]}})
    configs = [cell_config(study, cell, tmp_path, tmp_path) for cell in study_cells(study)]
    assert [c.algo for c in configs] == ["a2c", "sac-greedy"]
    assert configs[0].conditions == ("connected", "alone", "solo") and configs[0].steps_per_unit == 30
    assert configs[0].env.objective == "true-target" and configs[0].env.options_for("fc")["offset"] == "random"
    assert configs[0].params.learning_rate == 0.001


def test_a_teacher_table_is_trained_into_the_study_folder(tmp_path: Path) -> None:
    study = StudyConfig.model_validate({"teachers": {"mine": {"expert": "e.npz"}}, "axes": {"teacher": ["oracle", "mine", "t.zip"]}})
    specs = [cell_config(study, c, tmp_path / "base", tmp_path / "out").teacher for c in study_cells(study)]
    assert specs == ["oracle", str((tmp_path / "out/teachers/mine/teacher").resolve()), str((tmp_path / "base/t.zip").resolve())]


@pytest.mark.parametrize(("text", "expected"), [
    ('seeds = 1\n[axes]\nmodality = ["HH", "XX"]\n', "cell modality=XX: env.coupling.modality"),
    ('seeds = 0\n', "seeds: Input should be greater than or equal to 1"),
    ('sedes = 1\n', "sedes: Extra inputs are not permitted"),
    ('[axes]\nmodality = []\n', "axes: axis 'modality': expected at least one value"),
    ('[axes]\nlearners = [1, 2]\n', "the learners of a cell are the study's seeds"),
    ('[evaluate]\nviews = ["alone"]\n', "unknown view 'alone'"),
    ('[findings]\ncorrection = "bonferroni"\n', "findings.correction"),
    ('[run]\nsteps_per_unit = -3\n', "cell run: steps_per_unit"),
    ('[run]\nunits = 2\n[evaluate]\nunits = [2, 3]\n', "evaluate.units: unit 3 is not trained (cell cell has snapshots of game units 0..2)"),
    ('[evaluate]\nunits = "1,x"\n', "evaluate.units: expected game units: whole numbers >= 0, a comma list"),
])
def test_a_bad_study_file_gives_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, expected: str) -> None:
    path = write_study(tmp_path, text=text)
    assert main(["study", str(path), "--out", str(tmp_path / "out")]) == 2
    line = one_error_line(capsys)
    assert expected in line, line
    assert str(path) in line


def test_population_shares() -> None:
    assert population_shares(10, 4, 2, 64) == 1  # more cells than workers: one population per cell
    assert population_shares(10, 1, 2, 64) == 2  # one cell, two workers: two populations
    assert population_shares(100, 1, 1, 32) == 4  # at most `largest` chains each
    assert population_shares(0, 1, 2, 64) == 0


def test_a_study_is_the_same_on_every_executor_and_each_cell_a_normal_run(tmp_path: Path) -> None:
    path = write_study(tmp_path, seeds=2, units=1)
    study, base = read_study(path)
    serial = run_study(tmp_path / "serial", study, base, SerialExecutor())
    with LocalExecutor(workers=2) as pool:
        local = run_study(tmp_path / "local", study, base, pool)
    assert serial.cells == local.cells == 2 and serial.learner_steps == local.learner_steps == 2 * 2 * 2 * 40
    expected = cell_bytes(tmp_path / "serial")
    assert any(name.endswith("scores.parquet") for name in expected)
    assert cell_bytes(tmp_path / "local") == expected
    # a cell is exactly train-learner + evaluate with its config
    cell = study_cells(study)[1]
    alone = tmp_path / "alone" / "cells" / cell.label
    train_run(alone, cell_config(study, cell, base, tmp_path / "alone"))
    evaluate_run(alone, ["fc"], episodes=2)
    mine = {k: v for k, v in cell_bytes(tmp_path / "alone").items()}
    assert mine == {k: v for k, v in expected.items() if f"/{cell.label}/" in k}


def test_a_study_resumes_cell_by_cell(tmp_path: Path) -> None:
    path = write_study(tmp_path, seeds=1, units=2)
    study, base = read_study(path)
    out = tmp_path / "out"
    first = run_study(out, study, base, SerialExecutor())
    expected = cell_bytes(out)
    again = run_study(out, study, base, SerialExecutor())
    assert (first.cells_skipped, again.cells_skipped, again.learner_steps) == (0, 2, 0)
    # a cell whose last unit and scores are gone (a kill) is redone from its snapshots: same bytes
    layout = StudyLayout(out)
    cell = study_cells(study)[0]
    layout.marker(cell).unlink()
    for stem in (layout.cell_dir(cell) / "learners").rglob("unit-02*"):
        stem.unlink()
    for name in ("scores.parquet", "scores.csv"):
        (layout.cell_dir(cell) / name).unlink()
    resumed = run_study(out, study, base, SerialExecutor())
    assert resumed.cells_skipped == 1 and resumed.learner_steps == 2 * 40
    assert cell_bytes(out) == expected


def test_the_cli_runs_a_study_and_its_dry_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_study(tmp_path)
    assert main(["study", str(path), "--dry-run"]) == 0
    shown = capsys.readouterr().out
    assert "2 cells × 1 seeds" in shown and "modality-HH: 1 learners × 2 conditions" in shown
    assert "µs per learner-step (measured now" in shown and "160 learner-steps" in shown
    assert "evaluated: 4 snapshots × 3 views × 2 fc episodes" in shown  # 1 learner × 2 conditions × units 0-1
    assert "evaluation: 8 snapshots × 3 views × 2 fc episodes" in shown and "ms per snapshot-episode-view" in shown
    assert "of training and evaluation" in shown
    out = tmp_path / "out"
    assert main(["study", str(path), "--out", str(out), "--executor", "serial"]) == 0
    assert (out / "report" / "findings.md").is_file() and (out / "report" / "forest.png").is_file()
    capsys.readouterr()
    assert main(["study", "--list"]) == 0 and capsys.readouterr().out.split() == ["modalities", "robustness"]
    assert main(["study", "--out", str(out)]) == 2
    assert "STUDY is required" in one_error_line(capsys)


def test_the_evaluation_estimate_grows_with_snapshots_episodes_and_views() -> None:
    """The evaluation's cost model: per task, views × (fixed + snapshots × episodes × per
    snapshot-episode-view); the cells spread over the workers. Structure only, no timing."""
    from conbots_cli.experiments.study.estimate import EvaluationCost, evaluation_seconds, parallel_seconds

    costs = {"fc": EvaluationCost("fc", 0.5, 0.01, 0.001, (12, 24), 3, 1.0),
             "wesl": EvaluationCost("wesl", 0.25, 0.02, 0.004, (12, 24), 3, 1.0)}
    base = evaluation_seconds(costs, 60, {"fc": 50}, 3)
    assert base == pytest.approx(3 * (0.5 + 50 * (0.01 + 60 * 0.001)))
    assert evaluation_seconds(costs, 60, {"fc": 100}, 3) > base, "more episodes"
    assert evaluation_seconds(costs, 60, {"fc": 50}, 1) < base < evaluation_seconds(costs, 60, {"fc": 50}, 3) * 2
    assert evaluation_seconds(costs, 120, {"fc": 50}, 3) > base, "more snapshots"
    both = evaluation_seconds(costs, 60, {"fc": 50, "wesl": 26}, 3)
    assert both == pytest.approx(base + 3 * (0.25 + 26 * (0.02 + 60 * 0.004))), "tasks add up"
    assert parallel_seconds([4.0, 4.0, 4.0, 4.0], 2) == 8.0 and parallel_seconds([4.0] * 4, 1) == 16.0
    assert parallel_seconds([5.0, 1.0, 1.0, 1.0], 2) == 5.0, "largest first, to the least busy worker"


def test_the_robustness_dry_run_prints_its_settings_and_both_costs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["robustness", "--out", str(tmp_path / "grid"), "--noise-level", "4,8", "--noise", "normal", "--learners", "1",
            "--report-units", "1", "--steps-per-unit", "20", "--task", "fc", "--episodes", "fc=2", "--dry-run"]
    assert main(args) == 0
    shown = capsys.readouterr().out
    assert "robustness: 2 cells × 1 seeds (conbots robustness)" in shown
    assert "setting-noise=normal+noise_level=4.0+seed=" in shown and "40 learner-steps" in shown
    assert "evaluation: 4 snapshots × 2 views × 2 fc episodes" in shown and "of training and evaluation" in shown
    assert not (tmp_path / "grid").exists(), "a dry run writes nothing"


def test_report_and_evaluate_take_a_cell(tmp_path: Path) -> None:
    path = write_study(tmp_path)
    study, base = read_study(path)
    out = tmp_path / "out"
    run_study(out, study, base, SerialExecutor())
    cell = StudyLayout(out).cell_dir(study_cells(study)[0])
    assert main(["report", str(cell)]) == 0
    assert (cell / "report" / "report.md").is_file()


def test_a_missing_teacher_expert_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_study(tmp_path, text='[teachers.mine]\nexpert = "nope.npz"\n[axes]\nteacher = ["mine"]\n')
    assert main(["study", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "teachers.mine.expert: nope.npz not found" in one_error_line(capsys)


def test_cell_label_is_filesystem_safe_and_axis_keys_are_field_names() -> None:
    assert Cell(0, (("env.task_options.fc.offset", "a/b c"),)).label == "offset-a_b_c"
    with pytest.raises(ValidationError, match="expected a run-config field"):
        StudyConfig.model_validate({"axes": {"bad key!": [1]}})


def test_two_cells_with_one_folder_name_are_refused(tmp_path: Path) -> None:
    study = StudyConfig.model_validate({"axes": {"env.noise.level": [4], "noise_level": [4]}})
    assert len(study_cells(study)) == 1
    clash = StudyConfig.model_validate({"axes": {"offset": ["a/b", "a_b"]}})
    with pytest.raises(ConbotsError, match="same folder name"):
        from conbots_cli.experiments.study import plan_study
        plan_study(clash, tmp_path, tmp_path)


class RecordingExecutor(SerialExecutor):
    """The serial executor, recording the kind of every unit of work in the order it ran."""

    def __init__(self) -> None:
        super().__init__()
        self.ran: list[tuple[str, str]] = []

    def run(self, fn, tasks, on_event=None):  # type: ignore[no-untyped-def]
        for index, result in super().run(fn, tasks, on_event):
            task = tasks[index]
            owner = getattr(task, "name", "") or getattr(task, "cell", "") or Path(getattr(task, "run_dir", "")).name
            self.ran.append((type(task).__name__, owner))
            yield index, result


def test_a_teacher_is_trained_once_and_only_its_cells_wait_for_it(tmp_path: Path) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "teachers"))
    from test_gail import TINY as TINY_TEACHER, oracle_expert  # a GAIL teacher of a few iterations

    from conbots_cli.data.expert import save_expert_dataset

    save_expert_dataset(oracle_expert(), tmp_path / "expert_HH.npz")
    text = TINY.format(seeds=1, units=1).replace('modality = ["HH", "LL"]', 'teacher = ["oracle", "mine"]\nmodality = ["HH"]')
    text += f"[teachers.mine]\nexpert = \"expert_HH.npz\"\nconfig = {json.dumps(TINY_TEACHER)}\n".replace('": ', '" = ')  # JSON objects as TOML inline tables
    path = write_study(tmp_path, text=text)
    study, base = read_study(path)
    recorder = RecordingExecutor()
    run_study(tmp_path / "out", study, base, recorder)
    kinds = [kind for kind, _ in recorder.ran]
    assert kinds.count("TeacherWork") == 1
    oracle_cell = [i for i, (k, o) in enumerate(recorder.ran) if k == "PopulationJob" and o.startswith("teacher-oracle")]
    mine_cell = [i for i, (k, o) in enumerate(recorder.ran) if k == "PopulationJob" and o.startswith("teacher-mine")]
    teacher = kinds.index("TeacherWork")
    # the oracle cell was queued at the start, beside the teacher; the other cell only once its teacher was trained
    assert teacher == 0 and oracle_cell == [1] and mine_cell == [2]
    manifest = json.loads((tmp_path / "out/cells/teacher-mine__modality-HH/manifest.json").read_text())
    assert manifest["teacher"]["spec"] == str((tmp_path / "out/teachers/mine/teacher").resolve())
    again = RecordingExecutor()
    run_study(tmp_path / "out", study, base, again)
    assert again.ran == [], "every cell finished: nothing runs again, the teacher neither"



def test_the_correction_across_the_grid_is_holms_or_bhs_and_named() -> None:
    from conbots_cli.analysis.valid_tests import benjamini_hochberg, holm
    from conbots_cli.experiments.study.findings import correct

    p = [0.01, 0.02, 0.03, None, 0.5]
    estimates = [0.2, -0.1, 0.3, 0.1, 0.0]

    def rows() -> list[dict]:
        return [{"effect": {"p_value": q, "estimate": e}} for q, e in zip(p, estimates)]

    for method, function, name in (("holm", holm, "Holm"), ("bh", benjamini_hochberg, "Benjamini–Hochberg")):
        found = rows()
        correct(found, method)
        expected = function([float("nan") if q is None else q for q in p])
        assert [r["effect"]["p_adjusted"] for r in found][:3] == pytest.approx(list(expected[:3]))
        assert found[3]["effect"]["p_adjusted"] is None and found[3]["effect"]["direction"] == "cannot be tested"
        assert all(r["effect"]["correction"].startswith(name) for r in found)
    holm_rows = rows()
    correct(holm_rows, "holm")  # Holm: 0.04, 0.06, 0.06, -, 0.5
    assert [r["effect"]["direction"] for r in holm_rows] == ["helped", "no detectable difference", "no detectable difference",
                                                             "cannot be tested", "no detectable difference"]
    bh_rows = rows()
    correct(bh_rows, "bh")  # BH: 0.04, 0.04, 0.04, -, 0.5
    assert [r["effect"]["direction"] for r in bh_rows][:3] == ["helped", "hurt", "helped"]


def test_report_on_a_study_writes_the_findings_table_with_the_cells_own_numbers(tmp_path: Path) -> None:
    path = write_study(tmp_path, seeds=3, units=2)
    study, base = read_study(path)
    out = tmp_path / "out"
    run_study(out, study, base, SerialExecutor())
    assert main(["report", str(out), "--out", str(tmp_path / "findings")]) == 0
    names = sorted(p.name for p in (tmp_path / "findings").iterdir())
    assert names == ["findings.html", "findings.json", "findings.md", "forest.png"]
    findings = json.loads((tmp_path / "findings" / "findings.json").read_text())
    assert findings["correction"]["name"] == "Holm (family-wise error)"
    assert findings["views"] == {"learned": "skill-alone", "effect": "skill-alone", "reliance": "with-demonstration − skill-alone"}
    assert [r["cell"] for r in findings["rows"]] == ["modality-HH", "modality-LL"] and findings["cells_missing"] == []
    for row in findings["rows"]:
        assert set(row["learned"]) == {"connected", "alone"} and row["learned"]["alone"]["view"] == "skill-alone"
        assert row["effect"]["view"] == "skill-alone" and row["reliance"]["view"] == "with-demonstration − skill-alone"
    # the same numbers as the cell's own report (its answer, skill alone)
    cell = out / "cells" / "modality-LL"
    assert main(["report", str(cell)]) == 0
    answer = json.loads((cell / "report" / "report.json").read_text())["answer"]
    assert answer["view"] == "skill-alone"
    effect, row = answer["tasks"][0]["teacher_effect"], findings["rows"][1]
    assert (row["effect"]["estimate"], row["effect"]["p_value"]) == (effect["estimate"], effect["p_value"])
    assert row["learned"]["alone"]["verdict"] == answer["tasks"][0]["learned"]["alone"]["verdict"]
    markdown = (tmp_path / "findings" / "findings.md").read_text()
    assert "p holm" in markdown and "skill-alone" in markdown and "forest.png" in markdown


def test_the_robustness_preset_is_the_papers_grid() -> None:
    from conbots_cli.experiments.robustness import RobustnessConfig
    from conbots_cli.experiments.study.presets import preset_path
    from conbots_cli.experiments.study.robustness import grid_of, robustness_study

    study, _ = read_study(preset_path("robustness"))
    assert grid_of(study).to_data() == RobustnessConfig().to_data()
    assert study == robustness_study(RobustnessConfig())
    assert len(study_cells(study)) == 8 and study.seeds == 10 and study.evaluate.views == ("skill-alone", "under-guidance")


def test_conbots_robustness_is_the_robustness_study_byte_for_byte(tmp_path: Path) -> None:
    """conbots robustness (serial) and the same grid as a study file (2 local processes):
    robustness.{json,csv,md,png}, the tidy scores and the findings are the same bytes (2 levels ×
    2 types × 2 conditions × 2 learners, 2 units of 40 steps). One engine: the same study folder."""
    grid = {"levels": [4, 10], "noise_types": ["normal", "uniform"], "learners": 2, "report_units": [1, 2],
            "steps_per_unit": 40, "episodes": {"fc": 3, "wesl": 2}}
    assert main(["robustness", "--out", str(tmp_path / "command"), "--noise-level", "4,10", "--noise", "normal,uniform",
                 "--learners", "2", "--report-units", "1,2", "--steps-per-unit", "40", "--episodes", "fc=3,wesl=2",
                 "--executor", "serial"]) == 0
    lines = ["[robustness]"] + [f"{key} = {json.dumps(value).replace(': ', ' = ')}" for key, value in grid.items()]
    path = write_study(tmp_path, text="\n".join(lines) + "\n")
    assert main(["study", str(path), "--out", str(tmp_path / "study"), "--workers", "2"]) == 0
    for name in ("robustness.json", "robustness.csv", "robustness.md", "robustness.png", "scores.csv", "scores.parquet"):
        assert (tmp_path / "study" / "robustness" / name).read_bytes() == (tmp_path / "command" / "robustness" / name).read_bytes(), name
    assert cell_bytes(tmp_path / "study") == cell_bytes(tmp_path / "command")
    assert (tmp_path / "study" / "report" / "findings.json").read_bytes() != b""
    findings = [json.loads((tmp_path / folder / "report" / "findings.json").read_text())["rows"] for folder in ("study", "command")]
    assert findings[0] == findings[1]


def test_the_modalities_preset_is_the_example_and_its_grid_is_the_issues() -> None:
    from conbots_cli.experiments.study.presets import preset_path

    example = Path(__file__).resolve().parents[2] / "examples" / "studies" / "modalities.toml"
    assert preset_path("modalities").read_text() == example.read_text()
    study, base = read_study(example)
    configs = [cell_config(study, cell, base, base) for cell in study_cells(study)]
    assert [c.env.coupling.modality for c in configs] == ["HH", "HL", "LH", "LL"]
    assert {(c.learners, c.conditions, c.units, c.teacher) for c in configs} == {(5, ("connected", "alone"), 5, "oracle")}


@pytest.mark.parametrize(("extra", "workers"), [([], None), (["--workers", "2"], 2)])
def test_ray_on_a_cluster_gets_no_worker_count_unless_one_is_given(extra, workers, tmp_path, monkeypatch, capsys):
    """`--executor ray --address …` without --workers must not pass the default worker count on: the
    executor refuses --workers with --address (the cluster's CPUs decide), so every cluster run failed."""
    import conbots_cli.cli.study as study_cli
    from conbots_cli.errors import ConbotsError

    seen = {}

    def fake_executor(name, **options):
        seen.update(name=name, **options)
        raise ConbotsError("stop here")

    monkeypatch.setattr(study_cli, "make_executor", fake_executor)
    study = Path(__file__).resolve().parents[2] / "examples" / "studies" / "modalities.toml"
    assert main(["study", str(study), "--out", str(tmp_path / "s"), "--executor", "ray", "--address", "127.0.0.1:1",
                 *extra]) == 2
    assert "stop here" in capsys.readouterr().err
    assert seen["name"] == "ray" and seen["workers"] == workers and seen["address"] == "127.0.0.1:1"


def test_the_findings_say_which_units_their_areas_run_over() -> None:
    from conbots_cli.experiments.study.findings import _units_sentence

    def findings(spans: list[list[int]], named: list[int] | None) -> dict[str, object]:
        return {"scored_units": named, "rows": [{"effect": {"units": span}} for span in spans] + [{"effect": None}]}

    assert _units_sentence(findings([[1, 5], [1, 5]], None)) == " The areas and means run over game units 1..5."
    assert _units_sentence(findings([[4, 5]], [4, 5])) == " The areas and means run over game units 4..5 (the study's `[evaluate] units`)."
    assert "are 4, 5: the cells hold scores of other units" in _units_sentence(findings([[1, 5]], [4, 5]))
    assert "each cell's scored units" in _units_sentence(findings([[1, 5], [4, 5]], None))
    assert _units_sentence(findings([], None)) == ""
