"""The robustness grid: config, cells and seeds, tables and summary, resume after a kill, CLI.

The grid runs as a study (``experiments/study/robustness.py``): one learner run per noise setting
in ``OUT/cells/``, the tables in ``OUT/robustness/``. Everything here runs on the serial executor
(in this process); the same grid on local processes and on Ray is in ``test_executors.py``.
"""

from __future__ import annotations

import json
import math
import shlex
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from conbots_cli.cli import main
from conbots_cli.runtime.config import build_config
from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.executors import SerialExecutor
from conbots_cli.analysis.paper_numbers import ROBUSTNESS_SUMMARY
from conbots_cli.analysis.robustness_tables import make_row, paper_reference, summarize
from conbots_cli.experiments.robustness import Cell, RobustnessConfig, cell_seeds, config_digest, setting_seed
from conbots_cli.experiments.study.robustness import run_robustness
from conbots_cli.experiments.study.runner import StudyLayout
from error_lines import one_error_line

TABLES = ("robustness.json", "robustness.csv", "robustness.md", "robustness.png", "scores.parquet", "scores.csv")


def tiny(**changes: object) -> RobustnessConfig:
    """A grid small enough for the default suite: 2 levels × normal × 2 conditions × 1 learner,
    2 units of 40 steps, 3 FC and 2 WESL episodes."""
    data: dict[str, object] = {
        "levels": [4, 10],
        "noise_types": ["normal"],
        "learners": 1,
        "report_units": [1, 2],
        "steps_per_unit": 40,
        "episodes": {"fc": 3, "wesl": 2},
    }
    data.update(changes)
    return RobustnessConfig.model_validate(data)


def read_tables(folder: Path) -> dict[str, bytes]:
    """The grid's tables (in ``OUT/robustness/``), as bytes."""
    return {name: (folder / "robustness" / name).read_bytes() for name in TABLES}


def run_sweep(out: Path, config: RobustnessConfig, executor: object = None, **options: object):  # type: ignore[no-untyped-def]
    """``conbots robustness``'s engine on the serial executor (the findings left out: not what these tests check)."""
    return run_robustness(out, config, executor or SerialExecutor(), findings=False, **options)  # type: ignore[arg-type]


def settings_done(out: Path) -> int:
    """Settings (study cells) whose training and evaluation are finished."""
    return len(list((out / "progress").glob("*.json")))


# --------------------------------------------------------------------------------------------
# Config


def test_defaults_are_the_papers_grid() -> None:
    config = RobustnessConfig()
    assert config.levels == (4.0, 6.0, 8.0, 10.0)
    assert config.noise_types == ("normal", "uniform")
    assert config.conditions == ("connected", "alone")
    assert config.learners == 10
    assert config.report_units == (4, 5) and config.units == 5
    assert config.tasks == ("fc", "wesl") and config.train_task == "fc"
    assert config.coupling.modality == "LH"
    assert config.steps_per_unit == 1500
    cells = config.cells()
    assert len(cells) == 4 * 2 * 2 * 10 == len(set(cells))


def test_example_file_is_the_default_grid() -> None:
    example = Path(__file__).resolve().parents[2] / "examples" / "robustness.toml"
    from_file = build_config(RobustnessConfig, example).resolved()
    assert from_file == RobustnessConfig().resolved()
    assert from_file.episodes == {"fc": 50, "wesl": 26}
    assert config_digest(from_file, "oracle") == config_digest(RobustnessConfig().resolved(), "oracle")


