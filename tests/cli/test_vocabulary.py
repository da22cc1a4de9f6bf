"""One vocabulary across the CLI (docs/cli.md): the test walks every command's options through
typer's click tree, so a new command is checked without being listed here.

It fails on
* a new option name nobody gave a meaning to (add it to CONCEPTS, after checking that no name
  there already means the same: that is the point of the list);
* two names for one meaning (two CONCEPTS entries with the same meaning);
* one name for two meanings: a name whose value type or flag-ness differs between commands
  (``--retention`` used to be a trial count in play and a mode in evaluate), or a different
  default of ``--workers``;
* an old spelling that is still visible, or a hidden option that is not a known old spelling.
"""

from __future__ import annotations

from collections import defaultdict

import pytest

from cli_walk import commands, options, value_type
from conbots_cli.cli.app import main
from conbots_cli.cli.options import DEFAULT_WORKERS

CONCEPTS: dict[str, str] = {
    # the vocabulary decided for the first hour (docs/cli.md)
    "--task": "the task(s) a command runs on",
    "--episodes": "how many evaluation episodes (one count or per task)",
    "--noise": "the learner's visual noise type(s)",
    "--noise-level": "the noise size(s) in board units",
    "--view": "the evaluation view(s): skill-alone, with-demonstration, under-guidance",
    "--retention-trials": "play's retention trials per unit",
    "--workers": "worker processes",
    "--out": "where a command writes (file or folder)",
    "--task-option": "a task's option TASK.KEY=VALUE",
    "--set": "override any config field KEY=VALUE",
    "--config": "a config file",
    # every other name, one meaning each
    "--address": "the Ray cluster's address",
    "--algo": "the learner algorithm",
    "--allow-origin": "an extra web origin play's server accepts",
    "--alpha": "the level of each test",
    "--archive": "a published teacher archive as the pipeline's data",
    "--autostart": "trials start without a click",
    "--calibration": "a recording's calibration to board units",
    "--compare-with": "published archives to compare simulated recordings with",
    "--condition": "one training condition (play's practice condition, replay's choice)",
    "--conditions": "the set of training conditions a run trains",
    "--confirmatory-view": "the view of the confirmatory family",
    "--convergence-unit": "H4's convergence unit per task",
    "--count": "how many episodes to draw",
    "--decimals": "rounding of imported positions",
    "--discriminator-steps": "Adam steps of teacher-card's fresh discriminator",
    "--drop-still": "drop still transitions on import",
    "--effect": "the effect the power is computed for",
    "--engine": "the learners' training engine",
    "--episode": "the index of one episode",
    "--equal-var": "Student's instead of Welch's t-test",
    "--eval-seed": "the seed of the evaluation episodes",
    "--executor": "where a sweep's cells run",
    "--expert": "an expert dataset file",
    "--force": "discard finished work and start over",
    "--dry-run": "print what would run and its estimated cost, run nothing",
    "--list": "list the shipped presets and exit",
    "--location": "H1 and H2's primary test of the mean difference",
    "--format": "the format of the file read",
    "--fps": "steps shown per second",
    "--host": "the address a server listens on",
    "--learner": "the index of one learner",
    "--learners": "learners (seeds) per condition",
    "--letter": "a WESL letter to draw",
    "--max-retries": "reruns of a task whose worker died",
    "--max-steps": "cap on a trial's steps",
    "--min-samples": "the fewest samples of an imported trial",
    "--mixed-correlation": "the mixed model's within-learner terms",
    "--modality": "the coupling modality HH/LL/HL/LH",
    "--mode": "play's mode (learner or pair)",
    "--never": "the H3 code of never crossing",
    "--no-baseline": "no retention trials before the first unit",
    "--no-browser": "do not open a browser",
    "--no-teacher": "do not import an archive's policy",
    "--objective": "what the learners' reward measures",
    "--offset": "the FC offset",
    "--outliers": "the outlier rule",
    "--paired": "paired tests",
    "--pairs": "simulated pairs of subjects",
    "--participant": "the learner's pseudonymous code",
    "--port": "the port a server listens on",
    "--preset": "the pipeline preset",
    "--primary": "which tests give the verdicts",
    "--purpose": "evaluation or training episodes",
    "--recordings": "a recording file",
    "--reference": "the condition every other is compared with",
    "--report-units": "the game units in the tables",
    "--rest": "seconds of rest after a trial",
    "--score-units": "the game units whose snapshots are scored",
    "--robustness": "a robustness sweep's results",
    "--sd-ratio": "the SD ratio H4's power is computed for",
    "--seed": "the seed of the run",
    "--session": "a recording's session",
    "--sims": "simulated runs per n",
    "--snapshots": "teacher versions saved",
    "--step-rate": "physics steps per second",
    "--step-scale": "the learner's step scale c",
    "--steps": "transitions per trial after resampling",
    "--steps-per-unit": "environment steps per game unit",
    "--target": "the power to plan n for",
    "--teacher": "the teacher (oracle, archive or folder)",
    "--teacher-participant": "the code of the person playing the teacher",
    "--threads": "torch threads",
    "--threshold": "H3's threshold per task",
    "--timesteps": "the teacher's training steps in all",
    "--train-task": "the task learners train on",
    "--trial": "the index of one trial",
    "--trials": "practice trials per unit",
    "--trials-per-modality": "simulated trials per modality and pair",
    "--unit": "the index of one game unit",
    "--units": "game units trained",
    "--version": "print the version",
    "--quiet": "no progress output",
}
"""Every visible option name → its one meaning (the list kept in the test)."""

