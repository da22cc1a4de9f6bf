"""Teachers: callables that map the teacher's observation to its action.

A teacher observes 6 numbers in [0, 1], (Υx, Υy, Λx, Λy, Ψx, Ψy) / 60, holding the *true* target Ψ,
and answers with a displacement of 2 numbers in board units per step, clipped to [−2, 2].
Everything here is batched in numpy: :meth:`BatchTeacher.act` takes ``(n, 6)`` observations and
returns ``(n, 2)`` actions, so one code path serves a gymnasium environment (``n = 1``) and a batch
of evaluation episodes.

Implementations
---------------
* :class:`OracleTeacher` — walks straight at the true target (a reference, not a model).
* :class:`MlpTeacher` — the 6 → 64 → 64 → 2 tanh policy network of the paper's GAIL teachers;
  its deterministic action is the network's mean, clipped to [−2, 2].

Files
-----
* The published archives (``HH_teacher.zip`` …), written by the TF1-era stable-baselines, are read
  by :func:`load_archive_teacher`. Only the ``parameters`` member (a zip of ``.npy`` files) and the
  JSON ``data`` member are read, with ``allow_pickle=False`` and ``json``: no TensorFlow and no
  unpickling (the archive's ``expert_dataset`` pickle is never touched here).
* The project's own format is a pair of files with a common stem, by default
  ``<directory>/teacher.safetensors`` and ``<directory>/teacher.json``:

  - ``teacher.safetensors`` holds the weights in the orientation of :class:`torch.nn.Linear`
    (``weight`` is ``(out, in)``, so a layer computes ``x @ weight.T + bias``)::

        pi_fc0.weight (64, 6)   pi_fc0.bias (64,)
        pi_fc1.weight (64, 64)  pi_fc1.bias (64,)
        pi.weight     (2, 64)   pi.bias     (2,)
        pi.logstd     (1, 2)    (optional; the log standard deviation of the stochastic policy)

  - ``teacher.json`` is the card: ``format`` ("conbots-teacher"), ``format_version``, ``kind``
    ("mlp"), ``modality``, ``stiffness``, ``source`` (e.g. ``"archive:HH_teacher.zip sha256:…"`` or
    ``"gail"``), ``data_checksum``, ``hyperparameters``, ``metrics``, ``snapshot``, ``created``
    (ISO 8601, UTC) and ``weights`` (file name, its SHA-256, dtype, layer sizes). The weights'
    checksum ties the two files together: a card and weights from different saves are refused.

:func:`resolve_teacher` turns a command-line spec (``"oracle"``, an archive ``.zip``, a teacher
directory or its ``teacher.json``) into a teacher; :func:`teacher_checksum` names it in manifests.
"""

from __future__ import annotations

import hashlib
import io
import json
import re
import zipfile
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from conbots_cli.board import physics
from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.io import atomic_path, sha256_file, write_json_atomic

FloatArray = NDArray[np.float64]

OBSERVATION_SIZE = 6
ACTION_SIZE = 2

TEACHER_FORMAT = "conbots-teacher"
TEACHER_FORMAT_VERSION = 1
WEIGHTS_FILE = "teacher.safetensors"
CARD_FILE = "teacher.json"
CARD_KEYS: tuple[str, ...] = (
    "modality",
    "stiffness",
    "source",
    "data_checksum",
    "hyperparameters",
    "metrics",
    "snapshot",
    "created",
)
"""Keys every saved card carries (``None`` where unknown), besides the format fields."""

ARCHIVE_PARAMETERS: dict[str, str] = {
    "w0": "model/pi_fc0/w:0",
    "b0": "model/pi_fc0/b:0",
    "w1": "model/pi_fc1/w:0",
    "b1": "model/pi_fc1/b:0",
    "w2": "model/pi/w:0",
    "b2": "model/pi/b:0",
    "logstd": "model/pi/logstd:0",
}
"""Constructor argument of :class:`MlpTeacher` → array name in a published archive's
``parameters`` member (stored there as ``<name>.npy``)."""