def test_config_file_and_flags(tmp_path: Path) -> None:
    path = tmp_path / "grid.toml"
    path.write_text(
        'levels = [4, 8]\nnoise_types = ["uniform"]\nreport_units = [2, 3]\nlearners = 3\n'
        '[episodes]\nfc = 7\n[coupling]\nmodality = "hh"\n',
        encoding="utf-8",
    )
    config = build_config(RobustnessConfig, path, **{"learners": 2, "conditions": "not-connected,connected", "seed": None})
    assert config.levels == (4.0, 8.0) and config.noise_types == ("uniform",)
    assert config.units == 3, "units default to the last reported unit"
    assert config.learners == 2, "a flag overrides the file"
    assert config.conditions == ("connected", "alone"), "'not-connected' is an alias of 'alone'"
    assert config.episodes == {"fc": 7} and config.coupling.modality == "HH"
    assert build_config(RobustnessConfig, None, levels="4, 6.5").levels == (4.0, 6.5)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"report_units": "4,9", "units": 5}, "report unit 9 is after the last trained unit 5"),
        ({"levels": "4,4"}, "listed twice"),
        ({"levels": "0,4"}, "expected a finite number > 0"),
        ({"noise_types": "uniform-redraw"}, "expected normal or uniform"),
        ({"conditions": "together"}, "conditions"),
        ({"episodes": {"letters": 3}}, "not in tasks"),
        ({"learners": 0}, "learners"),
        ({"stray": 1}, "stray"),
    ],
)
def test_invalid_configs_are_one_line_errors(overrides: dict[str, object], message: str) -> None:
    with pytest.raises(ConbotsError) as info:
        build_config(RobustnessConfig, None, **overrides)
    assert message in str(info.value) and "\n" not in str(info.value)


# --------------------------------------------------------------------------------------------
# Seeds and identity


def test_cell_seeds_depend_on_the_config_seed_and_coordinates_only() -> None:
    small = RobustnessConfig(levels=(8.0,), noise_types=("uniform",), learners=3)
    large = RobustnessConfig(learners=10)
    cell = Cell("uniform", 8.0, "alone", 2)
    assert cell_seeds(small, cell) == cell_seeds(large, cell)
    assert cell_seeds(RobustnessConfig(seed=1), cell) != cell_seeds(large, cell)
    # paired design inside a setting, independent learners across settings
    twin = Cell("uniform", 8.0, "connected", 2)
    assert cell_seeds(large, twin)["init"] == cell_seeds(large, cell)["init"]
    assert cell_seeds(large, Cell("normal", 8.0, "alone", 2))["init"] != cell_seeds(large, cell)["init"]
    assert cell_seeds(large, Cell("uniform", 6.0, "alone", 2))["init"] != cell_seeds(large, cell)["init"]
    seeds = {setting_seed(0, kind, level) for kind in ("normal", "uniform") for level in (4, 6, 8, 10)}
    assert len(seeds) == 8
    assert setting_seed(0, "normal", 4) == setting_seed(0, "normal", 4.0)


def test_digest_ignores_the_grids_extent_but_not_what_a_cell_computes() -> None:
    base = config_digest(RobustnessConfig(), "oracle")
    assert config_digest(RobustnessConfig(levels=(4.0,), learners=2, conditions=("alone",), noise_types=("normal",)), "oracle") == base
    assert config_digest(RobustnessConfig(steps_per_unit=1000), "oracle") != base
    assert config_digest(RobustnessConfig(report_units=(3, 5)), "oracle") != base
    assert config_digest(RobustnessConfig(), "another-teacher") != base


# --------------------------------------------------------------------------------------------
# Tables


def test_summary_reproduces_the_papers_numbers_from_its_tables() -> None:
    reference = paper_reference()["tasks"]
    for task, decimals in (("fc", 2), ("wesl", 3)):
        summary = reference[task]["recomputed_summary"]
        printed = ROBUSTNESS_SUMMARY[task]
        assert summary["rows"] == 16 and summary["connected_better"] == 16
        improvement = summary["improvement"]
        # the paper prints the mean difference in percent, truncated to one decimal
        assert math.floor(improvement["mean"] * 1000) / 10 == pytest.approx(printed["mean_improvement_pct"])
        assert round(improvement["sd"], decimals) == pytest.approx(printed["sd"]), "population SD, as the paper"
        assert improvement["min"] * 100 == pytest.approx(printed["min_improvement_pct"])
    assert reference["fc"]["recomputed_summary"]["improvement"]["max"] == pytest.approx(0.39)
    # Table 5's largest difference is 0.75 - 0.54 = 0.21; the text prints 20.1 %
    assert reference["wesl"]["recomputed_summary"]["improvement"]["max"] == pytest.approx(0.21)
    assert reference["wesl"]["recomputed_summary"]["max_at"] == {"noise_level": 6.0, "noise_type": "normal", "unit": 5}