DEPRECATED: dict[str, str] = {
    "--tasks": "--task", "--noise-types": "--noise", "--levels": "--noise-level", "--coupling": "--view",
    "--retention": "--view", "--retention-teacher": "--view", "--eval-noise": "--noise",
    "--eval-noise-level": "--noise-level", "--json": "--out", "--option": "--task-option", "--resume": "--force",
}
"""Old spellings (hidden options) → the name that replaces them (``--resume``: rerunning resumes)."""

ONE_OR_MANY = {"--task", "--view", "--noise", "--noise-level"}
"""Names a command takes once where one value makes sense (replay's task) and repeatedly where
several do (evaluate's tasks, a sweep's noise levels): the same meaning in either form."""
SWEEP_VALUES_AS_TEXT = {"--noise-level"}
"""A sweep's several numbers arrive as text ("4,6"), one value elsewhere as a number."""


def _long(option) -> str:
    return max(option.opts, key=len)


def _by_name():
    found = defaultdict(list)
    for path, command in commands():
        for option in options(command):
            found[_long(option)].append((path, option))
    from cli_walk import root
    for option in options(root()):  # the root's own (--version, --quiet)
        found[_long(option)].append(("", option))
    return found


def test_every_visible_name_has_one_meaning_and_no_meaning_two_names():
    unknown = sorted(f"{name} ({path})" for name, uses in _by_name().items() for path, option in uses
                     if not option.hidden and name not in CONCEPTS)
    assert not unknown, f"options with no meaning in CONCEPTS (add them, after checking none means the same): {unknown}"
    meanings = defaultdict(list)
    for name, meaning in CONCEPTS.items():
        meanings[meaning].append(name)
    assert not {m: n for m, n in meanings.items() if len(n) > 1}, "two names for one meaning"


def test_a_name_takes_the_same_form_in_every_command():
    problems = []
    for name, uses in _by_name().items():
        visible = [(path, option) for path, option in uses if not option.hidden]
        forms = {(value_type(o) if name not in SWEEP_VALUES_AS_TEXT or not o.multiple else "float", o.is_flag,
                  o.multiple if name not in ONE_OR_MANY else None) for _, o in visible}
        if len(forms) > 1:
            problems.append(f"{name}: {sorted(map(str, forms))} in {[path for path, _ in visible]}")
    assert not problems, problems


