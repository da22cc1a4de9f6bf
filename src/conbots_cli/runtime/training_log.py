"""Training logs: one CSV row per update (or window of updates), resumable, plus TensorBoard events.

A :class:`TrainingLog` writes rows to a CSV file with a fixed header (``columns``, by default
:data:`LEARNER_COLUMNS`); a key a row does not give is an empty cell, a key not in ``columns`` is a
``ValueError`` (a typo must not vanish silently). Rows are appended and flushed one by one (or a
unit's rows at once, :meth:`TrainingLog.write_rows`), so a crash loses at most the rows being
written.

Resuming: ``TrainingLog(path, keep_through=u)`` keeps the existing rows whose ``unit`` is ≤ ``u``
(the unit the chain resumes from), drops every later row and any torn last line, rewrites the file
atomically and appends from there. A chain that resumes from its snapshot of unit ``u`` and trains
units ``u + 1``, … therefore ends with the same file as an uninterrupted run (its rows hold no
wall-clock time: every value is determined by the config and the seeds). ``keep_through=None``
starts a new file.

TensorBoard: when ``tensorboard`` is importable (``pip install 'conbots[tensorboard]'``) and
``tensorboard_dir`` is given, every numeric column but the x-axis ones is also written as a
scalar ``<tag_prefix><column>`` with global step ``steps`` (through
:class:`~conbots_cli.runtime.event_file.EventFile`: one event per row holds all its scalars, and
the rows given together are written with one call). On resume the file is opened with ``purge_step`` =
the first step after the kept rows, so TensorBoard hides the events of the dropped rows.
:class:`ScalarEvents` writes free-form metric dicts the same way (the teacher's iterations).

Learner columns (:data:`LEARNER_COLUMNS`; H11a's batched A2C and the SB3 learners write the same
names; a value an algorithm does not have is left empty):

==================== ===========================================================================
``unit``             game unit being trained (1 … U)
``steps``            environment steps the learner has trained so far (all units), at the row's end
``updates``          gradient updates so far (all units), at the row's end
``reward``           mean per-step reward over the row's steps (the environment's reward)
``episode_return``   mean return (sum of rewards) of the training episodes that ended in the row's
                     steps; empty when none ended
``policy_loss``      A2C/PPO policy loss; SAC/TD3 actor loss (mean over the row's updates)
``value_loss``       A2C/PPO value loss; SAC/TD3 critic loss
``entropy``          mean entropy of the policy's action distribution (nats); A2C/PPO only
``ent_coef``         SAC's entropy coefficient
``explained_variance`` A2C/PPO: explained variance of the value function on the rollout
``action_mean``      mean of the actions sent to the environment over the row's steps and both
                     components (board units per step)
``action_std``       their standard deviation (population, over steps and components)
``grad_norm``        L2 norm of the policy's (A2C) or actor's (SAC/TD3) gradient before any
                     clipping, mean over the row's updates
``critic_grad_norm`` SAC/TD3: the same for the critic
==================== ===========================================================================

One row is one update for A2C (``n_steps`` environment steps); for learners that update every
step (SAC, TD3) one row aggregates :data:`ROW_STEPS` steps, so the files stay the same size.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Any

from conbots_cli.runtime.io import write_text_atomic

LEARNER_COLUMNS: tuple[str, ...] = (
    "unit",
    "steps",
    "updates",
    "reward",
    "episode_return",
    "policy_loss",
    "value_loss",
    "entropy",
    "ent_coef",
    "explained_variance",
    "action_mean",
    "action_std",
    "grad_norm",
    "critic_grad_norm",
)
"""The learner training log's columns (module docstring)."""

AXIS_COLUMNS: tuple[str, ...] = ("unit", "steps", "updates", "iteration", "timesteps")
"""Columns that are x-axes, not curves (not written to TensorBoard as scalars)."""

ROW_STEPS = 5
"""Environment steps per row for learners that update every step (SAC, TD3); A2C's default
``n_steps`` is 5 too, so both write 300 rows per game unit of 1500 steps."""

LOG_FILE = "training.csv"
"""The file name of a chain's log in its folder (``RUN/learners/learner-00/connected/training.csv``)."""
TENSORBOARD_DIR = "tensorboard"
"""The folder of a chain's TensorBoard events beside its log."""


def tensorboard_available() -> bool:
    """Whether ``tensorboard`` (the optional extra) is importable."""
    try:
        import tensorboard  # noqa: F401  (optional dependency, probed only)
    except ImportError:
        return False
    return True


def _cell(value: Any) -> str:
    """A CSV cell: empty for ``None``/NaN, integers as integers, floats with 8 significant digits."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return str(int(value))
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.8g}"
    try:
        number = float(value)  # numpy scalars, 0-d tensors
    except (TypeError, ValueError):
        return str(value)
    return _cell(int(number)) if number.is_integer() and "int" in type(value).__name__ else _cell(number)


def _kept_lines(path: Path, columns: Sequence[str], keep_through: int) -> list[str]:
    """The complete data lines of ``path`` whose ``unit`` is ≤ ``keep_through`` (none when the
    file is missing or has another header)."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return []
    lines = text.split("\n")
    if not lines or lines[0] != ",".join(columns):
        return []
    unit_index = list(columns).index("unit") if "unit" in columns else None
    kept = []
    for line in lines[1:-1]:  # the last piece is "" after a complete file, or a torn line
        cells = next(csv.reader([line]))
        if len(cells) != len(columns):
            break
        if unit_index is not None:
            try:
                if int(cells[unit_index]) > keep_through:
                    break
            except ValueError:
                break
        kept.append(line)
    return kept


