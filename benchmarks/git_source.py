"""A commit's ``src/`` on disk, for the benchmarks that run two commits' code side by side
(``stage_compare.py``, ``bench_robustness.py``, ``bench_population_logs.py``)."""

from __future__ import annotations

import io
import shutil
import subprocess
import tarfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def source_of(ref: str, into: Path) -> Path:
    """``src/`` of ``ref`` (``git archive``) extracted into ``into``, emptied first; returns the ``src`` folder."""
    if into.exists():
        shutil.rmtree(into)
    into.mkdir(parents=True)
    archive = subprocess.run(["git", "-C", str(REPO), "archive", ref, "src"], check=True, capture_output=True).stdout
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(into, filter="data")
    return into / "src"
