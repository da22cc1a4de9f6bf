"""The commands a report names to add what its folder lacks (reporting/remedies.py): a learner run's
own path in `conbots evaluate`, a play folder's protocol instead (evaluate refuses play folders)."""

from __future__ import annotations

from pathlib import Path

from conbots_cli.cli.app import main
from conbots_cli.reporting.remedies import GENERIC, remedies_for
from conbots_cli.reporting.sections.evaluation import no_retention, no_skill_alone


def test_a_learner_run_gets_evaluate_with_its_own_path():
    remedies = remedies_for(Path("runs/my run"), {"config": {"env": {"task": "fc"}}})
    assert no_skill_alone(remedies).endswith(
        "add it with `conbots evaluate 'runs/my run' --view skill-alone` (finished evaluations are kept) and report again")
    assert "`conbots evaluate 'runs/my run'` (every view by default)" in no_retention(remedies)
    assert "rerun `conbots evaluate 'runs/my run'` to add them" in remedies.add_references()
    assert "conbots evaluate RUN --view with-demonstration" in GENERIC.add_views(["with-demonstration"])
    recorded = remedies_for(Path("r"), {})
    recorded = type(recorded)(recorded.folder, evaluate_flags=("--view", "under-guidance", "--episodes", "fc=2"))
    assert recorded.add_views(["skill-alone"]).startswith("add it with `conbots evaluate r --view skill-alone --episodes fc=2`")
    assert "run `conbots evaluate r --episodes fc=2` (every view by default)" in recorded.rerun_evaluation()
    assert "rerun `conbots evaluate r --view under-guidance --episodes fc=2` to add them" in recorded.add_references()


def test_a_play_folder_is_told_its_protocol_not_evaluate():
    hidden = remedies_for("study", {"config": {"play": {"retention_teacher": "hidden"}}})
    visible = remedies_for("study", {"config": {"play": {"retention_teacher": "visible"}}})
    for remedies in (hidden, visible):
        for text in (no_skill_alone(remedies), no_retention(remedies), remedies.add_references(),
                     remedies.add_views(["with-demonstration"])):
            assert "conbots evaluate" not in text
    assert "played in the with demonstration view" in no_skill_alone(visible)
    assert "`conbots play --out NEW_FOLDER --view skill-alone`" in no_skill_alone(visible)
    assert "`conbots play --out NEW_FOLDER --view with-demonstration`" in hidden.add_views(["with-demonstration"])


def test_a_report_without_skill_alone_names_a_command_that_works(tmp_path, capsys):
    """The note's command, pasted, adds the view and the next report has it."""
    run = tmp_path / "r"
    assert main(["train-learner", "--out", str(run), "--learners", "2", "--units", "1", "--steps-per-unit", "60"]) == 0
    assert main(["evaluate", str(run), "--view", "with-demonstration,under-guidance", "--episodes", "2"]) == 0
    assert main(["report", str(run)]) == 0
    text = (run / "report" / "report.md").read_text(encoding="utf-8")
    command = f"conbots evaluate {run} --view skill-alone --episodes fc=2"  # the recorded evaluations' episodes
    assert command in text and "conbots evaluate RUN" not in text
    assert main(command.split()[1:]) == 0
    assert main(["report", str(run)]) == 0
    assert "**Not run.**" not in (run / "report" / "report.md").read_text(encoding="utf-8")
    capsys.readouterr()