ARCHIVE_SHAPES: dict[str, tuple[int, ...]] = {
    "w0": (6, 64),
    "b0": (64,),
    "w1": (64, 64),
    "b1": (64,),
    "w2": (64, 2),
    "b2": (2,),
    "logstd": (1, 2),
}
"""Shapes of the published archives' policy arrays (the paper's 6 → 64 → 64 → 2 network)."""

SAFETENSORS_NAMES: dict[str, str] = {
    "w0": "pi_fc0.weight",
    "b0": "pi_fc0.bias",
    "w1": "pi_fc1.weight",
    "b1": "pi_fc1.bias",
    "w2": "pi.weight",
    "b2": "pi.bias",
    "logstd": "pi.logstd",
}
"""Constructor argument of :class:`MlpTeacher` → tensor name in ``teacher.safetensors``. Weights
(``w*``) are stored transposed, ``(out, in)`` like :class:`torch.nn.Linear`."""

_MAX_MEMBER_BYTES = 64 * 1024 * 1024
"""Archive members larger than this are refused (the published ones are ~2 MB): no zip bombs."""


# --------------------------------------------------------------------------------------------
# The protocol


class BatchTeacher(ABC):
    """A teacher: ``(n, 6)`` observations in [0, 1] → ``(n, 2)`` actions in board units per step.

    Subclasses implement :meth:`act`, returning actions already clipped to [−2, 2]. Calling the
    teacher accepts one observation ``(6,)`` (returns ``(2,)``) or a batch ``(n, 6)`` (returns
    ``(n, 2)``), so a teacher can be attached wherever a per-observation callable is expected.
    """

    card: dict[str, Any] = {}
    """Provenance of the teacher (see the module docstring); empty when there is none."""

    @abstractmethod
    def act(self, observations: NDArray[np.floating]) -> FloatArray:
        """Actions ``(n, 2)`` (board units per step, within [−2, 2]) for observations ``(n, 6)``."""

    def __call__(self, observation: ArrayLike) -> FloatArray:
        """Action ``(2,)`` for one observation ``(6,)``, or ``(n, 2)`` for a batch ``(n, 6)``."""
        array = np.asarray(observation, dtype=np.float64)
        if array.shape == (OBSERVATION_SIZE,):
            return self.act(_check_batch(array[None, :]))[0]
        return self.act(_check_batch(array))


def _check_batch(observations: ArrayLike) -> FloatArray:
    """``observations`` as a float64 ``(n, 6)`` array; ``ValueError`` naming the shape otherwise."""
    array = np.asarray(observations, dtype=np.float64)
    if array.ndim != 2 or array.shape[1] != OBSERVATION_SIZE:
        raise ValueError(
            f"teacher observations of shape {array.shape}: expected ({OBSERVATION_SIZE},) or (n, {OBSERVATION_SIZE})"
        )
    return array


class CallableTeacher(BatchTeacher):
    """A per-observation callable ``(6,) → 2 numbers`` seen as a :class:`BatchTeacher`.

    The callable is applied row by row; its answers are reshaped to ``(2,)``, checked to be finite
    and clipped to [−2, 2].
    """

    def __init__(self, function: Callable[[NDArray[np.float64]], ArrayLike]) -> None:
        if not callable(function):
            raise ValueError(f"teacher {function!r}: expected a callable mapping a (6,) observation to 2 numbers")
        self.function = function
        self.card = {"kind": "callable", "source": repr(function)}

    def act(self, observations: NDArray[np.floating]) -> FloatArray:
        batch = _check_batch(observations)
        actions = np.empty((batch.shape[0], ACTION_SIZE))
        for row, observation in enumerate(batch):
            answer = np.asarray(self.function(observation), dtype=np.float64)
            if answer.size != ACTION_SIZE:
                raise ValueError(f"teacher {self.function!r} returned shape {answer.shape}: expected 2 numbers")
            actions[row] = answer.reshape(ACTION_SIZE)
        if not np.isfinite(actions).all():
            raise ValueError(f"teacher {self.function!r} returned NaN or infinite actions")
        return physics.clip_actions(actions)


