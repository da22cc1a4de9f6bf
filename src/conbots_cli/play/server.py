"""The web server of ``conbots play`` and ``conbots replay``: Starlette on uvicorn.

Routes: ``/`` the page (``static/play.html``; needs ``?token=``), ``/play.js`` its script,
``/ws`` one WebSocket per page (``?token=…&role=learner|teacher&session=…``), ``/replay.json``
the episode a replay shows. The token is a random string made per server and carried by the
printed URL; without it, or with another session id, the page and the socket are refused (403 /
close code 4403). Incoming messages are validated (:mod:`conbots_cli.play.messages`); what fails is
dropped and logged and the connection stays.

The server binds 127.0.0.1 unless ``--host`` says otherwise (:func:`bind_socket`); ``serve`` runs
uvicorn in the calling thread, so Ctrl-C shuts it down gracefully: the lifespan's exit writes a
running trial as incomplete before the process ends.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import secrets
import socket
from collections.abc import AsyncIterator
from importlib import resources
from typing import Any

import uvicorn
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import HTMLResponse, JSONResponse, PlainTextResponse, Response
from starlette.routing import Route, WebSocketRoute
from starlette.websockets import WebSocket, WebSocketDisconnect

from conbots_cli.play.messages import MessageError, RateLimiter, parse_message
from conbots_cli.play.session import PlaySession

LOCALHOST = "127.0.0.1"
FORBIDDEN = 4403
MAX_FRAME_BYTES = 65536
"""Frames above this size close the connection at the protocol level (uvicorn's ``ws_max_size``);
anything smaller reaches the validator, which drops messages above 256 bytes."""


def static_text(name: str) -> str:
    """A file of the package's ``static/`` folder (the page and its script)."""
    return resources.files("conbots_cli.play").joinpath("static", name).read_text(encoding="utf-8")


def new_token() -> str:
    return secrets.token_urlsafe(16)


class JsonSocket:
    """A Starlette WebSocket seen as a :class:`~conbots_cli.play.session.Connection`."""

    def __init__(self, websocket: WebSocket) -> None:
        self.websocket = websocket

    async def send_json(self, data: Any) -> None:
        await self.websocket.send_text(json.dumps(data, separators=(",", ":")))


def build_app(token: str, session: PlaySession | None = None, replay: dict[str, Any] | None = None) -> Starlette:
    """The app of one play session (``session``) or one replay (``replay``: :mod:`conbots_cli.play.replay` data).

    Kept in one piece (≈ 80 lines): the route handlers are closures over the token and the
    session, which is how Starlette binds per-app state without a global."""

    def allowed(params: Any) -> bool:
        return secrets.compare_digest(str(params.get("token", "")), token)

    async def page(request: Request) -> Response:
        if not allowed(request.query_params):
            return PlainTextResponse("a session token is required: open the URL conbots printed", status_code=403)
        return HTMLResponse(static_text("play.html"))

    async def script(request: Request) -> Response:
        return Response(static_text("play.js"), media_type="text/javascript")

    async def replay_data(request: Request) -> Response:
        if not allowed(request.query_params) or replay is None:
            return PlainTextResponse("not found", status_code=404 if replay is None else 403)
        return JSONResponse(replay)

    async def ws(websocket: WebSocket) -> None:
        params = websocket.query_params
        role = params.get("role", "learner")
        if session is None or not allowed(params) or params.get("session", session.subjects.session) != session.subjects.session:
            await websocket.close(code=FORBIDDEN)
            return
        await websocket.accept()
        connection = JsonSocket(websocket)
        if not await session.connect(role, connection):
            await websocket.send_text(json.dumps({"type": "error", "message": f"role {role!r} is taken or unknown"}))
            await websocket.close(code=FORBIDDEN)
            return
        limiter = RateLimiter()
        try:
            while True:
                event = await websocket.receive()
                if event["type"] == "websocket.disconnect":
                    break
                if not limiter.allow():
                    session.stats.drop(role, "rate: more than the allowed messages per second")
                    continue
                try:
                    message = parse_message(event["text"] if event.get("text") is not None else event.get("bytes") or b"")
                except MessageError as exc:
                    session.stats.drop(role, str(exc))
                    continue
                await session.receive(role, message)
        except (WebSocketDisconnect, RuntimeError):
            pass
        finally:
            await session.disconnect(role, connection)

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        task = asyncio.create_task(session.run()) if session is not None else None
        try:
            yield
        finally:
            if session is not None:
                await session.close()
            if task is not None:
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError, Exception):
                    await task

    routes = [Route("/", page), Route("/play.js", script), Route("/replay.json", replay_data), WebSocketRoute("/ws", ws)]
    return Starlette(routes=routes, lifespan=lifespan)


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (port 0: any free port)."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.bind((host, port))
    sock.listen(16)
    sock.set_inheritable(True)
    return sock


def make_server(app: Starlette) -> uvicorn.Server:
    """A uvicorn server for ``app``, quiet (warnings only), WebSockets by the ``websockets`` package."""
    config = uvicorn.Config(app, log_level="warning", lifespan="on", ws="websockets-sansio", ws_max_size=MAX_FRAME_BYTES,
                            timeout_graceful_shutdown=2)
    return uvicorn.Server(config)


def page_url(sock: socket.socket, host: str, query: dict[str, str]) -> str:
    port = sock.getsockname()[1]
    shown = LOCALHOST if host in ("127.0.0.1", "localhost") else (socket.gethostname() if host in ("0.0.0.0", "::") else host)
    text = "&".join(f"{key}={value}" for key, value in query.items())
    return f"http://{shown}:{port}/?{text}"


__all__ = ["LOCALHOST", "JsonSocket", "bind_socket", "build_app", "make_server", "new_token", "page_url", "static_text"]
