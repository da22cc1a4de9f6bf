"""Teacher–learner recordings: the file format, validation, resampling, board mapping, and the
derivation of expert transitions (the stage ``recordings ──record-import──▶ expert dataset``).

A recording is a table (CSV or Parquet, the same columns) with one row per sample; see
``docs/recordings.md`` for the full description and an example. Required columns:

=====================  ======  ==================================================================
``session``            str     a recording session (one pair of subjects in one role assignment)
``trial``              int     trial number within the session; (session, trial) names a trial
``time``               float   seconds, strictly increasing within a trial
``teacher_x/_y``       float   teacher's cursor, workspace units
``learner_x/_y``       float   learner's cursor, workspace units
``target_x/_y``        float   the true target cursor, workspace units
``modality``           str     HH, LL, HL or LH (first letter: stiffness on the teacher), constant
                               within a trial
``teacher_subject``    str     who played the teacher (the partner without visual noise)
``learner_subject``    str     who played the learner (the partner with visual noise)
=====================  ======  ==================================================================

Optional: ``teacher_phi``, ``learner_phi`` (orientation, rad), ``force_teacher_x/_y``,
``force_learner_x/_y`` (measured forces) and ``synthetic`` (bool, true for simulated data). Other
columns are ignored. Rows are counted from 1 in messages (the CSV header line is not a row).

The import: every trial is resampled to ``steps + 1`` samples on a uniform time grid from its
first to its last sample (linear interpolation, :func:`numpy.interp`), mapped onto the board by a
:class:`Calibration`, clipped (teacher and learner to [3, 57], the target to [4, 56]) and rounded;
then each step t < ``steps`` gives one expert transition: observation (Υ, Λ, Ψ)(t) / 60 and action
Υ(t+1) − Υ(t) in board units. ``steps = 250`` (the paper's "250 step-long trajectory") gives 250
transitions from 251 samples, like one FC episode of 250 steps.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, ConfigDict, ValidationError, model_validator

from conbots_cli import __version__
from conbots_cli.board import physics
from conbots_cli.board.observation import encode_observation
from conbots_cli.tasks import fc_cursor
from conbots_cli.runtime.config import describe_validation_error
from conbots_cli.errors import ConbotsError
from conbots_cli.data.expert import ExpertDataset, save_expert_dataset
from conbots_cli.runtime.io import atomic_path, read_config_file, sha256_file, write_json_atomic

FloatArray = NDArray[np.float64]

STRING_COLUMNS: tuple[str, ...] = ("session", "modality", "teacher_subject", "learner_subject")
INT_COLUMNS: tuple[str, ...] = ("trial",)
POSITION_COLUMNS: tuple[str, ...] = (
    "teacher_x",
    "teacher_y",
    "learner_x",
    "learner_y",
    "target_x",
    "target_y",
)
REQUIRED_COLUMNS: tuple[str, ...] = (
    "session",
    "trial",
    "time",
    *POSITION_COLUMNS,
    "modality",
    "teacher_subject",
    "learner_subject",
)
OPTIONAL_FLOAT_COLUMNS: tuple[str, ...] = (
    "teacher_phi",
    "learner_phi",
    "force_teacher_x",
    "force_teacher_y",
    "force_learner_x",
    "force_learner_y",
)
OPTIONAL_COLUMNS: tuple[str, ...] = (*OPTIONAL_FLOAT_COLUMNS, "synthetic")
FLOAT_COLUMNS: tuple[str, ...] = ("time", *POSITION_COLUMNS, *OPTIONAL_FLOAT_COLUMNS)
COLUMN_ORDER: tuple[str, ...] = (
    "session",
    "trial",
    "time",
    *POSITION_COLUMNS,
    *OPTIONAL_FLOAT_COLUMNS,
    "modality",
    "teacher_subject",
    "learner_subject",
    "synthetic",
)
"""The order in which :func:`write_recording` writes the known columns."""

DEFAULT_STEPS = fc_cursor.FC_EPISODE_STEPS
MIN_SAMPLES = 10
"""A trial with fewer samples than this is refused: too short to resample meaningfully."""
RECORDING_SUFFIXES = {".csv": "csv", ".parquet": "parquet", ".pq": "parquet"}


# --------------------------------------------------------------------------------------------
# Calibration


class CalibrationModel(BaseModel):
    """The calibration file's schema (TOML, YAML or JSON; optionally under a ``calibration`` table).

    Either ``scale`` and ``offset`` (board = workspace · scale + offset, per axis), or
    ``workspace_x`` and ``workspace_y`` ranges mapped linearly onto ``board_x`` and ``board_y``
    (default [0, 60] each). With nothing given: the identity (data already in board units).
    """

    model_config = ConfigDict(extra="forbid")

    scale: tuple[float, float] | None = None
    offset: tuple[float, float] | None = None
    workspace_x: tuple[float, float] | None = None
    workspace_y: tuple[float, float] | None = None
    board_x: tuple[float, float] = (0.0, physics.BOARD_SIZE)
    board_y: tuple[float, float] = (0.0, physics.BOARD_SIZE)
    units: str | None = None
    """Free text naming the workspace unit (e.g. "m"); recorded in the manifest."""

    @model_validator(mode="after")
    def _one_form(self) -> CalibrationModel:
        ranges = self.workspace_x is not None or self.workspace_y is not None
        affine = self.scale is not None or self.offset is not None
        if ranges and affine:
            raise ValueError("give either scale/offset or workspace_x/workspace_y ranges, not both")
        if ranges and (self.workspace_x is None or self.workspace_y is None):
            raise ValueError("workspace_x and workspace_y must be given together")
        for name in ("workspace_x", "workspace_y", "board_x", "board_y"):
            pair = getattr(self, name)
            if pair is not None and pair[0] == pair[1]:
                raise ValueError(f"{name} {list(pair)}: the two ends must differ")
        if self.scale is not None and 0.0 in self.scale:
            raise ValueError(f"scale {list(self.scale)}: must be non-zero")
        values = [v for pair in (self.scale, self.offset, self.workspace_x, self.workspace_y) if pair for v in pair]
        if not np.isfinite(values + [*self.board_x, *self.board_y]).all():
            raise ValueError("calibration values must be finite")
        return self


@dataclass(frozen=True)
class Calibration:
    """A linear map from workspace units to board units, per axis: board = w · scale + offset."""

    scale: tuple[float, float] = (1.0, 1.0)
    offset: tuple[float, float] = (0.0, 0.0)
    units: str | None = None
    source: str | None = None
    """The calibration file it was read from, if any."""

    @classmethod
    def identity(cls) -> Calibration:
        """Data already in board units."""
        return cls()

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], source: str | None = None) -> Calibration:
        """Validate a calibration table (see :class:`CalibrationModel`)."""
        table = data.get("calibration", data) if isinstance(data, Mapping) else data
        try:
            model = CalibrationModel.model_validate(table)
        except ValidationError as exc:
            raise ConbotsError(describe_validation_error(exc, f"calibration {source}" if source else "calibration")) from None
        if model.workspace_x is not None and model.workspace_y is not None:
            scales, offsets = [], []
            for (w0, w1), (b0, b1) in ((model.workspace_x, model.board_x), (model.workspace_y, model.board_y)):
                scale = (b1 - b0) / (w1 - w0)
                scales.append(scale)
                offsets.append(b0 - w0 * scale)
            return cls(tuple(scales), tuple(offsets), model.units, source)  # type: ignore[arg-type]
        return cls(
            tuple(model.scale) if model.scale else (1.0, 1.0),  # type: ignore[arg-type]
            tuple(model.offset) if model.offset else (0.0, 0.0),  # type: ignore[arg-type]
            model.units,
            source,
        )

    @classmethod
    def from_file(cls, path: str | Path) -> Calibration:
        """Read a calibration sidecar (TOML, YAML or JSON)."""
        return cls.from_mapping(read_config_file(path), source=str(path))

    def apply(self, points: FloatArray) -> FloatArray:
        """Map workspace points ``(n, 2)`` to board units ``(n, 2)`` (no clipping)."""
        return np.asarray(points, dtype=np.float64) * np.asarray(self.scale) + np.asarray(self.offset)

    def to_dict(self) -> dict[str, Any]:
        return {
            "scale": list(self.scale),
            "offset": list(self.offset),
            "units": self.units,
            "file": self.source,
            "identity": self.scale == (1.0, 1.0) and self.offset == (0.0, 0.0),
        }


# --------------------------------------------------------------------------------------------
# Reading and validation


@dataclass
class RecordingTable:
    """The columns of a recording file as numpy arrays ``(rows,)`` (strings as object arrays)."""

    path: Path
    format: str
    columns: dict[str, NDArray[Any]]

    @property
    def n_rows(self) -> int:
        return int(len(self.columns["time"])) if "time" in self.columns else 0


@dataclass(frozen=True)
class Trial:
    """One validated trial, in workspace units.

    ``rows`` ``(n,)`` are the 0-based row indices in the file; ``time`` ``(n,)`` in seconds;
    ``teacher``, ``learner``, ``target`` ``(n, 2)``.
    """

    session: str
    trial: int
    modality: str
    teacher_subject: str
    learner_subject: str
    rows: NDArray[np.int64]
    time: FloatArray
    teacher: FloatArray
    learner: FloatArray
    target: FloatArray
    synthetic: bool = False

    @property
    def label(self) -> str:
        return f"session {self.session!r}, trial {self.trial}"


def detect_format(path: str | Path, fmt: str | None = None) -> str:
    """``csv``, ``parquet`` or ``sax`` from ``fmt`` (if not ``auto``/None) or the file suffix."""
    path = Path(path)
    if fmt and fmt != "auto":
        if fmt not in ("csv", "parquet", "sax"):
            raise ConbotsError(f"--format {fmt!r}: expected auto, csv, parquet or sax")
        return fmt
    suffix = path.suffix.lower()
    if suffix in RECORDING_SUFFIXES:
        return RECORDING_SUFFIXES[suffix]
    if suffix == ".zip":
        return "sax"
    raise ConbotsError(f"{path}: unknown file type {suffix!r}, expected .csv, .parquet or .zip (or give --format)")


def _arrow_types() -> dict[str, Any]:
    import pyarrow as pa

    types: dict[str, Any] = {name: pa.string() for name in STRING_COLUMNS}
    types.update({name: pa.int64() for name in INT_COLUMNS})
    types.update({name: pa.float64() for name in FLOAT_COLUMNS})
    types["synthetic"] = pa.bool_()
    return types


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _name_csv_column(path: Path, message: str) -> str:
    """Replace pyarrow's ``In CSV column #3:`` by the column's name from the header line."""
    import csv as csv_module
    import re

    match = re.match(r"In CSV column #(\d+): (.*)", message)
    if not match:
        return message
    try:
        with open(path, newline="", encoding="utf-8") as stream:
            header = next(csv_module.reader(stream))
        name = header[int(match.group(1))]
    except (OSError, StopIteration, IndexError, UnicodeDecodeError, csv_module.Error):
        return message
    return f"column {name!r}: {match.group(2)}"


def read_recording(path: str | Path, fmt: str | None = None) -> RecordingTable:
    """Read a CSV or Parquet recording into numpy columns (types checked, values not yet).

    Known columns are parsed as their types (pyarrow); a missing required column, a value that
    does not parse, or an empty file raise :class:`ConbotsError` naming the file and column.
    """
    import pyarrow as pa

    path = Path(path)
    kind = detect_format(path, fmt)
    if kind == "sax":
        raise ConbotsError(f"{path}: an archive is not a recording (use --format sax with record-import)")
    if not path.is_file():
        raise ConbotsError(f"recording {path}: not found")
    types = _arrow_types()
    try:
        if kind == "csv":
            from pyarrow import csv

            table = csv.read_csv(
                path,
                convert_options=csv.ConvertOptions(column_types=types, strings_can_be_null=False),
            )
        else:
            import pyarrow.parquet as pq

            table = pq.read_table(path)
    except pa.ArrowInvalid as exc:
        raise ConbotsError(f"recording {path}: {_name_csv_column(path, _first_line(exc))}") from None
    except OSError as exc:
        raise ConbotsError(f"recording {path}: unreadable ({_first_line(exc)})") from None
    names = set(table.column_names)
    missing = [name for name in REQUIRED_COLUMNS if name not in names]
    if missing:
        raise ConbotsError(
            f"recording {path}: missing column{'s' if len(missing) > 1 else ''} {', '.join(repr(m) for m in missing)}"
        )
    if table.num_rows == 0:
        raise ConbotsError(f"recording {path}: no rows")
    columns: dict[str, NDArray[Any]] = {}
    first_null: dict[str, int] = {}
    for name in (*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS):
        if name not in names:
            continue
        column = table.column(name)
        if column.type != types[name]:
            try:
                column = column.cast(types[name])
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as exc:
                raise ConbotsError(
                    f"recording {path}: column {name!r} has type {column.type}, expected {types[name]} ({_first_line(exc)})"
                ) from None
        if column.null_count and name not in first_null:
            first_null[name] = int(np.flatnonzero(column.is_null().to_numpy(zero_copy_only=False))[0])
        if name in STRING_COLUMNS:
            columns[name] = np.asarray(column.to_pylist(), dtype=object)
        else:
            columns[name] = column.to_numpy(zero_copy_only=False)
    recording = RecordingTable(path, kind, columns)
    if first_null:
        name, row = min(first_null.items(), key=lambda item: item[1])
        raise ConbotsError(f"recording {path}: column {name!r}: empty value at {_where(recording, row)}")
    return recording


def _where(table: RecordingTable, row: int) -> str:
    """``row N (session 's', trial t)`` for a 0-based row index."""
    session = table.columns["session"][row]
    trial = table.columns["trial"][row]
    if session is None or not np.isfinite(trial):
        return f"row {row + 1}"
    return f"row {row + 1} (session {session!r}, trial {int(trial)})"


def split_trials(table: RecordingTable, min_samples: int = MIN_SAMPLES) -> list[Trial]:
    """Validate a recording's values and cut it into trials (in order of first appearance).

    Checks, each failure a one-line :class:`ConbotsError` naming the file, column, session, trial
    and row: NaN or infinite numbers; empty strings; an unknown modality; a modality or subject
    that changes within a trial; the same subject in both roles; time not strictly increasing
    within a trial (in file order); fewer than ``min_samples`` samples in a trial.
    """
    path = table.path
    cols = table.columns
    for name in FLOAT_COLUMNS:
        if name in cols:
            bad = ~np.isfinite(cols[name])
            if bad.any():
                row = int(np.flatnonzero(bad)[0])
                raise ConbotsError(f"recording {path}: column {name!r}: {cols[name][row]} at {_where(table, row)}, expected a finite number")
    for name in STRING_COLUMNS:
        empty = np.array([not str(value).strip() for value in cols[name]], dtype=bool)
        if empty.any():
            row = int(np.flatnonzero(empty)[0])
            raise ConbotsError(f"recording {path}: column {name!r}: empty value at {_where(table, row)}")
    modality = np.array([str(value).strip().upper() for value in cols["modality"]], dtype=object)
    unknown = ~np.isin(modality, list(physics.MODALITIES))
    if unknown.any():
        row = int(np.flatnonzero(unknown)[0])
        raise ConbotsError(
            f"recording {path}: column 'modality': unknown value {cols['modality'][row]!r} at {_where(table, row)}, "
            f"expected one of {', '.join(physics.MODALITIES)}"
        )
    same = cols["teacher_subject"] == cols["learner_subject"]
    if same.any():
        row = int(np.flatnonzero(same)[0])
        raise ConbotsError(
            f"recording {path}: teacher_subject and learner_subject are both {cols['teacher_subject'][row]!r} at {_where(table, row)}"
        )

    _, session_codes = np.unique(cols["session"].astype(str), return_inverse=True)
    keys = np.stack([session_codes.ravel(), cols["trial"].astype(np.int64)], axis=1)
    _, first_rows, group = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    group = group.ravel()
    order = np.argsort(group, kind="stable")
    bounds = np.searchsorted(group[order], np.arange(len(first_rows) + 1))
    trials: list[Trial] = []
    for code in np.argsort(first_rows, kind="stable"):
        rows = order[bounds[code] : bounds[code + 1]]
        first = int(rows[0])
        for name, values in (
            ("modality", modality),
            ("teacher_subject", cols["teacher_subject"]),
            ("learner_subject", cols["learner_subject"]),
        ):
            changed = values[rows] != values[first]
            if changed.any():
                row = int(rows[np.flatnonzero(changed)[0]])
                raise ConbotsError(
                    f"recording {path}: column {name!r}: changes within the trial at {_where(table, row)} "
                    f"({values[first]!r} → {values[row]!r}), expected one value per trial"
                )
        time = cols["time"][rows].astype(np.float64)
        steps = np.diff(time)
        if (steps <= 0).any():
            k = int(np.flatnonzero(steps <= 0)[0])
            row = int(rows[k + 1])
            raise ConbotsError(
                f"recording {path}: column 'time': {time[k + 1]:g} after {time[k]:g} at {_where(table, row)}, "
                "expected strictly increasing time within a trial"
            )
        if len(rows) < min_samples:
            raise ConbotsError(
                f"recording {path}: session {cols['session'][first]!r}, trial {int(cols['trial'][first])} "
                f"(from row {first + 1}): {len(rows)} samples, at least {min_samples} needed to resample"
            )
        trials.append(
            Trial(
                session=str(cols["session"][first]),
                trial=int(cols["trial"][first]),
                modality=str(modality[first]),
                teacher_subject=str(cols["teacher_subject"][first]),
                learner_subject=str(cols["learner_subject"][first]),
                rows=rows.astype(np.int64),
                time=time,
                teacher=np.stack([cols["teacher_x"][rows], cols["teacher_y"][rows]], axis=1).astype(np.float64),
                learner=np.stack([cols["learner_x"][rows], cols["learner_y"][rows]], axis=1).astype(np.float64),
                target=np.stack([cols["target_x"][rows], cols["target_y"][rows]], axis=1).astype(np.float64),
                synthetic=bool(cols["synthetic"][rows].any()) if "synthetic" in cols else False,
            )
        )
    return trials


# --------------------------------------------------------------------------------------------
# Resampling, board mapping, transitions


def resample(time: FloatArray, values: FloatArray, samples: int) -> tuple[FloatArray, FloatArray]:
    """Resample ``values`` ``(n, k)`` taken at ``time`` ``(n,)`` onto ``samples`` equally spaced
    instants from ``time[0]`` to ``time[-1]`` by linear interpolation (:func:`numpy.interp`).

    Returns ``(grid (samples,), resampled (samples, k))``.
    """
    time = np.asarray(time, dtype=np.float64)
    values = np.asarray(values, dtype=np.float64)
    grid = np.linspace(time[0], time[-1], samples)
    columns = [np.interp(grid, time, values[:, j]) for j in range(values.shape[1])]
    return grid, np.stack(columns, axis=1)


@dataclass(frozen=True)
class BoardTrajectory:
    """A trial resampled and mapped onto the board: ``teacher``, ``learner``, ``target`` are
    ``(steps + 1, 2)`` in board units (clipped, rounded), ``time`` ``(steps + 1,)`` seconds."""

    time: FloatArray
    teacher: FloatArray
    learner: FloatArray
    target: FloatArray


def to_board(
    trial: Trial,
    calibration: Calibration,
    steps: int = DEFAULT_STEPS,
    decimals: int = physics.DECIMALS,
) -> BoardTrajectory:
    """Resample ``trial`` to ``steps + 1`` samples, map it to the board, clip and round.

    Teacher and learner are clipped to the agent range [3, 57], the target to the target range
    [4, 56]; all are rounded to ``decimals`` (2 like the environments; the published archives
    hold whole units, ``decimals = 0``).
    """
    stacked = np.concatenate([trial.teacher, trial.learner, trial.target], axis=1)
    grid, values = resample(trial.time, stacked, steps + 1)
    teacher, learner, target = (calibration.apply(values[:, 2 * i : 2 * i + 2]) for i in range(3))
    agents = (physics.AGENT_LOW, physics.AGENT_HIGH)
    return BoardTrajectory(
        time=grid,
        teacher=np.round(np.clip(teacher, *agents), decimals),
        learner=np.round(np.clip(learner, *agents), decimals),
        target=np.round(np.clip(target, physics.TARGET_LOW, physics.TARGET_HIGH), decimals),
    )


def expert_transitions(
    teacher: FloatArray, learner: FloatArray, target: FloatArray, decimals: int | None = None
) -> tuple[FloatArray, FloatArray]:
    """Transitions of one trajectory of ``T + 1`` board positions ``(T + 1, 2)`` each.

    Returns ``(observations (T, 6), actions (T, 2))``: observation t = (Υ, Λ, Ψ)(t) / 60 and
    action t = Υ(t+1) − Υ(t) in board units (rounded to ``decimals`` when given, which removes
    the float residue of the subtraction).
    """
    teacher = np.asarray(teacher, dtype=np.float64)
    observations = encode_observation(teacher[:-1], learner[:-1], target[:-1], dtype=np.float64)
    actions = np.diff(teacher, axis=0)
    if decimals is not None:
        actions = np.round(actions, decimals) + 0.0  # + 0.0 turns -0.0 into 0.0
    return observations, actions


def build_expert_datasets(
    trials: Sequence[Trial],
    calibration: Calibration,
    *,
    steps: int = DEFAULT_STEPS,
    decimals: int = physics.DECIMALS,
    drop_still: bool = False,
    source: str,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, ExpertDataset]:
    """One :class:`ExpertDataset` per modality present in ``trials`` (trajectories in file order).

    Each trial gives ``steps`` transitions; with ``drop_still``, the transitions whose action is
    zero (the teacher did not move at this resolution) are left out, as in the published archives
    (whose 100 trajectories per modality hold 191–241 transitions, none with a zero action: whole
    units, ``decimals = 0``, and still steps removed). A trial left without transitions is
    skipped. The datasets' metadata lists, per trajectory, its session, trial, subjects, sample
    count, duration and transition count.
    """
    if steps < 1:
        raise ConbotsError(f"--steps {steps}: expected at least 1")
    parts: dict[str, list[tuple[FloatArray, FloatArray]]] = {}
    index: dict[str, list[dict[str, Any]]] = {}
    synthetic: dict[str, bool] = {}
    for done, trial in enumerate(trials, start=1):
        board = to_board(trial, calibration, steps, decimals)
        obs, act = expert_transitions(board.teacher, board.learner, board.target, decimals)
        if drop_still:
            moving = np.any(act != 0.0, axis=1)
            obs, act = obs[moving], act[moving]
        if progress is not None:
            progress(done, len(trials))
        if len(obs) == 0:
            continue
        parts.setdefault(trial.modality, []).append((obs, act))
        index.setdefault(trial.modality, []).append(
            {
                "session": trial.session,
                "trial": trial.trial,
                "teacher_subject": trial.teacher_subject,
                "learner_subject": trial.learner_subject,
                "samples": int(len(trial.time)),
                "duration_s": float(trial.time[-1] - trial.time[0]),
                "transitions": int(len(obs)),
            }
        )
        synthetic[trial.modality] = synthetic.get(trial.modality, False) or trial.synthetic
    datasets: dict[str, ExpertDataset] = {}
    for modality in sorted(parts):
        obs = np.concatenate([o for o, _ in parts[modality]])
        act = np.concatenate([a for _, a in parts[modality]])
        starts = np.zeros(len(obs), dtype=bool)
        lengths = [len(o) for o, _ in parts[modality]]
        starts[np.cumsum([0, *lengths[:-1]])] = True
        datasets[modality] = ExpertDataset(
            observations=obs,
            actions=act,
            episode_starts=starts,
            modality=modality,
            source=source,
            synthetic=synthetic[modality],
            metadata={
                "steps": steps,
                "decimals": decimals,
                "drop_still": drop_still,
                "trajectories": index[modality],
            },
        )
    return datasets


# --------------------------------------------------------------------------------------------
# Writing recordings and import outputs


def write_recording(path: str | Path, columns: Mapping[str, Sequence[Any] | NDArray[Any]], metadata: Mapping[str, str] | None = None) -> Path:
    """Write a recording (CSV or Parquet by suffix) atomically; known columns in
    :data:`COLUMN_ORDER`, then any others. Parquet files carry ``metadata`` in their schema."""
    import pyarrow as pa

    path = Path(path)
    kind = detect_format(path)
    if kind == "sax":
        raise ConbotsError(f"{path}: a recording must end in .csv or .parquet")
    types = _arrow_types()
    names = [name for name in COLUMN_ORDER if name in columns] + [name for name in columns if name not in COLUMN_ORDER]
    arrays = [pa.array(np.asarray(columns[name]).tolist() if name in STRING_COLUMNS else columns[name], type=types.get(name)) for name in names]
    table = pa.table(arrays, names=names)
    if metadata:
        table = table.replace_schema_metadata({str(k): str(v) for k, v in metadata.items()})
    with atomic_path(path, suffix=path.suffix) as temporary:
        if kind == "csv":
            from pyarrow import csv

            csv.write_csv(table, temporary)
        else:
            import pyarrow.parquet as pq

            pq.write_table(table, temporary)
    return path


def _package_versions() -> dict[str, str]:
    versions = {"python": sys.version.split()[0]}
    for name in ("numpy", "pyarrow", "pydantic"):
        try:
            versions[name] = version(name)
        except PackageNotFoundError:
            pass
    return versions


def dataset_file_name(modality: str) -> str:
    """``expert_<MODALITY>.npz``: the file of one modality's expert dataset in an import folder."""
    return f"expert_{modality}.npz"


