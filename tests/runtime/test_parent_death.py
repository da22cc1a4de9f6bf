"""Local workers die with their parent: a real ``kill -9`` of a driver process, then ``/proc`` and
``ps`` show no worker left (the fast variant here; the train-learner one is in test_bad_inputs)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="/proc and PR_SET_PDEATHSIG are Linux's")

TASK = textwrap.dedent(
    """
    import os, time
    from pathlib import Path

    def sleep_and_tell(task):
        # write this worker's PID to folder/<index>.pid, then keep writing ticks for 60 s
        folder, index = task
        Path(folder, f"{index}.pid").write_text(str(os.getpid()))
        for tick in range(600):
            Path(folder, f"{index}.tick").write_text(str(tick))
            time.sleep(0.1)
        return index
    """
)
DRIVER = textwrap.dedent(
    """
    import sys
    from conbots_cli.runtime.executors import LocalExecutor
    from toy_task import sleep_and_tell
    folder = sys.argv[1]
    with LocalExecutor(workers=2) as executor:
        list(executor.map_unordered(sleep_and_tell, [(folder, 0), (folder, 1)]))
    """
)


def alive(pid: int) -> bool:
    """Whether ``pid`` is a process that is not a zombie (``/proc/<pid>/stat`` state)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError, IndexError):
        return False
    return state not in ("Z", "X")


def wait_for(predicate, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return predicate()


def test_workers_exit_when_their_parent_is_killed(tmp_path: Path):
    code = tmp_path / "code"
    code.mkdir()
    (code / "toy_task.py").write_text(TASK)
    env = {**os.environ, "PYTHONPATH": f"{code}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    driver = subprocess.Popen([sys.executable, "-c", DRIVER, str(tmp_path)], env=env)
    try:
        assert wait_for(lambda: all((tmp_path / f"{i}.pid").is_file() for i in (0, 1)), 20), "workers did not start"
        workers = [int((tmp_path / f"{i}.pid").read_text()) for i in (0, 1)]
        assert all(alive(pid) for pid in workers)
        assert all(Path(f"/proc/{pid}/status").read_text().count(f"PPid:\t{driver.pid}\n") for pid in workers)
    finally:
        driver.send_signal(signal.SIGKILL)
        driver.wait()
    assert wait_for(lambda: not any(alive(pid) for pid in workers), 5), "a worker outlived its killed parent"
    listed = subprocess.run(["ps", "-o", "pid=,stat=", "-p", ",".join(map(str, workers))], capture_output=True, text=True).stdout
    assert all(line.split()[1].startswith("Z") for line in listed.splitlines() if line.strip()), listed
    ticks = [(tmp_path / f"{i}.tick").read_text() for i in (0, 1)]
    time.sleep(0.3)
    assert ticks == [(tmp_path / f"{i}.tick").read_text() for i in (0, 1)], "nothing is written after the kill"