def as_batch_teacher(teacher: BatchTeacher | Callable[[NDArray[np.float64]], ArrayLike]) -> BatchTeacher:
    """``teacher`` itself when it is a :class:`BatchTeacher`, else a :class:`CallableTeacher` around it."""
    if isinstance(teacher, BatchTeacher):
        return teacher
    return CallableTeacher(teacher)


# --------------------------------------------------------------------------------------------
# Implementations


class OracleTeacher(BatchTeacher):
    """Moves straight toward the true target: action = clip(Ψ − Υ, −2, 2) in board units.

    A reference teacher that needs no training: observations are positions / 60, so
    Ψ − Υ = 60·(obs[4:6] − obs[0:2]). Board positions are multiples of 0.01 (the physics rounds
    them), so the positions are recovered by rounding 60·obs to 2 decimals: this undoes the float32
    observation's error (~1e−6) and makes the oracle's actions exact.
    """

    def __init__(self) -> None:
        self.card = {"kind": "oracle", "source": "oracle"}

    def act(self, observations: NDArray[np.floating]) -> FloatArray:
        batch = _check_batch(observations)
        positions = np.round(batch * physics.BOARD_SIZE, physics.DECIMALS)
        return physics.clip_actions(positions[:, 4:6] - positions[:, 0:2])

    def __repr__(self) -> str:
        return "OracleTeacher()"


