"""Worker processes die with their parent (used by every local worker's initializer).

A worker of :class:`conbots_cli.runtime.executors.LocalExecutor` whose parent is killed (``kill -9``,
out of memory) must not go on writing into the run folder nor hang on a pipe nobody reads. Two
guards, set up before the worker runs a task:

* Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (through :mod:`ctypes`): the kernel kills the worker
  the moment the *thread* that started it exits — the thread that runs the executor, i.e. the
  command's main thread, which lives as long as the run;
* everywhere: the parent's PID is checked once the signal is armed; a parent that died before
  (the worker was already re-parented) makes the worker exit at once. Without ``prctl`` (macOS, a
  libc without it) a daemon thread repeats that check every :data:`POLL_SECONDS`.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
import time

PR_SET_PDEATHSIG = 1
"""``linux/prctl.h``."""
POLL_SECONDS = 1.0
"""How often a worker without ``prctl`` checks that its parent is alive."""
ORPHAN_EXIT_CODE = 70
"""Exit status of a worker that found its parent gone."""


def arm_parent_death_signal() -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies; whether that worked (Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def _watch_parent(parent_pid: int) -> None:
    while True:
        time.sleep(POLL_SECONDS)
        if os.getppid() != parent_pid:
            os._exit(ORPHAN_EXIT_CODE)


def die_with_parent(parent_pid: int) -> None:
    """Make this process end when ``parent_pid`` (its parent) does: the signal where available,
    a polling thread otherwise, and an immediate exit if the parent is already gone."""
    armed = arm_parent_death_signal()
    if os.getppid() != parent_pid:
        os._exit(ORPHAN_EXIT_CODE)
    if not armed:
        threading.Thread(target=_watch_parent, args=(parent_pid,), name="conbots-parent-watch", daemon=True).start()


__all__ = ["ORPHAN_EXIT_CODE", "PR_SET_PDEATHSIG", "arm_parent_death_signal", "die_with_parent"]