class TrainingLog:
    """A per-update CSV training log (module docstring), with TensorBoard events when available.

    Args:
        path: The CSV file (its folder is made).
        columns: The header; rows may give any subset of it.
        keep_through: Resume: keep the rows of units ≤ this (``None``: start a new file).
        tensorboard_dir: Where to write TensorBoard events (``None``: none); ignored when
            ``tensorboard`` is not installed.
        tag_prefix: Prefix of the TensorBoard tags (``"learner/"`` → ``learner/reward``).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        columns: Sequence[str] = LEARNER_COLUMNS,
        *,
        keep_through: int | None = None,
        tensorboard_dir: str | os.PathLike[str] | None = None,
        tag_prefix: str = "",
    ) -> None:
        self.path = Path(path)
        self.columns = tuple(columns)
        kept = [] if keep_through is None else _kept_lines(self.path, self.columns, keep_through)
        write_text_atomic(self.path, "".join(line + "\n" for line in [",".join(self.columns), *kept]))
        self.rows_kept = len(kept)
        self._stream: IO[str] | None = open(self.path, "a", encoding="utf-8", newline="")
        self._tag_prefix = tag_prefix
        self._writer = None
        if tensorboard_dir is not None and tensorboard_available():
            self._writer = self._open_tensorboard(Path(tensorboard_dir), kept)

    def _open_tensorboard(self, folder: Path, kept: Sequence[str]) -> Any:
        from conbots_cli.runtime.event_file import EventFile  # needs the tensorboard extra

        purge = None
        if "steps" in self.columns:
            index = self.columns.index("steps")
            last = next(csv.reader([kept[-1]]))[index] if kept else ""
            purge = int(float(last)) + 1 if last else 0
        return EventFile(folder, purge_step=purge)

    def write(self, row: Mapping[str, float | int | str | None]) -> None:
        """Append one row (keys ⊆ ``columns``; missing keys are empty cells) and flush it."""
        self.write_rows([row])

    def write_rows(self, rows: Sequence[Mapping[str, float | int | str | None]]) -> None:
        """Append ``rows`` (each as :meth:`write`), then flush once: what a batched engine writes
        after a game unit (one flush per unit instead of one per update; a crash loses at most the
        rows of the unit being trained, which a resume drops anyway: module docstring)."""
        if self._stream is None:
            raise ValueError(f"{self.path}: the training log is closed")
        for row in rows:
            unknown = [key for key in row if key not in self.columns]
            if unknown:
                raise ValueError(f"{self.path}: unknown training-log column(s) {unknown}; columns are {list(self.columns)}")
        buffer = io.StringIO()
        writer = csv.writer(buffer, lineterminator="\n")
        for row in rows:
            writer.writerow([_cell(row.get(column)) for column in self.columns])
        self._stream.write(buffer.getvalue())
        self._stream.flush()
        if self._writer is not None:
            self._writer.add_scalars([self._scalars(row) for row in rows])

    def _scalars(self, row: Mapping[str, float | int | str | None]) -> tuple[dict[str, float], int | None]:
        """The row's numeric cells as TensorBoard scalars (tag → value) and its global step ``steps``."""
        values = {}
        for key, value in row.items():
            if key in AXIS_COLUMNS or value is None or isinstance(value, str):
                continue
            number = float(value)
            if not math.isnan(number):
                values[self._tag_prefix + key] = number
        step = row.get("steps", row.get("timesteps"))
        return values, None if step is None else int(step)

    def close(self) -> None:
        """Flush and close the file (and the TensorBoard writer); safe to call twice."""
        if self._stream is not None:
            self._stream.close()
            self._stream = None
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def __enter__(self) -> TrainingLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class ScalarEvents:
    """TensorBoard scalars of free-form metric dicts (the teacher's per-iteration metrics), written
    only when ``tensorboard`` is installed (else every call does nothing).

    ``purge_step``: on resume, the first step after the kept iterations; TensorBoard then hides the
    events a crashed run wrote past it, as :class:`TrainingLog` drops their rows.
    """

    def __init__(self, folder: str | os.PathLike[str], purge_step: int | None = None, tag_prefix: str = "") -> None:
        self._writer = None
        self._prefix = tag_prefix
        if tensorboard_available():
            from conbots_cli.runtime.event_file import EventFile  # needs the tensorboard extra

            self._writer = EventFile(folder, purge_step=purge_step)

    def write(self, metrics: Mapping[str, Any], step: int) -> None:
        """The finite numeric entries of ``metrics`` (axis keys skipped) as scalars at ``step``, in one event."""
        if self._writer is None:
            return
        scalars = {}
        for key, value in metrics.items():
            if key in AXIS_COLUMNS or isinstance(value, (str, bool)) or not isinstance(value, (int, float)):
                continue
            if math.isfinite(float(value)):
                scalars[self._prefix + key] = float(value)
        self._writer.add_scalars([(scalars, int(step))])

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def read_training_log(path: str | os.PathLike[str]) -> dict[str, list[float]]:
    """The columns of a training log as lists of floats (empty cells are NaN; a torn last line is
    skipped). ``{}`` for a missing or empty file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return {}
    lines = text.split("\n")
    header = next(csv.reader([lines[0]])) if lines and lines[0] else []
    data: dict[str, list[float]] = {column: [] for column in header}
    for line in lines[1:-1]:
        cells = next(csv.reader([line]))
        if len(cells) != len(header):
            break
        for column, cell in zip(header, cells):
            try:
                data[column].append(float(cell) if cell else math.nan)
            except ValueError:
                data[column].append(math.nan)
    return data


__all__ = [
    "AXIS_COLUMNS",
    "LEARNER_COLUMNS",
    "LOG_FILE",
    "ROW_STEPS",
    "ScalarEvents",
    "TENSORBOARD_DIR",
    "TrainingLog",
    "read_training_log",
    "tensorboard_available",
]