class MlpTeacher(BatchTeacher):
    """The GAIL teachers' policy network: 6 → h0 → h1 → 2 with tanh (the paper's: h0 = h1 = 64).

    Weights in the archives' orientation (``x @ w + b``): ``w0`` (6, h0), ``b0`` (h0,), ``w1``
    (h0, h1), ``b1`` (h1,), ``w2`` (h1, 2), ``b2`` (2,), optional ``logstd`` (1, 2). The
    deterministic action is the mean ``tanh(tanh(x w0 + b0) w1 + b1) w2 + b2`` clipped to [−2, 2].

    The forward pass is hand-written in numpy (float64) rather than run through torch: it is three
    matrix products, and a teacher is queried once per environment step, where torch's per-call
    overhead would dominate. The stored arrays keep their dtype (float32 for the archives) so that
    saving and loading is exact.
    """

    def __init__(
        self,
        w0: ArrayLike,
        b0: ArrayLike,
        w1: ArrayLike,
        b1: ArrayLike,
        w2: ArrayLike,
        b2: ArrayLike,
        logstd: ArrayLike | None = None,
        card: Mapping[str, Any] | None = None,
    ) -> None:
        arrays = {"w0": w0, "b0": b0, "w1": w1, "b1": b1, "w2": w2, "b2": b2}
        if logstd is not None:
            arrays["logstd"] = logstd
        self.parameters: dict[str, np.ndarray] = {}
        for name, value in arrays.items():
            array = np.asarray(value)
            if not np.issubdtype(array.dtype, np.floating):
                array = array.astype(np.float64)
            if not np.isfinite(array).all():
                raise ValueError(f"MLP teacher parameter {name}: holds NaN or infinite values")
            self.parameters[name] = array
        self._check_shapes()
        self._w0, self._b0, self._w1, self._b1, self._w2, self._b2 = (
            self.parameters[name].astype(np.float64) for name in ("w0", "b0", "w1", "b1", "w2", "b2")
        )
        self.card = dict(card or {"kind": "mlp"})

    def _check_shapes(self) -> None:
        p = self.parameters
        h0 = p["w0"].shape[-1] if p["w0"].ndim == 2 else -1
        h1 = p["w1"].shape[-1] if p["w1"].ndim == 2 else -1
        expected = {
            "w0": (OBSERVATION_SIZE, h0),
            "b0": (h0,),
            "w1": (h0, h1),
            "b1": (h1,),
            "w2": (h1, ACTION_SIZE),
            "b2": (ACTION_SIZE,),
            "logstd": (1, ACTION_SIZE),
        }
        if h0 < 1 or h1 < 1:
            raise ValueError(
                f"MLP teacher weights w0 {p['w0'].shape}, w1 {p['w1'].shape}: expected 2-d arrays (6, h0) and (h0, h1)"
            )
        for name, array in p.items():
            if array.shape != expected[name]:
                raise ValueError(f"MLP teacher parameter {name} has shape {array.shape}: expected {expected[name]}")

    @property
    def hidden_sizes(self) -> tuple[int, int]:
        """Widths of the two hidden layers."""
        return int(self._w0.shape[1]), int(self._w1.shape[1])

    @property
    def logstd(self) -> FloatArray | None:
        """Log standard deviation ``(1, 2)`` of the stochastic policy, if known."""
        value = self.parameters.get("logstd")
        return None if value is None else value.astype(np.float64)

    def mean(self, observations: NDArray[np.floating]) -> FloatArray:
        """The network's unclipped mean action ``(n, 2)`` for observations ``(n, 6)``."""
        batch = _check_batch(observations)
        hidden = np.tanh(batch @ self._w0 + self._b0)
        hidden = np.tanh(hidden @ self._w1 + self._b1)
        return hidden @ self._w2 + self._b2

    def act(self, observations: NDArray[np.floating]) -> FloatArray:
        return physics.clip_actions(self.mean(observations))

    def state_dict(self) -> dict[str, np.ndarray]:
        """The tensors of ``teacher.safetensors`` (names in :data:`SAFETENSORS_NAMES`, weights
        ``(out, in)``), contiguous, in the stored dtype."""
        tensors = {}
        for name, array in self.parameters.items():
            stored = array.T if name.startswith("w") else array
            tensors[SAFETENSORS_NAMES[name]] = np.ascontiguousarray(stored)
        return tensors

    @classmethod
    def from_state_dict(cls, tensors: Mapping[str, ArrayLike], card: Mapping[str, Any] | None = None) -> MlpTeacher:
        """The teacher of a :meth:`state_dict` mapping; ``ValueError`` naming a missing tensor."""
        arguments: dict[str, Any] = {}
        for name, key in SAFETENSORS_NAMES.items():
            if key not in tensors:
                if name == "logstd":
                    continue
                raise ValueError(f"tensor {key!r} is missing (expected {', '.join(SAFETENSORS_NAMES.values())})")
            array = np.asarray(tensors[key])
            arguments[name] = array.T if name.startswith("w") else array
        return cls(**arguments, card=card)

    def __repr__(self) -> str:
        return f"MlpTeacher(hidden_sizes={self.hidden_sizes}, source={self.card.get('source')!r})"


# --------------------------------------------------------------------------------------------
# The published archives


def _read_member(archive: zipfile.ZipFile, name: str, where: str) -> bytes:
    info = archive.getinfo(name)
    if info.file_size > _MAX_MEMBER_BYTES:
        raise ConbotsError(f"{where}: member {name!r} is {info.file_size} bytes, more than the {_MAX_MEMBER_BYTES} allowed")
    try:
        return archive.read(name)
    except (zipfile.BadZipFile, OSError, EOFError, ValueError) as exc:  # CRC errors, truncated data
        raise ConbotsError(f"{where}: member {name!r} is corrupt ({exc})") from None


def modality_from_name(name: str) -> str | None:
    """The modality that an archive's file name starts with (``HH_teacher.zip`` → ``"HH"``)."""
    match = re.match(r"^(HH|HL|LH|LL)(?![A-Za-z0-9])", Path(name).name.upper())
    return match.group(1) if match else None


