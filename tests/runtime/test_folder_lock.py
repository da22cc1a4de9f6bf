"""One writer per run folder (``lock_folder`` / ``RunFolder.lock``) and atomic folder replacement
(``staged_folder``); a second *process* is used wherever the lock's holder matters."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.io import staged_folder
from conbots_cli.runtime.run_folder import LOCK_FILE, FolderMessages, RunFolder, holds_lock, lock_folder

HOLDER = textwrap.dedent(
    """
    import sys, time
    from conbots_cli.runtime.run_folder import lock_folder
    with lock_folder(sys.argv[1]):
        print("held", flush=True)
        time.sleep(60)
    """
)


def hold_in_other_process(root: Path) -> subprocess.Popen[str]:
    """A Python process that holds ``root``'s lock until killed (started once it holds it)."""
    process = subprocess.Popen([sys.executable, "-c", HOLDER, str(root)], stdout=subprocess.PIPE, text=True)
    assert process.stdout is not None and process.stdout.readline().strip() == "held"
    return process


def test_second_writer_is_refused_with_the_holders_pid_and_takes_over_after_kill_9(tmp_path: Path):
    root = tmp_path / "run"
    holder = hold_in_other_process(root)
    try:
        with pytest.raises(ConbotsError, match=rf"run folder {root}: in use by another conbots command \(PID {holder.pid}\)"):
            with lock_folder(root):
                pytest.fail("entered a folder another process holds")
    finally:
        holder.send_signal(signal.SIGKILL)
        holder.wait()
    assert (root / LOCK_FILE).is_file(), "kill -9 leaves the stale file"
    with lock_folder(root):  # the kernel released the lock with the process
        assert (root / LOCK_FILE).read_text().strip() == str(os.getpid())
    assert not root.exists() or not any(root.iterdir()), "a clean release removes the file"


@pytest.mark.parametrize("error", [KeyboardInterrupt, RuntimeError])
def test_released_and_cleaned_when_the_command_fails_or_is_interrupted(tmp_path: Path, error: type[BaseException]):
    root = tmp_path / "new"
    with pytest.raises(error):
        with lock_folder(root):
            assert holds_lock(root)
            raise error()
    assert not holds_lock(root) and not root.exists(), "a folder the command created and left empty is removed"
    with lock_folder(root):
        pass


def test_nested_locks_in_one_process_do_not_refuse_themselves(tmp_path: Path):
    with lock_folder(tmp_path / "a"):
        with lock_folder(tmp_path / "a"):
            (tmp_path / "a" / "x").write_text("1")
        assert holds_lock(tmp_path / "a")
    assert not holds_lock(tmp_path / "a") and (tmp_path / "a" / "x").is_file()


def test_a_foreign_folder_is_refused_before_anything_is_written(tmp_path: Path):
    root = tmp_path / "learner-run"
    root.mkdir()
    (root / "manifest.json").write_text(json.dumps({"format": "conbots-learner-run", "config": {}}))
    before = sorted(os.listdir(root))
    folder = RunFolder(root, "conbots.record-import", (), format_key="kind", messages=FolderMessages(label="--out", kind="record-import"))
    with pytest.raises(ConbotsError, match=r"manifest.json: not a record-import manifest \(field 'kind' is not 'conbots.record-import'\)"):
        with folder.lock():
            pytest.fail("a foreign folder was entered")
    assert sorted(os.listdir(root)) == before


def test_claim_ignores_a_stale_lock_file(tmp_path: Path):
    root = tmp_path / "run"
    root.mkdir()
    (root / LOCK_FILE).write_text("12345\n")  # left by a kill -9
    folder = RunFolder(root, "toy", ("data",))
    folder.claim({"format": "toy"}, False, compare=lambda old, new: [])
    assert folder.read_manifest() == {"format": "toy"}


def test_staged_folder_replaces_contents_as_a_whole_and_keeps_user_files(tmp_path: Path):
    root = tmp_path / "import"
    root.mkdir()
    for name in ("manifest.json", "expert_HH.npz", "notes.txt"):
        (root / name).write_text("old " + name)
    owned = lambda name: name != "notes.txt"  # noqa: E731
    with pytest.raises(RuntimeError):
        with staged_folder(root, owned) as staged:
            (staged / "manifest.json").write_text("new")
            raise RuntimeError("half-way")
    assert {p.name: p.read_text() for p in root.iterdir()} == {n: "old " + n for n in ("manifest.json", "expert_HH.npz", "notes.txt")}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["import"], "no staging folder left"
    with lock_folder(root):
        with staged_folder(root, owned) as staged:
            (staged / "manifest.json").write_text("new")
        assert (root / LOCK_FILE).read_text().strip() == str(os.getpid()), "the lock moved with the contents"
        assert holds_lock(root)
    assert {p.name: p.read_text() for p in root.iterdir()} == {"manifest.json": "new", "notes.txt": "old notes.txt"}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["import"]
