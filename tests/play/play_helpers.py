"""Helpers of the play tests (a module of its own: ``conftest`` names clash between test folders)."""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable
from typing import Any

from conbots_cli.play.run import PreparedPlay, start_in_thread

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
        "--disable-component-update", "--disable-sync"]
FAST = {"step_rate": 100.0, "max_steps": 30}
"""Short, fast trials for the tests (30 steps at 100 steps/s)."""


class Served:
    """A prepared session served in a daemon thread."""

    def __init__(self, prepared: PreparedPlay) -> None:
        self.prepared = prepared
        self.thread = start_in_thread(prepared.server, prepared.sock)

    @property
    def session(self) -> Any:
        return self.prepared.session

    def url(self, role: str = "learner") -> str:
        return self.prepared.urls[role]

    def stop(self) -> None:
        self.prepared.server.should_exit = True
        self.thread.join(10)


def wait_for(predicate: Callable[[], bool], timeout: float = 20.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)
