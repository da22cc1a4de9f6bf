"""Torch's thread count while a teacher trains or is measured."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import torch as th


@contextmanager
def torch_threads(threads: int | None) -> Iterator[None]:
    """Run the block with ``threads`` torch threads (``None``: leave torch's setting alone).

    The networks here are tiny (a few thousand weights, batches of ~1000 rows): extra threads
    give no speed and, on a shared machine, spin against other processes (7× slower measured
    with 2 threads on a loaded 2-core machine), so the default everywhere is 1.
    """
    if threads is None:
        yield
        return
    previous = th.get_num_threads()
    th.set_num_threads(int(threads))
    try:
        yield
    finally:
        th.set_num_threads(previous)


__all__ = ["torch_threads"]
