"""Setting up and running a ``conbots play`` session (the stage function the CLI calls).

:func:`prepare_play` validates everything a session needs before a socket is opened (the task,
the teacher, the folder, the codes) and returns a :class:`PreparedPlay`; :func:`serve_play` then
serves it until the session ends or Ctrl-C. Tests and the benchmark run the same server in a
thread (:func:`start_in_thread`).
"""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import uvicorn

from conbots_cli.errors import ConbotsError
from conbots_cli.play.config import PlayConfig, trial_plan
from conbots_cli.play.folder import PlayFolder, check_code
from conbots_cli.play.server import bind_socket, build_app, make_server, new_token, page_url
from conbots_cli.play.session import PlaySession
from conbots_cli.play.trial import Subjects
from conbots_cli.tasks import get_task
from conbots_cli.teachers import resolve_teacher, teacher_checksum


@dataclass
class PreparedPlay:
    """A session ready to be served: its app, token, socket and the pages' URLs."""

    session: PlaySession
    token: str
    server: uvicorn.Server
    sock: Any
    urls: dict[str, str] = field(default_factory=dict)


def teacher_info(config: PlayConfig) -> tuple[Any, dict[str, Any]]:
    """The teacher policy (``None`` in pair mode: a person) and its manifest entry."""
    if config.mode == "pair":
        return None, {"spec": "human", "kind": "human"}
    teacher = resolve_teacher(config.teacher)
    card = dict(getattr(teacher, "card", {}) or {})
    return teacher, {"spec": config.teacher, "kind": card.get("kind", "teacher"), "checksum": teacher_checksum(config.teacher)}


def prepare_play(config: PlayConfig, out: Path, learner: str, teacher_code: str | None = None,
                 host: str = "127.0.0.1", port: int = 0, autostart: bool = False) -> PreparedPlay:
    """Everything checked and bound; nothing served yet. ``learner`` (and in pair mode
    ``teacher_code``) are pseudonymous codes; ``port`` 0 takes a free port."""
    check_code(learner, "--participant")
    if config.mode == "pair":
        if teacher_code is None:
            raise ConbotsError("pair mode: --teacher-participant CODE is required (the person in the teacher's seat)")
        check_code(teacher_code, "--teacher-participant")
        if teacher_code == learner:
            raise ConbotsError(f"participant {learner}: one person cannot play both roles in a pair")
    task = get_task(config.task)  # an unknown task is a one-line PluginError (a ConbotsError)
    teacher, info = teacher_info(config)
    folder = PlayFolder(out, config, info)
    folder.open()
    teacher_name = teacher_code if config.mode == "pair" else str(config.teacher)
    plan = trial_plan(config, task)
    folder.write_references(task, plan, teacher)
    name, ended = folder.new_session(learner, teacher_name or "", "connected" if config.mode == "pair" else config.condition,
                                     len(plan))
    subjects = Subjects(teacher=teacher_name or "", learner=learner, session=name, pair=config.mode == "pair")
    token = new_token()
    holder: dict[str, uvicorn.Server] = {}
    session = PlaySession(config, task, plan, folder, subjects, teacher,
                          on_finished=lambda: _stop_soon(holder["server"]))
    session.next_trial = ended
    server = make_server(build_app(token, session=session))
    holder["server"] = server
    try:
        sock = bind_socket(host, port)
    except OSError as exc:
        raise ConbotsError(f"cannot listen on {host}:{port} ({exc.strerror or exc})") from None
    query = {"token": token, "session": name}
    if autostart:
        query["autostart"] = "1"
    urls = {role: page_url(sock, host, {**query, "role": role}) for role in session.roles}
    return PreparedPlay(session, token, server, sock, urls)


def _stop_soon(server: uvicorn.Server, delay: float = 0.3) -> None:
    """Stop ``server`` shortly after the session ended (the last messages reach the pages first)."""
    timer = threading.Timer(delay, lambda: setattr(server, "should_exit", True))
    timer.daemon = True
    timer.start()


def serve_play(prepared: PreparedPlay) -> None:
    """Serve until the session ends or Ctrl-C (uvicorn's graceful shutdown writes a running trial
    as incomplete). A Ctrl-C is re-raised by uvicorn as ``KeyboardInterrupt`` after the shutdown.

    uvicorn restores the SIGINT handler it found and re-raises the captured signal through it. A
    process started in the background by a shell without job control (``conbots play … &`` in a
    script, CI) inherits SIGINT *ignored*, and Python then installs no ``KeyboardInterrupt``
    handler: the re-raised Ctrl-C would be lost and the command would exit 0. So Python's default
    handler is put in place first."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)
    prepared.server.run(sockets=[prepared.sock])


def start_in_thread(server: uvicorn.Server, sock: Any, timeout: float = 20.0) -> threading.Thread:
    """Run ``server`` in a daemon thread (tests, benchmark) and wait until it accepts connections."""
    thread = threading.Thread(target=server.run, kwargs={"sockets": [sock]}, daemon=True)
    thread.start()
    deadline = time.monotonic() + timeout
    while not server.started:
        if not thread.is_alive() or time.monotonic() > deadline:
            raise RuntimeError("the play server did not start")
        time.sleep(0.02)
    return thread


__all__ = ["PreparedPlay", "prepare_play", "serve_play", "start_in_thread", "teacher_info"]