def test_row_by_hand() -> None:
    alone = [(0.2, 10.0), (0.4, 8.0), (0.3, 9.0)]
    connected = [(0.5, 5.0), (0.7, 3.0)]
    row = make_row("fc", 6.0, "uniform", 4, alone, connected)
    assert (row.n_alone, row.n_connected) == (3, 2)
    assert row.mean_alone == pytest.approx(0.3) and row.mean_connected == pytest.approx(0.6)
    assert row.improvement == pytest.approx(0.3)
    assert row.relative_improvement_pct == pytest.approx(100.0)
    assert row.distance_alone == pytest.approx(9.0) and row.distance_connected == pytest.approx(4.0)
    assert row.sd_alone == pytest.approx(0.1)
    welch = sps.ttest_ind([0.5, 0.7], [0.2, 0.4, 0.3], equal_var=False)
    assert row.p_value == pytest.approx(welch.pvalue)
    # one learner per condition: no test; a not connected mean below 0.01: no ratio
    single = make_row("fc", 6.0, "uniform", 4, [(0.005, 30.0)], [(0.2, 10.0)])
    assert math.isnan(single.p_value) and math.isnan(single.relative_improvement_pct)
    assert single.improvement == pytest.approx(0.195)
    only_one_condition = make_row("fc", 6.0, "uniform", 4, [], [(0.2, 10.0)])
    assert math.isnan(only_one_condition.improvement)
    assert summarize([only_one_condition])["rows"] == 0


# --------------------------------------------------------------------------------------------
# A grid cell is a chain of train-learner, scored by evaluate


def test_a_cell_is_learner_i_of_train_learner_then_evaluate(tmp_path: Path) -> None:
    """A grid cell gives bit for bit what ``train-learner --seed <setting seed>`` + ``evaluate``
    give for its learner: its setting's study cell is that learner run."""
    import pyarrow.parquet as pq

    from conbots_cli.evaluation.run_evaluation import evaluate_run
    from conbots_cli.learners.training import train_run

    config = tiny(levels=[6], tasks=["fc"], episodes={"fc": 3}, steps_per_unit=30, learners=2)
    run_sweep(tmp_path / "grid", config)
    cell = Cell("normal", 6.0, "connected", 1)
    learner_config = config.learner_config(cell)
    assert learner_config.seed == setting_seed(config.seed, "normal", 6.0) == cell_seeds(config, cell)["setting"]
    run = tmp_path / "run"
    train_run(run, learner_config)
    evaluate_run(run, ["fc"], episodes=3, views=["under-guidance"], seed=config.eval_seed)
    mine = pq.read_table(run / "scores.parquet").to_pylist()
    grid = pq.read_table(tmp_path / "grid" / "robustness" / "scores.parquet").to_pylist()
    for unit in (1, 2):
        rows = sorted((r for r in mine if r["learner"] == 1 and r["unit"] == unit), key=lambda r: r["episode"])
        theirs = sorted((r for r in grid if (r["learner"], r["condition"], r["unit"], r["coupling"]) == (1, "connected", unit, "teacher")),
                        key=lambda r: r["episode"])
        assert [r["similarity"] for r in rows] == [r["similarity"] for r in theirs]
        assert [r["distance"] for r in rows] == [r["distance"] for r in theirs]
        assert {r["steps"] for r in theirs} == {30 * unit}
        assert {r["seed"] for r in theirs} == {cell_seeds(config, cell)["init"]}


def test_cells_are_scored_at_the_report_units_only(tmp_path: Path) -> None:
    """The tables use the report units only, so the cells' evaluation scores no other; their
    reports say so, and ``conbots evaluate CELL`` adds the rest."""
    import pyarrow.parquet as pq

    from conbots_cli.evaluation.run_evaluation import evaluate_run
    from conbots_cli.reporting.report import build_report

    run_sweep(tmp_path / "grid", tiny(levels=[6], tasks=["fc"], episodes={"fc": 2}, units=3, report_units=[3], steps_per_unit=20))
    (cell,) = (tmp_path / "grid" / "cells").iterdir()
    assert set(pq.read_table(cell / "scores.parquet").column("unit").to_pylist()) == {3}
    assert any(note.startswith("scored at game units 3 of the run's 1..3") for note in build_report(cell).notes)
    added = evaluate_run(cell, ["fc"], views=["skill-alone", "under-guidance"], episodes=2)
    assert (added.evaluated, added.skipped) == (2 * 2 * 2, 2 * 2)  # units 1, 2 of the 2 chains in 2 views added
    assert set(pq.read_table(cell / "scores.parquet").column("unit").to_pylist()) == {1, 2, 3}