def _archive_hyperparameters(raw: bytes | None) -> dict[str, Any] | None:
    """The scalar entries of an archive's JSON ``data`` member (hyper-parameters of the GAIL run).

    Serialized objects (``policy``, spaces, ``expert_dataset``) are skipped, never decoded.
    ``None`` when the member is absent or not JSON: it is provenance, not needed to act.
    """
    if raw is None:
        return None
    try:
        data = json.loads(raw)
    except (UnicodeDecodeError, json.JSONDecodeError):
        return None
    if not isinstance(data, dict):
        return None
    return {
        key: value
        for key, value in data.items()
        if isinstance(value, (bool, int, float, str)) or value is None
    }


def load_archive_teacher(path: str | Path) -> MlpTeacher:
    """The policy of a published stable-baselines (TF1) GAIL archive ``.zip``, as an MLP teacher.

    Reads the archive's ``parameters`` member (a zip of ``.npy`` arrays, see
    :data:`ARCHIVE_PARAMETERS`) with ``np.load(..., allow_pickle=False)``; the training leftovers
    (``vf_*``, ``q``, ``oldpi/*``, ``adversary/*``) are ignored. The returned teacher's ``card``
    names the archive and its SHA-256, the modality read off the file name, the checksum of the
    ``data`` member (which holds the expert demonstrations) and the run's hyper-parameters.

    Raises :class:`ConbotsError` naming the file for a missing file, a file that is not a zip, a
    missing or corrupt member, or arrays of the wrong shape.
    """
    path = Path(path)
    where = f"teacher archive {path}"
    if not path.is_file():
        raise ConbotsError(f"{where}: not found")
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            if "parameters" not in names:
                raise ConbotsError(f"{where}: no 'parameters' member (expected a stable-baselines model archive)")
            inner = _read_member(archive, "parameters", where)
            data = _read_member(archive, "data", where) if "data" in names else None
    except zipfile.BadZipFile:
        raise ConbotsError(f"{where}: not a zip archive") from None
    except OSError as exc:
        raise ConbotsError(f"{where}: unreadable ({exc.strerror or exc})") from None

    arrays: dict[str, np.ndarray] = {}
    inner_where = f"{where}: member 'parameters'"
    try:
        with zipfile.ZipFile(io.BytesIO(inner)) as parameters:
            members = set(parameters.namelist())
            missing = [f"{name}.npy" for name in ARCHIVE_PARAMETERS.values() if f"{name}.npy" not in members]
            missing = [name for name in missing if name != f"{ARCHIVE_PARAMETERS['logstd']}.npy"]
            if missing:
                raise ConbotsError(f"{inner_where}: missing {', '.join(missing)}")
            for argument, name in ARCHIVE_PARAMETERS.items():
                member = f"{name}.npy"
                if member not in members:
                    continue
                raw = _read_member(parameters, member, inner_where)
                try:
                    array = np.load(io.BytesIO(raw), allow_pickle=False)
                except (ValueError, OSError, EOFError) as exc:
                    raise ConbotsError(f"{inner_where}: {member} is not a plain .npy array ({exc})") from None
                if array.shape != ARCHIVE_SHAPES[argument]:
                    raise ConbotsError(
                        f"{inner_where}: {member} has shape {array.shape}, expected {ARCHIVE_SHAPES[argument]}"
                    )
                arrays[argument] = array
    except zipfile.BadZipFile:
        raise ConbotsError(f"{inner_where}: not a zip of .npy files") from None

    modality = modality_from_name(path.name)
    stiffness = physics.MODALITIES[modality] if modality else None
    card = {
        "kind": "mlp",
        "modality": modality,
        "stiffness": [stiffness.teacher, stiffness.learner] if stiffness else None,
        "source": f"archive:{path.name} sha256:{sha256_file(path)}",
        "data_checksum": hashlib.sha256(data).hexdigest() if data is not None else None,
        "hyperparameters": _archive_hyperparameters(data),
        "metrics": {},
        "snapshot": None,
    }
    try:
        return MlpTeacher(**arrays, card=card)
    except ValueError as exc:
        raise ConbotsError(f"{where}: {exc}") from None


# --------------------------------------------------------------------------------------------
# The project's format


