"""Validation of what a browser sends over the WebSocket: type, size and rate.

Every message is one JSON object of at most :data:`MAX_MESSAGE_BYTES` bytes with a ``type`` of
:data:`MESSAGE_FIELDS` and exactly that type's fields:

* ``{"type": "pointer", "x": X, "y": Y}`` — the pointer in board units (finite, within
  [−:data:`POINTER_MARGIN`, 60 + :data:`POINTER_MARGIN`]; the physics clips the cursor to the board);
* ``{"type": "start"}`` — this page is ready for the next trial;
* ``{"type": "ping", "id": N, "t": T}`` — answered at once by ``pong`` with the same fields (the
  page's round-trip measurement; ``t`` is the page's clock, any finite number).

A connection may send at most :data:`RATE_LIMIT` messages per second (a token bucket of that size,
refilled continuously); anything else is dropped, counted and logged, and the connection stays.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any

from conbots_cli.board.physics import BOARD_SIZE

LOG = logging.getLogger("conbots.play")
MAX_MESSAGE_BYTES = 256
RATE_LIMIT = 240.0
"""Messages per second a connection may send (a pointer on a 144 Hz screen plus pings fits)."""
POINTER_MARGIN = 30.0
MESSAGE_FIELDS: dict[str, frozenset[str]] = {
    "pointer": frozenset({"type", "x", "y"}),
    "start": frozenset({"type"}),
    "ping": frozenset({"type", "id", "t"}),
}


class MessageError(ValueError):
    """Why a message was dropped (one line)."""


def _number(value: Any, name: str, low: float = -math.inf, high: float = math.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MessageError(f"{name}: expected a finite number, got {value!r:.40}")
    if not low <= value <= high:
        raise MessageError(f"{name}: {value} outside [{low}, {high}]")
    return float(value)


def parse_message(text: str | bytes) -> dict[str, Any]:
    """The validated message of one WebSocket frame; :class:`MessageError` saying why not."""
    if isinstance(text, bytes):
        raise MessageError("binary frame: expected a JSON text message")
    if len(text.encode("utf-8")) > MAX_MESSAGE_BYTES:
        raise MessageError(f"message of {len(text.encode('utf-8'))} bytes: at most {MAX_MESSAGE_BYTES}")
    try:
        data = json.loads(text)
    except ValueError:
        raise MessageError("not JSON") from None
    if not isinstance(data, dict):
        raise MessageError("expected a JSON object")
    kind = data.get("type")
    if kind not in MESSAGE_FIELDS:
        raise MessageError(f"unknown type {kind!r:.40}")
    if set(data) != MESSAGE_FIELDS[kind]:
        raise MessageError(f"{kind}: expected fields {sorted(MESSAGE_FIELDS[kind])}, got {sorted(data)[:8]}")
    if kind == "pointer":
        low, high = -POINTER_MARGIN, BOARD_SIZE + POINTER_MARGIN
        return {"type": kind, "x": _number(data["x"], "x", low, high), "y": _number(data["y"], "y", low, high)}
    if kind == "ping":
        if not isinstance(data["id"], int) or isinstance(data["id"], bool) or not 0 <= data["id"] < 2**53:
            raise MessageError("ping id: expected a whole number >= 0")
        return {"type": kind, "id": data["id"], "t": _number(data["t"], "t")}
    return {"type": kind}


@dataclass
class RateLimiter:
    """A token bucket: :data:`RATE_LIMIT` messages per second, bursts up to the same number."""

    rate: float = RATE_LIMIT
    tokens: float = RATE_LIMIT
    last: float = field(default_factory=time.monotonic)

    def allow(self) -> bool:
        now = time.monotonic()
        self.tokens = min(self.rate, self.tokens + (now - self.last) * self.rate)
        self.last = now
        if self.tokens < 1.0:
            return False
        self.tokens -= 1.0
        return True


@dataclass
class MessageStats:
    """Dropped messages of a session, by reason (shown when the session ends)."""

    accepted: int = 0
    dropped: dict[str, int] = field(default_factory=dict)

    def drop(self, role: str, reason: str) -> None:
        key = reason.split(":")[0]
        self.dropped[key] = self.dropped.get(key, 0) + 1
        if self.dropped[key] <= 5 or self.dropped[key] % 1000 == 0:
            LOG.warning("dropped a message from the %s page (%s)", role, reason)


__all__ = ["MAX_MESSAGE_BYTES", "MESSAGE_FIELDS", "MessageError", "MessageStats", "RATE_LIMIT", "RateLimiter",
           "parse_message"]
