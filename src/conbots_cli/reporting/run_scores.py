"""Reading a learner run for the report: its manifest and tidy scores table, and per-learner
score matrices from that table."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.csv as pa_csv
import pyarrow.parquet as pq
from numpy.typing import NDArray

from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.file_kinds import wrong_kind_hint

REFERENCES_CSV = "references.csv"
"""The run's reference lines (written by ``conbots evaluate``: :mod:`conbots_cli.evaluation.scores`)."""

REQUIRED_COLUMNS: tuple[str, ...] = (
    "learner", "seed", "condition", "modality", "unit", "task", "episode", "similarity", "distance",
)


@dataclass
class RunScores:
    """A run's manifest and its tidy scores table as numpy columns."""

    root: Path
    manifest: dict[str, Any]
    columns: dict[str, NDArray[Any]]
    source: Path
    references: dict[tuple[str, str, str], tuple[float, float]] = field(default_factory=dict)
    """(task, evaluation key, reference name) → mean similarity and mean raw Fréchet distance over
    the evaluation's episodes (``RUN/references.csv``; empty for runs evaluated before it existed)."""

    def values(self, name: str) -> list[str]:
        """Distinct values of a text column, in order of first appearance."""
        return list(dict.fromkeys(str(v) for v in self.columns[name]))


def read_scores(path: str | Path) -> tuple[dict[str, NDArray[Any]], Path]:
    """The tidy table at ``path`` (a ``.parquet``/``.csv`` file, or a folder holding
    ``scores.parquet`` or ``scores.csv``) as numpy columns; checks :data:`REQUIRED_COLUMNS`."""
    path = Path(path)
    if path.is_dir():
        candidates = [path / "scores.parquet", path / "scores.csv"]
        found = next((c for c in candidates if c.is_file()), None)
        if found is None:
            raise ConbotsError(f"{path}: no scores.parquet or scores.csv; run conbots evaluate {path} --task fc --task wesl first")
        path = found
    try:
        table = pq.read_table(str(path)) if path.suffix == ".parquet" else pa_csv.read_csv(str(path))
    except (OSError, pa.ArrowException) as exc:
        raise ConbotsError(f"{path}: unreadable scores table ({str(exc).splitlines()[0] if str(exc) else exc})") from None
    missing = [name for name in REQUIRED_COLUMNS if name not in table.column_names]
    if missing:
        raise ConbotsError(f"{path}: scores table lacks the column(s) {', '.join(missing)}")
    if table.num_rows == 0:
        raise ConbotsError(f"{path}: the scores table is empty; run conbots evaluate first")
    columns: dict[str, NDArray[Any]] = {}
    for name in table.column_names:
        array = table.column(name).to_numpy(zero_copy_only=False)
        if array.dtype == object:
            array = array.astype(str)
        columns[name] = array
    for name in ("similarity", "distance"):
        columns[name] = columns[name].astype(np.float64)
        if not np.isfinite(columns[name]).all():
            raise ConbotsError(f"{path}: column {name} holds NaN or infinite values")
    for name in ("learner", "unit", "episode"):
        columns[name] = columns[name].astype(np.int64)
    if "coupling" not in columns:
        columns["coupling"] = np.full(table.num_rows, "teacher")
    return columns, path


def load_run(run: str | Path) -> RunScores:
    """The manifest and scores table of the run folder ``run``."""
    root = Path(run)
    if not root.is_dir():
        raise ConbotsError(wrong_kind_hint(root, "learner-run") or f"run folder {root}: not found")
    hint = wrong_kind_hint(root, "learner-run")  # a teacher folder, a reproduce folder, …: say so
    if hint:
        raise ConbotsError(hint)
    manifest_path = root / "manifest.json"
    try:
        manifest = json.loads(manifest_path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConbotsError(f"{manifest_path}: not found; is {root} a run folder (conbots train-learner)?") from None
    except (OSError, ValueError) as exc:
        raise ConbotsError(f"{manifest_path}: unreadable ({exc})") from None
    columns, source = read_scores(root)
    return RunScores(root, manifest, columns, source, read_reference_means(root / REFERENCES_CSV))


def read_reference_means(path: Path) -> dict[tuple[str, str, str], tuple[float, float]]:
    """Per (task, evaluation key, reference), the mean similarity and distance over episodes of the
    reference table at ``path`` (``{}`` when there is none); :class:`ConbotsError` when unreadable."""
    if not path.is_file():
        return {}
    try:
        table = pa_csv.read_csv(str(path)).to_pydict()
        keys = list(zip(table["task"], table["coupling"], table["reference"]))
        values = list(zip(table["similarity"], table["distance"]))
    except (OSError, KeyError, pa.ArrowException) as exc:
        raise ConbotsError(f"{path}: unreadable reference table ({str(exc).splitlines()[0] if str(exc) else exc}); "
                           "rerun conbots evaluate") from None
    sums: dict[tuple[str, str, str], list[float]] = {}
    for key, (similarity, distance) in zip(keys, values):
        entry = sums.setdefault((str(key[0]), str(key[1]), str(key[2])), [0.0, 0.0, 0])
        entry[0] += float(similarity)
        entry[1] += float(distance)
        entry[2] += 1
    return {key: (s / n, d / n) for key, (s, d, n) in sums.items()}


def learner_matrix(
    columns: Mapping[str, NDArray[Any]],
    *,
    task: str,
    condition: str,
    units: Sequence[int],
    modality: str | None = None,
    coupling: str | None = None,
    value: str = "similarity",
    extra: Mapping[str, Any] | None = None,
) -> tuple[list[int], NDArray[np.float64], list[int]]:
    """Per-learner means over episodes: ``(learners, matrix (n_learners, len(units)), dropped)``.

    Rows are the learners (sorted) that have every unit in ``units``; ``dropped`` lists learners
    with some unit missing. ``value`` is the column averaged (``similarity`` or ``distance``);
    ``extra`` adds equality filters on other columns (e.g. ``{"noise_level": 4.0}``).
    """
    mask = (columns["task"] == task) & (columns["condition"] == condition)
    if modality is not None:
        mask &= columns["modality"] == modality
    if coupling is not None:
        mask &= columns["coupling"] == coupling
    for name, wanted in (extra or {}).items():
        mask &= columns[name] == wanted
    learners_col = columns["learner"][mask]
    units_col = columns["unit"][mask]
    values = columns[value][mask].astype(np.float64)
    sums: dict[tuple[int, int], list[float]] = {}
    for learner, unit, x in zip(learners_col.tolist(), units_col.tolist(), values.tolist()):
        entry = sums.setdefault((learner, unit), [0.0, 0])
        entry[0] += x
        entry[1] += 1
    learners = sorted({learner for learner, _ in sums})
    kept, dropped, rows = [], [], []
    for learner in learners:
        if all((learner, u) in sums for u in units):
            kept.append(learner)
            rows.append([sums[learner, u][0] / sums[learner, u][1] for u in units])
        else:
            dropped.append(learner)
    matrix = np.asarray(rows, dtype=np.float64).reshape(len(kept), len(units))
    return kept, matrix, dropped



__all__ = ["REFERENCES_CSV", "REQUIRED_COLUMNS", "RunScores", "learner_matrix", "load_run", "read_reference_means", "read_scores"]
