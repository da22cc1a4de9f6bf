"""The synchronous TensorBoard event file: TensorBoard's own readers take it, its checksums are
TensorBoard's, and it shows what ``SummaryWriter`` would have written."""

from __future__ import annotations

import os
import struct

import pytest

pytest.importorskip("tensorboard")

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator  # noqa: E402
from tensorboard.compat.tensorflow_stub.pywrap_tensorflow import masked_crc32c  # noqa: E402

from conbots_cli.runtime.event_file import EventFile, _masked_crc_function, frame_record  # noqa: E402


def _records(path):
    """The records of a TFRecord file, each checked against TensorBoard's pure-Python CRC."""
    data = path.read_bytes()
    records, at = [], 0
    while at < len(data):
        header = data[at:at + 8]
        (length,) = struct.unpack("<Q", header)
        assert struct.unpack("<I", data[at + 8:at + 12])[0] == masked_crc32c(header)
        body = data[at + 12:at + 12 + length]
        assert struct.unpack("<I", data[at + 12 + length:at + 16 + length])[0] == masked_crc32c(body)
        records.append(body)
        at += 16 + length
    return records


def test_the_fast_checksum_is_tensorboards():
    crc = _masked_crc_function()
    for size in (0, 1, 7, 8, 9, 100, 4096):
        data = os.urandom(size)
        assert crc(data) == masked_crc32c(data), size
    assert frame_record(b"abc", crc) == frame_record(b"abc", masked_crc32c)


def _scalars(folder):
    accumulator = EventAccumulator(str(folder))
    accumulator.Reload()
    return {tag: [(e.step, e.value) for e in accumulator.Scalars(tag)] for tag in accumulator.Tags()["scalars"]}


def test_tensorboard_reads_what_summary_writer_would_have_written(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    rows = [({"a/x": 0.25 * k, "a/y": -1.5 + k}, 5 * k) for k in range(1, 40)]
    ours = EventFile(tmp_path / "ours")
    ours.add_scalars(rows[:10])
    ours.add_scalars([({}, 1000)])  # nothing to write
    ours.add_scalars(rows[10:])
    ours.close()
    ours.close()
    theirs = SummaryWriter(log_dir=str(tmp_path / "theirs"))
    for scalars, step in rows:
        for tag, value in scalars.items():
            theirs.add_scalar(tag, value, step)
    theirs.close()
    assert _scalars(tmp_path / "ours") == _scalars(tmp_path / "theirs")
    assert len(_records(ours.path)) == 1 + len(rows)  # the file version, then one event per row
    with pytest.raises(ValueError, match="closed"):
        ours.add_scalars(rows[:1])


def test_a_purge_step_hides_what_a_crashed_run_wrote_after_it(tmp_path):
    first = EventFile(tmp_path)
    first.add_scalars([({"r": float(step)}, step) for step in (10, 20, 30, 40)])
    first.close()
    resumed = EventFile(tmp_path, purge_step=21)
    resumed.add_scalars([({"r": -float(step)}, step) for step in (30, 40)])
    resumed.close()
    assert first.path != resumed.path
    assert _scalars(tmp_path) == {"r": [(10, 10.0), (20, 20.0), (30, -30.0), (40, -40.0)]}


def test_without_google_crc32c_tensorboards_own_checksum_is_used(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "google_crc32c", None)  # an import of it now fails
    assert _masked_crc_function() is masked_crc32c