def test_a_missing_teacher_fails_before_any_work(tmp_path: Path) -> None:
    with pytest.raises(ConbotsError, match="nowhere"):
        run_sweep(tmp_path / "out", tiny(teacher=str(tmp_path / "nowhere")))
    assert not (tmp_path / "out" / "cells").exists()


# --------------------------------------------------------------------------------------------
# Grids: outputs, resume, idempotence


class Killed(Exception):
    """Stands for the driver being killed after some cells."""


def test_killed_sweep_resumes_to_the_same_tables(tmp_path: Path) -> None:
    config = tiny(levels=[4, 6, 10])
    clean = run_sweep(tmp_path / "clean", config)
    assert clean.cells_total == 6 and clean.study.cells == 3 and clean.cells_skipped == 0
    for path in clean.outputs:
        assert path.is_file() and path.stat().st_size > 0

    done: list[object] = []

    def kill_after_two(cell: object) -> None:
        done.append(cell)
        if len(done) == 2:
            raise Killed

    with pytest.raises(Killed):
        run_sweep(tmp_path / "killed", config, on_cell=kill_after_two)
    assert settings_done(tmp_path / "killed") == 2
    assert not (tmp_path / "killed" / "robustness" / "robustness.json").exists(), "no tables from an unfinished grid"
    resumed = run_sweep(tmp_path / "killed", config)
    assert (resumed.study.cells_skipped, resumed.cells_skipped) == (2, 4)
    assert resumed.study.learner_steps <= 2 * 2 * 40, "at most the unfinished setting trains (its snapshots may be there)"
    assert read_tables(tmp_path / "killed") == read_tables(tmp_path / "clean")

    again = run_sweep(tmp_path / "killed", config)
    assert again.study.learner_steps == 0 and again.cells_skipped == 6, "finished settings are skipped"
    assert read_tables(tmp_path / "killed") == read_tables(tmp_path / "clean")
    manifest = json.loads(StudyLayout(tmp_path / "killed").manifest.read_text(encoding="utf-8"))
    assert [e["cells_done"] for e in manifest["executions"]] == [2, 3, 3]

    # a lost snapshot is retrained, and only it; a lost evaluation part is scored again: the same tables
    setting = sorted((tmp_path / "killed" / "cells").iterdir())[0]
    for path in (setting / "learners" / "learner-00" / "alone").glob("unit-02.*"):
        path.unlink()
    next(iter(sorted((setting / "evaluations").rglob("unit-01.npz")))).unlink()
    (tmp_path / "killed" / "progress" / f"{setting.name}.json").unlink()
    repaired = run_sweep(tmp_path / "killed", config)
    assert repaired.cells_skipped == 4 and repaired.study.learner_steps == 40
    assert read_tables(tmp_path / "killed") == read_tables(tmp_path / "clean")

    # growing the grid keeps the finished settings (their seeds do not depend on the grid's extent)
    grown = run_sweep(tmp_path / "killed", tiny(levels=[4, 6, 8, 10]))
    assert (grown.cells_skipped, grown.cells_total) == (6, 8)
    tables = json.loads((tmp_path / "killed" / "robustness" / "robustness.json").read_text(encoding="utf-8"))
    clean_tables = json.loads((tmp_path / "clean" / "robustness" / "robustness.json").read_text(encoding="utf-8"))
    kept = [row for row in tables["rows"] if row["noise_level"] != 8.0]
    assert kept == clean_tables["rows"]


