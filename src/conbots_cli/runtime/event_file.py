"""TensorBoard event files written in the caller's thread: one file write per batch of scalars.

The format is TensorBoard's own (``tensorboard.summary.writer``): a file
``events.out.tfevents.<unix time>.<host>.<pid>.<n>`` of TFRecord records, each ``uint64 length``,
``uint32 masked CRC-32C of the length``, the serialised ``Event`` protobuf, ``uint32 masked
CRC-32C of the data`` (little-endian). The first event names the file version; a writer opened
with ``purge_step`` then writes the ``SessionLog.START`` event at that step, as
``torch.utils.tensorboard.SummaryWriter(purge_step=…)`` does, so TensorBoard hides the events a
crashed run wrote from that step on.

Why not ``SummaryWriter``: it hands every event to a writer thread through a ten-item queue, and
TensorBoard without TensorFlow checksums each record with a pure-Python CRC-32C. A learner chain
writes one event per update (300 per game unit of 1500 steps): a population of 20 chains
training the robustness grid's five game units took 8.0 CPU s with ``SummaryWriter`` and 4.7 s
with this file, most of the difference spent switching between the two threads
(``benchmarks/README.md``). Here a batch of events (a game unit's rows) is framed in
memory and written with one call, with ``google-crc32c``'s C implementation of the checksum (the
``tensorboard`` extra installs it; without it the pure-Python one of TensorBoard is used, same
bytes). TensorBoard's own loader reads the files (``tests/runtime/test_event_file.py``).
"""

from __future__ import annotations

import itertools
import os
import socket
import struct
import time
from collections.abc import Iterable
from pathlib import Path
from typing import Any

_FILE_NUMBERS = itertools.count()
"""The ``<n>`` of the file names this process writes (two writers in one second get two files)."""


def _masked_crc_function() -> Any:
    """TFRecord's masked CRC-32C of a bytes object: ``google-crc32c`` (C) where installed,
    TensorBoard's pure-Python one otherwise (the same value)."""
    try:
        import google_crc32c
    except ImportError:
        from tensorboard.compat.tensorflow_stub.pywrap_tensorflow import masked_crc32c

        return masked_crc32c

    def masked_crc32c_c(data: bytes) -> int:
        crc = google_crc32c.value(data)
        return (((crc >> 15) | (crc << 17)) + 0xA282EAD8) & 0xFFFFFFFF

    return masked_crc32c_c


def frame_record(data: bytes, masked_crc: Any) -> bytes:
    """One TFRecord record of ``data`` (module docstring)."""
    header = struct.pack("<Q", len(data))
    return header + struct.pack("<I", masked_crc(header)) + data + struct.pack("<I", masked_crc(data))


class EventFile:
    """A new TensorBoard event file in ``folder`` (made if missing), written synchronously.

    ``purge_step``: on resume, the first step after the kept rows (module docstring).
    """

    def __init__(self, folder: str | os.PathLike[str], purge_step: int | None = None) -> None:
        from tensorboard.compat.proto.event_pb2 import Event, SessionLog
        from tensorboard.compat.proto.summary_pb2 import Summary

        self._event, self._summary = Event, Summary
        self._crc = _masked_crc_function()
        directory = Path(folder)
        directory.mkdir(parents=True, exist_ok=True)
        name = f"events.out.tfevents.{int(time.time()):010d}.{socket.gethostname()}.{os.getpid()}.{next(_FILE_NUMBERS)}"
        self.path = directory / name
        self._stream: Any = open(self.path, "wb")
        now = time.time()
        first = [Event(wall_time=now, file_version="brain.Event:2")]
        if purge_step is not None:
            first += [Event(wall_time=now, step=int(purge_step), file_version="brain.Event:2"),
                      Event(wall_time=now, step=int(purge_step), session_log=SessionLog(status=SessionLog.START))]
        self._write(first)

    def add_scalars(self, batch: Iterable[tuple[dict[str, float], int | None]]) -> None:
        """Write one event per ``(scalars, step)`` of ``batch`` (``scalars``: tag → value; an
        empty dict writes nothing), in order, with one file write and one flush."""
        now = time.time()
        events = []
        for scalars, step in batch:
            if not scalars:
                continue
            summary = self._summary(value=[self._summary.Value(tag=tag, simple_value=value) for tag, value in scalars.items()])
            event = self._event(wall_time=now, summary=summary)
            if step is not None:
                event.step = int(step)
            events.append(event)
        self._write(events)

    def _write(self, events: list[Any]) -> None:
        if self._stream is None:
            raise ValueError(f"{self.path}: the event file is closed")
        if events:
            self._stream.write(b"".join(frame_record(event.SerializeToString(), self._crc) for event in events))
            self._stream.flush()

    def close(self) -> None:
        """Close the file; safe to call twice."""
        if self._stream is not None:
            self._stream.close()
            self._stream = None


__all__ = ["EventFile", "frame_record"]