def write_import(
    out: str | Path,
    datasets: Mapping[str, ExpertDataset],
    *,
    source: Mapping[str, Any],
    command: Mapping[str, Any],
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Write the expert datasets (``expert_<M>.npz`` + card each) and then ``manifest.json``.

    The manifest is written last, so a folder with a manifest is complete. Expert files listed by
    an older manifest in the same folder but not produced now are removed. Returns the manifest.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ConbotsError(f"--out {out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    manifest_path = out / "manifest.json"
    stale: set[str] = set()
    if manifest_path.is_file():
        try:
            old = json.loads(manifest_path.read_text(encoding="utf-8"))
            stale = {str(entry.get("file")) for entry in old.get("datasets", {}).values() if isinstance(entry, dict)}
        except (OSError, ValueError, AttributeError):
            stale = set()
    entries: dict[str, Any] = {}
    for modality, dataset in datasets.items():
        file_name = dataset_file_name(modality)
        card = save_expert_dataset(dataset, out / file_name)
        entries[modality] = {
            "file": file_name,
            "card": card.name,
            "sha256": sha256_file(out / file_name),
            "trajectories": dataset.n_trajectories,
            "transitions": dataset.n_transitions,
            "synthetic": dataset.synthetic,
            "summary": dataset.summary(),
        }
    for name in stale - {entry["file"] for entry in entries.values()}:
        if name.startswith("expert_") and name.endswith(".npz") and "/" not in name:
            (out / name).unlink(missing_ok=True)
            (out / name).with_suffix(".json").unlink(missing_ok=True)
    manifest: dict[str, Any] = {
        "kind": "conbots.record-import",
        "format_version": 1,
        "conbots_version": __version__,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "command": dict(command),
        "source": dict(source),
        "synthetic": any(d.synthetic for d in datasets.values()),
        "trajectories_per_modality": {m: d.n_trajectories for m, d in datasets.items()},
        "transitions": sum(d.n_transitions for d in datasets.values()),
        "datasets": entries,
        **(dict(extra) if extra else {}),
        "package_versions": _package_versions(),
    }
    write_json_atomic(manifest_path, manifest)
    return manifest


@dataclass
class ImportResult:
    """What :func:`import_recording` produced."""

    manifest: dict[str, Any]
    datasets: dict[str, ExpertDataset] = field(default_factory=dict)


def import_recording(
    path: str | Path,
    out: str | Path,
    *,
    calibration: Calibration | None = None,
    steps: int = DEFAULT_STEPS,
    decimals: int = physics.DECIMALS,
    drop_still: bool = False,
    fmt: str | None = None,
    min_samples: int = MIN_SAMPLES,
    command: Mapping[str, Any] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> ImportResult:
    """Validate, resample and map a CSV/Parquet recording; write one expert dataset per modality
    and a manifest into ``out``."""
    if not 0 <= decimals <= 6:
        raise ConbotsError(f"--decimals {decimals}: expected 0..6")
    if min_samples < 2:
        raise ConbotsError(f"--min-samples {min_samples}: expected at least 2")
    calibration = calibration or Calibration.identity()
    table = read_recording(path, fmt)
    trials = split_trials(table, min_samples)
    synthetic = any(trial.synthetic for trial in trials)
    source_label = "simulated" if synthetic else f"recording {Path(path).name}"
    datasets = build_expert_datasets(
        trials,
        calibration,
        steps=steps,
        decimals=decimals,
        drop_still=drop_still,
        source=source_label,
        progress=progress,
    )
    if not datasets:
        raise ConbotsError(f"recording {path}: no transitions left (the teacher never moves)")
    subjects = {t.teacher_subject for t in trials} | {t.learner_subject for t in trials}
    source = {
        "path": str(path),
        "format": table.format,
        "sha256": sha256_file(path),
        "label": source_label,
        "rows": table.n_rows,
        "sessions": len({t.session for t in trials}),
        "trials": len(trials),
        "subjects": len(subjects),
        "optional_columns": [name for name in OPTIONAL_COLUMNS if name in table.columns],
    }
    extra = {
        "calibration": calibration.to_dict(),
        "resampling": {
            "steps": steps,
            "samples_per_trajectory": steps + 1,
            "method": "linear interpolation in time (numpy.interp) on a uniform grid from the first to the last sample",
            "min_samples": min_samples,
            "drop_still": drop_still,
        },
        "board": {
            "agent_range": [physics.AGENT_LOW, physics.AGENT_HIGH],
            "target_range": [physics.TARGET_LOW, physics.TARGET_HIGH],
            "decimals": decimals,
        },
    }
    manifest = write_import(out, datasets, source=source, command=command or {}, extra=extra)
    return ImportResult(manifest, datasets)