def _json_ready(value: Any) -> Any:
    """``value`` with numpy scalars and arrays turned into plain Python (for the card)."""
    if isinstance(value, Mapping):
        return {str(key): _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def save_teacher(teacher: MlpTeacher, directory: str | Path, card: Mapping[str, Any] | None = None) -> Path:
    """Write ``teacher`` as ``directory/teacher.safetensors`` + ``directory/teacher.json``.

    ``card`` (default: ``teacher.card``) supplies ``modality``, ``stiffness``, ``source``,
    ``data_checksum``, ``hyperparameters``, ``metrics``, ``snapshot`` and any extra keys; missing
    ones are written as ``None``, ``created`` defaults to now (UTC). The format fields
    (``format``, ``format_version``, ``kind``, ``weights``) are always this function's.

    Each file goes through a temporary file and a rename, weights first and the card last; the
    card records the weights' SHA-256, so a reader never mistakes half an update for a teacher.
    Returns the directory.
    """
    if not isinstance(teacher, MlpTeacher):
        raise ValueError(f"save_teacher: {teacher!r}: only MLP teachers can be saved")
    from safetensors.numpy import save_file

    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise ConbotsError(f"teacher directory {directory}: exists and is not a directory")
    directory.mkdir(parents=True, exist_ok=True)
    tensors = teacher.state_dict()
    weights_path = directory / WEIGHTS_FILE
    with atomic_path(weights_path, suffix=".safetensors") as temporary:
        save_file(tensors, str(temporary), metadata={"format": TEACHER_FORMAT, "kind": "mlp"})
    given = dict(teacher.card if card is None else card)
    full: dict[str, Any] = {"format": TEACHER_FORMAT, "format_version": TEACHER_FORMAT_VERSION, "kind": "mlp"}
    for key in CARD_KEYS:
        full[key] = given.get(key)
    if full["created"] is None:
        full["created"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
    for key, value in given.items():
        if key not in full and key != "weights":
            full[key] = value
    full["weights"] = {
        "file": WEIGHTS_FILE,
        "sha256": sha256_file(weights_path),
        "dtype": str(teacher.parameters["w0"].dtype),
        "layers": [OBSERVATION_SIZE, *teacher.hidden_sizes, ACTION_SIZE],
    }
    write_json_atomic(directory / CARD_FILE, _json_ready(full))
    return directory


def teacher_files(path: str | Path) -> tuple[Path, Path]:
    """``(card, weights)`` paths of a project teacher given as its directory, its ``teacher.json``,
    its ``.safetensors`` file or their common stem. Does not check that they exist."""
    path = Path(path)
    if path.is_dir():
        return path / CARD_FILE, path / WEIGHTS_FILE
    if path.suffix in (".json", ".safetensors"):
        stem = path.with_suffix("")
    else:
        stem = path
    return stem.with_name(stem.name + ".json"), stem.with_name(stem.name + ".safetensors")


def load_teacher(path: str | Path) -> MlpTeacher:
    """Read a project teacher (see :func:`teacher_files` for the accepted paths).

    The card must be this format (version ≤ :data:`TEACHER_FORMAT_VERSION`, kind "mlp") and the
    weights' SHA-256 must match the card. The returned teacher carries the card as ``.card``.
    Raises :class:`ConbotsError` naming the file for anything missing, corrupt or mismatched.
    """
    from safetensors import SafetensorError
    from safetensors.numpy import load_file

    card_path, weights_path = teacher_files(path)
    if not card_path.is_file():
        raise ConbotsError(f"teacher {path}: no card {card_path} (expected a teacher directory or its {CARD_FILE})")
    try:
        card = json.loads(card_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ConbotsError(f"teacher card {card_path}: unreadable ({exc})") from None
    except json.JSONDecodeError as exc:
        raise ConbotsError(f"teacher card {card_path}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(card, dict) or card.get("format") != TEACHER_FORMAT:
        raise ConbotsError(f"teacher card {card_path}: field 'format' is not {TEACHER_FORMAT!r}")
    version = card.get("format_version")
    if not isinstance(version, int) or not 1 <= version <= TEACHER_FORMAT_VERSION:
        raise ConbotsError(
            f"teacher card {card_path}: format_version {version!r}: expected 1..{TEACHER_FORMAT_VERSION} (a newer conbots wrote it?)"
        )
    if card.get("kind") != "mlp":
        raise ConbotsError(f"teacher card {card_path}: kind {card.get('kind')!r}: expected 'mlp'")
    if not weights_path.is_file():
        raise ConbotsError(f"teacher {path}: weights file {weights_path} not found")
    expected_sha = (card.get("weights") or {}).get("sha256") if isinstance(card.get("weights"), dict) else None
    actual_sha = sha256_file(weights_path)
    if expected_sha is not None and expected_sha != actual_sha:
        raise ConbotsError(
            f"teacher weights {weights_path}: sha256 {actual_sha[:12]}… does not match the card's {str(expected_sha)[:12]}…"
        )
    try:
        tensors = load_file(str(weights_path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise ConbotsError(f"teacher weights {weights_path}: not a readable safetensors file ({exc})") from None
    try:
        return MlpTeacher.from_state_dict(tensors, card=card)
    except ValueError as exc:
        raise ConbotsError(f"teacher weights {weights_path}: {exc}") from None


# --------------------------------------------------------------------------------------------
# Specs


def _spec_kind(spec: str) -> str:
    """``"oracle"``, ``"archive"`` or ``"project"`` for a teacher spec; ConbotsError otherwise."""
    if spec.strip().lower() == "oracle":
        return "oracle"
    path = Path(spec)
    if path.suffix.lower() == ".zip":
        return "archive"
    card_path, _ = teacher_files(path)
    if card_path.is_file():
        return "project"
    raise ConbotsError(
        f"teacher {spec!r}: expected 'oracle', a teacher archive .zip, or a teacher directory / {CARD_FILE} (nothing found there)"
    )


def resolve_teacher(spec: str) -> BatchTeacher:
    """The teacher named by ``spec``: ``"oracle"``, a published archive ``.zip``, or a project
    teacher (directory, ``teacher.json``, or stem). Unknown specs raise :class:`ConbotsError`."""
    kind = _spec_kind(str(spec))
    if kind == "oracle":
        return OracleTeacher()
    if kind == "archive":
        return load_archive_teacher(spec)
    return load_teacher(spec)


def teacher_checksum(spec: str) -> str:
    """An identity of the teacher ``spec`` for manifests.

    ``"oracle"`` for the oracle; the archive's SHA-256 for a ``.zip``; for a project teacher the
    SHA-256 of the text ``"teacher.json:<sha256>\\nteacher.safetensors:<sha256>\\n"`` built from both
    files' checksums. Raises :class:`ConbotsError` for unknown specs or missing files.
    """
    kind = _spec_kind(str(spec))
    if kind == "oracle":
        return "oracle"
    if kind == "archive":
        path = Path(spec)
        if not path.is_file():
            raise ConbotsError(f"teacher archive {path}: not found")
        return sha256_file(path)
    card_path, weights_path = teacher_files(spec)
    if not weights_path.is_file():
        raise ConbotsError(f"teacher {spec}: weights file {weights_path} not found")
    text = f"{CARD_FILE}:{sha256_file(card_path)}\n{WEIGHTS_FILE}:{sha256_file(weights_path)}\n"
    return hashlib.sha256(text.encode("ascii")).hexdigest()


__all__ = [
    "ARCHIVE_PARAMETERS",
    "ARCHIVE_SHAPES",
    "SAFETENSORS_NAMES",
    "BatchTeacher",
    "CallableTeacher",
    "MlpTeacher",
    "OracleTeacher",
    "as_batch_teacher",
    "load_archive_teacher",
    "load_teacher",
    "modality_from_name",
    "resolve_teacher",
    "save_teacher",
    "teacher_checksum",
    "teacher_files",
]
