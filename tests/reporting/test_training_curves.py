"""Training curves (conbots plot, the report's appendix) from teacher metrics and learner logs."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from conbots_cli.cli.app import main
from conbots_cli.reporting.training_curves import (
    find_training_logs,
    learner_curves_figure,
    smooth,
    teacher_curves_figure,
    write_training_figures,
)
from conbots_cli.runtime.training_log import TrainingLog, read_training_log


def _learner_run(root, learners=2, units=2, rows=10):
    (root / "learners").mkdir(parents=True)
    teacher = root.parent / "teacher"
    (teacher / "teacher").mkdir(parents=True)
    metrics = [{"iteration": i, "timesteps": 3072 * i, "tracking_similarity": 0.9 + 0.01 * i, "d_expert_accuracy": 0.7,
                "d_generator_accuracy": 0.5, "gail_reward_mean": 0.6, "seconds": 1.0} for i in range(1, 6)]
    metrics[0]["bc_loss_last"] = 0.07
    (teacher / "metrics.jsonl").write_text("".join(json.dumps(m) + "\n" for m in metrics))
    manifest = {"config": {"steps_per_unit": rows * 5}, "teacher": {"spec": str(teacher / "teacher")}}
    (root / "manifest.json").write_text(json.dumps(manifest))
    for learner in range(learners):
        for condition in ("connected", "alone"):
            with TrainingLog(root / "learners" / f"learner-{learner:02d}" / condition / "training.csv") as log:
                for k in range(units * rows):
                    log.write({"unit": k // rows + 1, "steps": 5 * (k + 1), "updates": k + 1, "reward": 0.1 * k,
                               "episode_return": 3.0 if k % 4 == 3 else None, "policy_loss": -k, "grad_norm": 1.0})
    return root


def test_find_logs_from_a_run_a_teacher_folder_and_a_reproduce_folder(tmp_path):
    run = _learner_run(tmp_path / "repro" / "run")
    for folder in (run, tmp_path / "repro"):
        found = find_training_logs(folder)
        assert found.teacher_metrics == tmp_path / "repro" / "teacher" / "metrics.jsonl"
        assert sorted(found.learner_logs) == [(0, "alone"), (0, "connected"), (1, "alone"), (1, "connected")]
    only_teacher = find_training_logs(tmp_path / "repro" / "teacher")
    assert only_teacher.teacher_metrics is not None and not only_teacher.learner_logs


def test_smooth_ignores_missing_cells():
    values = np.array([1.0, np.nan, 3.0, 5.0])
    out = smooth(values, 3)
    assert out[0] == pytest.approx(1.0) and out[1] == pytest.approx(2.0) and out[2] == pytest.approx(4.0)
    assert np.isnan(smooth(np.array([np.nan, np.nan]), 2)).all()


def test_learner_figure_panels_are_the_logged_columns(tmp_path):
    run = _learner_run(tmp_path / "r" / "run")
    logs = {key: read_training_log(path) for key, path in find_training_logs(run).learner_logs.items()}
    fig = learner_curves_figure(logs, steps_per_unit=50)
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert [t.split(" ")[0] for t in titles] == ["reward", "episode", "policy", "gradient"]
    reward = fig.axes[0]
    medians = [line for line in reward.get_lines() if line.get_linewidth() > 1.5]
    assert len(medians) == 2  # one per condition
    assert any(math.isclose(line.get_xdata()[0], 50.0) for line in reward.get_lines() if line.get_linestyle() == ":")
    with pytest.raises(ValueError, match="no values"):
        learner_curves_figure({(0, "alone"): {"steps": [5.0], "reward": [math.nan]}})


def test_teacher_figure_draws_each_metric_group_against_timesteps():
    metrics = [{"iteration": 1, "timesteps": 100, "tracking_similarity": 0.5, "kl": 0.01},
               {"iteration": 2, "timesteps": 200, "tracking_similarity": 0.6, "kl": 0.02}]
    fig = teacher_curves_figure(metrics)
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title().split(" ")[0] for ax in visible] == ["tracking", "KL"]
    assert list(visible[0].get_lines()[0].get_xdata()) == [100.0, 200.0]


def test_plot_command_writes_both_figures(tmp_path, capsys):
    run = _learner_run(tmp_path / "r" / "run")
    assert main(["plot", str(run), "--out", str(tmp_path / "figs")]) == 0
    out = capsys.readouterr().out
    assert (tmp_path / "figs" / "training-teacher.png").stat().st_size > 10_000
    assert (tmp_path / "figs" / "training-learners.png").stat().st_size > 10_000
    assert "wrote" in out and "training-learners.png" in out


def test_plot_command_refuses_a_folder_without_logs(tmp_path, capsys):
    assert main(["plot", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("error:") and "no training log found" in err and len(err.splitlines()) == 1


def test_figures_notes_say_what_is_missing(tmp_path):
    run = _learner_run(tmp_path / "r" / "run")
    (tmp_path / "r" / "teacher" / "metrics.jsonl").unlink()
    figures = write_training_figures(run, tmp_path / "f")
    assert figures.teacher is None and figures.learners is not None
    assert any("no teacher training log" in note for note in figures.notes)


def test_report_appendix_embeds_the_training_figures(tmp_path):
    from conbots_cli.reporting.document import Bullets, Heading, Image
    from conbots_cli.reporting.report import training_appendix

    run = _learner_run(tmp_path / "r" / "run")
    blocks = training_appendix(run, tmp_path / "figures")
    assert isinstance(blocks[0], Heading) and "training curves" in blocks[0].text
    assert [b.path.name for b in blocks if isinstance(b, Image)] == ["training-teacher.png", "training-learners.png"]
    bare = tmp_path / "bare"
    bare.mkdir()
    blocks = training_appendix(bare, tmp_path / "figures2")
    assert not any(isinstance(b, Image) for b in blocks) and isinstance(blocks[-1], Bullets)


def test_a_log_with_one_plotted_column_draws_one_panel():
    """One panel in a 1 × 2 grid: the empty slot hidden, the x axis labelled (this indexed a row
    above the only one before the grid's finishing was shared with the teacher's figure)."""
    from conbots_cli.reporting.training_curves import learner_curves_figure

    fig = learner_curves_figure({(0, "alone"): {"steps": [5, 10, 15], "reward": [0.1, 0.2, 0.3]}})
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert len(fig.axes) == 2 and len(visible) == 1
    assert visible[0].get_xlabel() == "environment steps trained (per learner)"