def test_outputs_have_the_papers_table_form(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    from conbots_cli.evaluation.scores import SCORE_COLUMNS

    config = tiny(noise_types=["normal", "uniform"], learners=2)
    summary = run_sweep(tmp_path / "out", config)
    tables = json.loads((tmp_path / "out" / "robustness" / "robustness.json").read_text(encoding="utf-8"))
    rows = tables["rows"]
    assert len(rows) == 2 * 2 * 2 * 2  # tasks × levels × types × units
    assert [(r["task"], r["noise_level"], r["noise_type"], r["unit"]) for r in rows[:4]] == [
        ("fc", 4.0, "normal", 1), ("fc", 4.0, "normal", 2), ("fc", 4.0, "uniform", 1), ("fc", 4.0, "uniform", 2),
    ]
    assert all(r["n_alone"] == 2 and r["n_connected"] == 2 for r in rows)
    # rows by hand from each setting's learner run (its own scores table, as conbots evaluate wrote it)
    manifest = json.loads(StudyLayout(tmp_path / "out").manifest.read_text(encoding="utf-8"))
    runs = {(c["values"]["setting"]["noise"], float(c["values"]["setting"]["noise_level"])): tmp_path / "out" / c["folder"]
            for c in manifest["cells"]}
    assert len(runs) == 4
    for row in rows[:3]:
        table = pq.read_table(runs[(row["noise_type"], row["noise_level"])] / "scores.parquet").to_pylist()
        values = {}
        for condition in ("alone", "connected"):
            per_learner = [np.mean([r["similarity"] for r in table if (r["task"], r["unit"], r["condition"], r["learner"], r["coupling"])
                                    == (row["task"], row["unit"], condition, learner, "teacher")]) for learner in range(2)]
            values[condition] = float(np.mean(per_learner))
        assert row["mean_alone"] == pytest.approx(values["alone"], abs=1e-15)
        assert row["improvement"] == pytest.approx(values["connected"] - values["alone"], abs=1e-15)
    fc_rows = [row for row in rows if row["task"] == "fc"]
    improvements = [row["improvement"] for row in fc_rows]
    assert summary.summary["fc"]["improvement"]["mean"] == pytest.approx(np.mean(improvements))
    assert summary.summary["fc"]["improvement"]["sd"] == pytest.approx(np.std(improvements))
    csv_lines = (tmp_path / "out" / "robustness" / "robustness.csv").read_text(encoding="utf-8").splitlines()
    assert csv_lines[0].startswith("task,noise_level,noise_type,unit,n_alone,n_connected,mean_alone,mean_connected")
    assert len(csv_lines) == 1 + len(rows)
    markdown = (tmp_path / "out" / "robustness" / "robustness.md").read_text(encoding="utf-8")
    assert "| noise level | noise type | game unit | not connected | connected |" in markdown
    guided = "under guidance (as trained: the spring acts on connected learners)"
    assert f"FC, {guided} (the paper's Table 4)" in markdown and f"WESL, {guided} (the paper's Table 5)" in markdown
    assert "## FC, skill alone (no spring, teacher hidden)" in markdown
    assert markdown.index("skill alone (no spring") < markdown.index(f"FC, {guided}")  # the primary view first
    assert "paper, as printed" in markdown and "![improvement heat map, by view](robustness.png)" in markdown
    assert (tmp_path / "out" / "robustness" / "robustness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    # the tidy per-episode table: the schema of conbots evaluate plus the setting
    scores = pq.read_table(tmp_path / "out" / "robustness" / "scores.parquet")
    assert tuple(scores.column_names) == SCORE_COLUMNS
    assert scores.num_rows == 2 * len(config.cells()) * 2 * (3 + 2)  # views × cells × units × (FC + WESL episodes)
    assert set(scores.column("coupling").to_pylist()) == {"teacher", "none-hidden"}
    table = scores.to_pylist()
    first = rows[0]
    per_learner = {}
    for entry in table:
        if (entry["task"], entry["noise_level"], entry["noise"], entry["unit"], entry["condition"], entry["coupling"]) == (
            first["task"], first["noise_level"], first["noise_type"], first["unit"], "alone", "teacher"
        ):
            per_learner.setdefault(entry["learner"], []).append(entry["similarity"])
    assert sorted(per_learner) == [0, 1]
    assert float(np.mean([np.mean(v) for v in per_learner.values()])) == pytest.approx(first["mean_alone"], abs=1e-15)
    assert {entry["steps"] for entry in table if entry["unit"] == 2} == {80}


def test_skill_alone_is_scored_beside_guidance_which_keeps_its_numbers(tmp_path: Path) -> None:
    """Both views on the same cells; the under-guidance tables are those of a grid without the
    skill-alone view, and a grid asked for skill-alone later evaluates it without training again."""
    both = run_sweep(tmp_path / "both", tiny())
    guided_only = run_sweep(tmp_path / "guided", tiny(skill_alone=False))
    tables = json.loads((tmp_path / "both" / "robustness" / "robustness.json").read_text(encoding="utf-8"))
    alone = json.loads((tmp_path / "guided" / "robustness" / "robustness.json").read_text(encoding="utf-8"))
    assert list(tables["views"]) == ["skill-alone", "under-guidance"] and list(alone["views"]) == ["under-guidance"]
    assert tables["rows"] == alone["rows"] == tables["views"]["under-guidance"]["rows"]
    assert tables["summary"] == alone["summary"] == both.summary == guided_only.summary
    skill = tables["views"]["skill-alone"]["rows"]
    assert [(r["task"], r["unit"]) for r in skill] == [(r["task"], r["unit"]) for r in tables["rows"]]
    connected = [(a["mean_connected"], b["mean_connected"]) for a, b in zip(skill, tables["rows"])]
    assert any(x != y for x, y in connected)  # the spring and the teacher's cursor are gone
    # the same folder asked for skill-alone later: each setting's run is evaluated again, not trained
    later = run_sweep(tmp_path / "guided", tiny())
    assert later.cells_skipped == 0 and later.study.learner_steps == 0
    again = json.loads((tmp_path / "guided" / "robustness" / "robustness.json").read_text(encoding="utf-8"))
    assert again["rows"] == alone["rows"] and again["views"]["skill-alone"]["rows"] == skill


def test_conbots_report_reads_the_sweep(tmp_path: Path) -> None:
    """The grid's scores table is the input of the report's robustness section; the grid's folder
    stands for its tables folder."""
    from conbots_cli.reporting.report import robustness_section
    from conbots_cli.reporting.sections.robustness import find_robustness

    config = tiny(learners=2)
    run_sweep(tmp_path / "out", config)
    assert find_robustness(tmp_path / "run", tmp_path / "out") == tmp_path / "out" / "robustness"
    blocks, data = robustness_section(tmp_path / "out")
    assert len(data["rows"]) == 2 * 2 * 2  # tasks × levels × units
    tables = json.loads((tmp_path / "out" / "robustness" / "robustness.json").read_text(encoding="utf-8"))
    for row in data["rows"]:
        mine = next(
            r for r in tables["rows"]
            if (r["task"], r["noise_level"], r["noise_type"], r["unit"]) == (row["task"], row["noise_level"], row["noise"], row["unit"])
        )
        assert (row["n_connected"], row["n_alone"]) == (mine["n_connected"], mine["n_alone"]) == (2, 2)
        # with two learners the median of the per-learner scores is their mean
        assert row["median_alone"] == pytest.approx(mine["mean_alone"], abs=1e-12)
        assert row["median_connected"] == pytest.approx(mine["mean_connected"], abs=1e-12)
    # a grid inside a run folder (RUN/robustness) is found by the run's report
    nested = tmp_path / "run" / "robustness"
    import shutil

    shutil.copytree(tmp_path / "out", nested)
    assert find_robustness(tmp_path / "run", None) == nested / "robustness"


def test_a_folder_of_the_previous_release_is_read_by_report_and_refused_by_robustness(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The previous release wrote its tables at the top of OUT beside manifest.json (format
    conbots-robustness) and one file per learner in cells/: conbots report still reads its table;
    conbots robustness refuses to resume it, in one line saying how to rerun."""
    from conbots_cli.reporting.report import robustness_section
    from conbots_cli.reporting.sections.robustness import find_robustness

    run_sweep(tmp_path / "new", tiny())
    old = tmp_path / "old"
    (old / "cells").mkdir(parents=True)
    for name in TABLES:  # the same files the old sweep wrote at its top level
        (old / name).write_bytes((tmp_path / "new" / "robustness" / name).read_bytes())
    (old / "manifest.json").write_text(json.dumps({"format": "conbots-robustness", "format_version": 1}), encoding="utf-8")
    (old / "cells" / "normal-L4-alone-learner-00-0123456789ab.json").write_text("{}", encoding="utf-8")
    assert find_robustness(tmp_path / "run", old) == old
    from_old, from_new = robustness_section(old)[1], robustness_section(tmp_path / "new")[1]
    assert from_old.pop("source") == str(old / "scores.parquet")
    assert from_new.pop("source") == str(tmp_path / "new" / "robustness" / "scores.parquet")
    assert from_old == from_new
    args = ["robustness", "--out", str(old), "--noise-level", "4", "--noise", "normal", "--learners", "1",
            "--report-units", "1", "--steps-per-unit", "20", "--task", "fc", "--episodes", "fc=2", "--executor", "serial"]
    assert main(args) == 2
    line = one_error_line(capsys)
    assert "earlier release" in line and f"conbots report --robustness {old}" in line and "new --out" in line
    assert main([*args, "--force"]) == 2, "--force does not turn an old folder into a study"
    one_error_line(capsys)
    assert sorted(p.name for p in old.iterdir()) == sorted(["cells", "manifest.json", *TABLES])


def test_another_config_in_the_same_folder_is_refused(tmp_path: Path) -> None:
    run_sweep(tmp_path / "out", tiny())
    with pytest.raises(ConbotsError, match="steps_per_unit: 40 vs 50"):
        run_sweep(tmp_path / "out", tiny(steps_per_unit=50))
    fresh = run_sweep(tmp_path / "out", tiny(steps_per_unit=50), force=True)
    assert fresh.cells_skipped == 0 and fresh.study.learner_steps == 4 * 2 * 50
    assert settings_done(tmp_path / "out") == 2
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine", encoding="utf-8")
    with pytest.raises(ConbotsError, match="not empty"):
        run_sweep(tmp_path / "other", tiny())


def test_unknown_task_fails_before_any_cell_runs(tmp_path: Path) -> None:
    with pytest.raises(ConbotsError, match="nosuchtask"):
        run_sweep(tmp_path / "out", tiny(tasks=["nosuchtask"], episodes={}))
    assert not (tmp_path / "out" / "cells").exists()


# --------------------------------------------------------------------------------------------
# CLI


def test_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = [
        "robustness", "--out", str(tmp_path / "out"), "--noise-level", "4", "--noise", "uniform",
        "--learners", "1", "--report-units", "1", "--steps-per-unit", "30", "--task", "fc",
        "--episodes", "fc=2", "--executor", "serial",
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "improvement of connected over not connected" in out and "2 cells (0 already there; 1 noise setting" in out
    assert (tmp_path / "out" / "robustness" / "robustness.md").is_file()
    assert (tmp_path / "out" / "report" / "findings.md").is_file(), "a grid is a study: its findings table too"
    line = next(text for text in out.splitlines() if text.startswith("next: "))
    command = shlex.split(line.removeprefix("next: ").split("   #")[0])
    assert command[:2] == ["conbots", "report"] and "/cells/setting-" in command[2], line  # a real folder, no RUN
    assert main(command[1:]) == 0 and (Path(command[2]) / "report" / "report.md").is_file()  # it works when pasted
    capsys.readouterr()
    assert main(args) == 0
    assert "2 cells (2 already there; 1 noise setting" in capsys.readouterr().out
    assert main([*args[:-2], "--executor", "threads"]) == 2
    assert "--executor 'threads'" in capsys.readouterr().err
    assert main([*args, "--episodes", "fc"]) == 2
    assert one_error_line(capsys) == "error: --episodes 'fc': expected a whole number >= 1 or TASK=N pairs, e.g. 50 or fc=50,wesl=26"
    assert main([*args[:-2], "--executor", "local", "--address", "auto"]) == 2
    assert one_error_line(capsys) == "error: --address 'auto' is only for --executor ray"


def test_the_sweeps_heat_map_is_the_reports_one_panel_per_noise_type():
    """``robustness.png`` is drawn by the report's heat map (one panel per noise type, significance
    marks), not a second layout with σ and radius on one axis."""
    from conbots_cli.experiments.robustness.render import heatmap_figure

    rows = [
        {"task": task, "noise_type": kind, "noise_level": level, "unit": unit,
         "improvement": 0.1 if kind == "normal" else -0.05, "p_value": 0.0001}
        for task in ("fc", "wesl") for kind in ("normal", "uniform") for level in (4.0, 6.0) for unit in (4, 5)
    ]
    fig = heatmap_figure({"rows": rows, "config": {"levels": [4, 6], "noise_types": ["normal", "uniform"]}, "summary": {}})
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in panels] == ["normal noise", "uniform noise"]
    texts = [t.get_text() for t in panels[0].texts]
    # 2 tasks × 2 levels; the marks are Holm-adjusted over the figure's 16 tests: 16 × 0.0001 = 0.0016
    assert texts.count("+0.10\n**") == 4
    assert "4, 5" in fig._suptitle.get_text()
    assert [t.get_text() for t in panels[0].get_yticklabels()] == ["FC, under guidance", "WESL, under guidance"]
    views = {"skill-alone": {"title": "skill alone", "rows": rows, "summary": {}},
             "under-guidance": {"title": "under guidance", "rows": rows, "summary": {}}}
    labelled = heatmap_figure({"rows": rows, "views": views, "summary": {}})
    ticks = [t.get_text() for t in [ax for ax in labelled.axes if ax.get_title()][0].get_yticklabels()]
    assert ticks == ["FC, skill alone", "WESL, skill alone", "FC, under guidance", "WESL, under guidance"]
    assert "by evaluation view" in labelled._suptitle.get_text()


@pytest.mark.parametrize("engine", ["sb3", "batched"])
def test_progress_counts_every_game_unit_of_every_cell(tmp_path: Path, engine: str) -> None:
    """The units progress moves inside a setting's run (and inside a batched population): one
    report per game unit and grid cell, up to cells × units, before the setting is finished."""
    seen: list[tuple[int, int]] = []
    cells: list[int] = []
    config = tiny(levels=[4], tasks=["fc"], episodes={"fc": 2}, steps_per_unit=20, engine=engine)
    run_sweep(tmp_path / engine, config, on_units=lambda done, total: seen.append((done, total)),
              on_cell=lambda cell: cells.append(len(seen)))
    total = len(config.cells()) * config.units
    assert seen[-1] == (total, total) and [done for done, _ in seen] == sorted(done for done, _ in seen)
    assert len(seen) >= config.units  # more than one step: not a jump from 0 to the end
    assert cells == [total]  # every unit reported before the setting's run is finished


def test_an_sb3_grid_resumes_with_sb3(tmp_path: Path) -> None:
    """A grid trained with --engine sb3 and rerun without --engine keeps its engine (train-learner's rule)."""
    out = tmp_path / "sweep"
    run_sweep(out, tiny(levels=[4], tasks=["fc"], episodes={"fc": 3}, engine="sb3"))
    summary = run_sweep(out, tiny(levels=[4], tasks=["fc"], episodes={"fc": 3}))  # auto
    assert summary.study.learner_steps == 0
    (run,) = (out / "cells").iterdir()
    assert "engine" not in json.loads((run / "manifest.json").read_text())["config"], "sb3: a run's manifest without engine"
    fresh = tmp_path / "fresh"
    run_sweep(fresh, tiny(levels=[4], tasks=["fc"], episodes={"fc": 3}))
    (run,) = (fresh / "cells").iterdir()
    assert json.loads((run / "manifest.json").read_text())["config"]["engine"] == "batched"
    assert read_tables(out)["robustness.json"] != b""


def test_ray_on_a_cluster_gets_no_worker_count_unless_one_is_given(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """As for `conbots study`: ray with --address refuses a worker count, so the default must not be passed on."""
    import conbots_cli.cli.robustness as robustness_cli

    seen: dict[str, object] = {}

    def fake_executor(name: str, **options: object) -> None:
        seen.update(name=name, **options)
        raise ConbotsError("stop here")

    monkeypatch.setattr(robustness_cli, "make_executor", fake_executor)
    args = ["robustness", "--out", str(tmp_path / "out"), "--learners", "1", "--report-units", "1", "--steps-per-unit", "30",
            "--task", "fc", "--episodes", "fc=2", "--executor", "ray", "--address", "127.0.0.1:1"]
    assert main(args) == 2 and "stop here" in capsys.readouterr().err
    assert seen["workers"] is None and seen["address"] == "127.0.0.1:1"
    assert main([*args, "--workers", "2"]) == 2 and "stop here" in capsys.readouterr().err
    assert seen["workers"] == 2