def test_workers_has_one_default_everywhere():
    defaults = {path: option.default for path, option in _by_name()["--workers"]}
    assert len(defaults) >= 4 and set(defaults.values()) == {DEFAULT_WORKERS}, defaults


def test_old_spellings_are_hidden_and_every_hidden_option_is_an_old_spelling():
    for name, uses in _by_name().items():
        for path, option in uses:
            if name in DEPRECATED:
                assert option.hidden, f"{name} in {path}: an old spelling must be hidden (use {DEPRECATED[name]})"
            elif option.hidden:
                pytest.fail(f"{name} in {path}: hidden but not a known old spelling (DEPRECATED)")
    assert set(DEPRECATED.values()) <= set(CONCEPTS)


def test_the_decided_forms():
    by_name = _by_name()
    assert {o.metavar for _, o in by_name["--episodes"]} == {"N|TASK=N,..."}
    assert {o.metavar for _, o in by_name["--view"]} == {"VIEW"}
    assert all(o.multiple for _, o in by_name["--task-option"]) and all(o.multiple for _, o in by_name["--set"])
    assert "--retention-trials" in {_long(o) for o in options(dict(commands())["play"])}


@pytest.mark.parametrize(("argv", "note"), [
    (["robustness", "--out", "{tmp}/r", "--tasks", "fc", "--learners", "0"], "note: --tasks is deprecated; use --task fc"),
    (["robustness", "--out", "{tmp}/r", "--levels", "4,8", "--noise-types", "normal", "--learners", "0"],
     "note: --levels is deprecated; use --noise-level 4,8"),
    (["evaluate", "{tmp}/none", "--eval-noise", "none"], "note: --eval-noise is deprecated; use --noise none"),
    (["evaluate", "{tmp}/none", "--coupling", "none"], "note: --coupling is deprecated; use --view with-demonstration"),
    (["teacher-card", "oracle", "--json", "{tmp}/c.json", "--modality", "XX"], "note: --json is deprecated; use --out"),
    (["power", "{tmp}/none", "--json", "{tmp}/p.json"], "note: --json is deprecated; use --out"),
    (["replay", "{tmp}/none", "--coupling", "none-hidden"], "note: --coupling is deprecated; use --view skill-alone"),
    (["play", "--out", "{tmp}/p", "--participant", "P1", "--retention", "2", "--retention-teacher", "visible", "--units", "-1"],
     "note: --retention is deprecated; use --retention-trials 2"),
])
def test_old_spellings_still_work_with_a_one_line_note(argv, note, tmp_path, capsys):
    code = main([word.replace("{tmp}", str(tmp_path)) for word in argv])
    err = capsys.readouterr().err
    assert note in err, err
    assert code == 2 and err.strip().splitlines()[-1].startswith("error: ") and "Traceback" not in err


def test_play_retention_teacher_maps_to_the_view(tmp_path, capsys):
    main(["play", "--out", str(tmp_path / "p"), "--participant", "P1", "--retention-teacher", "visible", "--units", "-1"])
    assert "note: --retention-teacher is deprecated; use --view with-demonstration" in capsys.readouterr().err


def test_the_shared_parsers():
    from conbots_cli.cli.options import parse_episodes, split_values
    from conbots_cli.errors import ConbotsError

    assert parse_episodes("50") == 50 and parse_episodes("fc=50, wesl=26") == {"fc": 50, "wesl": 26}
    assert parse_episodes(None) is None
    for bad in ("0", "fc", "fc=0", "fc=x", "=3"):
        with pytest.raises(ConbotsError, match="expected a whole number >= 1 or TASK=N pairs"):
            parse_episodes(bad)
    assert split_values(["fc,wesl", " hl "]) == ["fc", "wesl", "hl"] and split_values(None) == []
