"""Learner snapshots: a safe, self-contained file format for an A2C learner at the end of a game unit.

A snapshot is two files with a common stem, e.g. ``unit-03.safetensors`` and ``unit-03.json``:

* ``<stem>.safetensors`` holds tensors only (no code runs on load):

  - ``policy.<name>``: every entry of the SB3 policy's ``state_dict()`` (``ActorCriticPolicy``:
    ``mlp_extractor.policy_net.0.weight`` (64, 6), …, ``action_net.weight`` (2, 64),
    ``log_std`` (2,), ``value_net.weight`` (1, 64), …), float32;
  - ``optimizer.<i>.<key>``: the optimizer's per-parameter state (RMSprop with SB3's A2C defaults:
    ``step`` (a 0-d tensor) and ``square_avg`` shaped like parameter ``i``; Adam would add
    ``exp_avg``/``exp_avg_sq``). Empty for an untrained learner.

* ``<stem>.json`` is the card: ``format`` (``"conbots-learner"``), ``format_version``, ``learner``,
  ``condition``, ``unit``, ``steps`` (environment steps trained so far, SB3's ``num_timesteps``),
  ``unit_steps`` (steps of this unit), ``updates`` (gradient steps so far), ``seeds``, ``timings``,
  ``config_digest`` (of the run config that produced it), ``optimizer`` (class name and its
  ``param_groups`` as JSON: learning rate, alpha, eps, …, parameter indices), ``tensors`` (the
  names stored) and ``weights`` (file name and SHA-256).

Writes go weights first, card last, each through a temporary file and a rename; the card records
the weights' SHA-256. A snapshot is *complete* when its card reads and the weights match the
checksum: a run killed mid-write leaves at most a stray temporary file, never a snapshot that looks
complete. SB3's own ``.zip`` format is not used because loading it unpickles data.

The policy network itself is rebuilt from the run's config (SB3 ``A2C("MlpPolicy", …)``); a
snapshot supplies its tensors (:func:`restore_model`) or, for evaluation without SB3, the policy's
actor weights (:func:`read_policy_tensors`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.io import atomic_path, sha256_file, write_json_atomic

SNAPSHOT_FORMAT = "conbots-learner"
SNAPSHOT_FORMAT_VERSION = 1
POLICY_PREFIX = "policy."
OPTIMIZER_PREFIX = "optimizer."
WEIGHTS_SUFFIX = ".safetensors"
CARD_SUFFIX = ".json"


def snapshot_files(stem: str | Path) -> tuple[Path, Path]:
    """``(card, weights)`` paths of the snapshot with stem ``stem`` (e.g. ``…/unit-03``)."""
    stem = Path(stem)
    return stem.with_name(stem.name + CARD_SUFFIX), stem.with_name(stem.name + WEIGHTS_SUFFIX)


def _json_ready(value: Any) -> Any:
    """``value`` with tuples, numpy and torch scalars turned into plain JSON types."""
    if isinstance(value, Mapping):
        return {str(key): _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    if isinstance(value, np.generic):
        return value.item()
    if hasattr(value, "item") and hasattr(value, "dim") and value.dim() == 0:  # a 0-d torch tensor
        return value.item()
    return value


def model_tensors(model: Any) -> tuple[dict[str, Any], list[dict[str, Any]], str]:
    """The tensors of an SB3 model's policy and optimizer, its ``param_groups`` and optimizer class.

    Returns ``(tensors, param_groups, optimizer_class)``: ``tensors`` maps the names described in the
    module docstring to contiguous CPU torch tensors (copies, safe to keep).
    """
    tensors: dict[str, Any] = {}
    for name, tensor in model.policy.state_dict().items():
        tensors[POLICY_PREFIX + name] = tensor.detach().cpu().clone().contiguous()
    optimizer = model.policy.optimizer
    state = optimizer.state_dict()
    for index, entries in state["state"].items():
        for key, value in entries.items():
            if not hasattr(value, "dim"):
                raise ValueError(f"optimizer state {index}.{key} is not a tensor ({type(value).__name__})")
            tensors[f"{OPTIMIZER_PREFIX}{int(index)}.{key}"] = value.detach().cpu().clone().contiguous()
    groups = [_json_ready(dict(group)) for group in state["param_groups"]]
    return tensors, groups, type(optimizer).__name__


def save_snapshot(model: Any, stem: str | Path, card: Mapping[str, Any]) -> Path:
    """Write the SB3 ``model``'s policy and optimizer as the snapshot ``stem`` (see module docstring).

    ``card`` supplies the run-specific fields (learner, condition, unit, steps, seeds, timings, …);
    the format fields, ``optimizer``, ``tensors`` and ``weights`` are this function's. Returns the
    card's path. A full disk or another OS error surfaces as :class:`ConbotsError` naming the file;
    the previous files at ``stem`` (if any) are then untouched.
    """
    from safetensors.torch import save_file

    card_path, weights_path = snapshot_files(stem)
    tensors, groups, optimizer_class = model_tensors(model)
    with atomic_path(weights_path, suffix=WEIGHTS_SUFFIX) as temporary:
        save_file(tensors, str(temporary), metadata={"format": SNAPSHOT_FORMAT})
    full: dict[str, Any] = {"format": SNAPSHOT_FORMAT, "format_version": SNAPSHOT_FORMAT_VERSION}
    full.update({key: value for key, value in card.items() if key not in full})
    full["optimizer"] = {"class": optimizer_class, "param_groups": groups}
    full["tensors"] = sorted(tensors)
    full["weights"] = {"file": weights_path.name, "sha256": sha256_file(weights_path)}
    write_json_atomic(card_path, _json_ready(full))
    return card_path


def read_card(stem: str | Path, *, verify: bool = True) -> dict[str, Any]:
    """The card of snapshot ``stem``, checked: format, version, and (``verify``) the weights' SHA-256.

    Raises :class:`ConbotsError` naming the file for a missing, unreadable, foreign or mismatched
    snapshot.
    """
    card_path, weights_path = snapshot_files(stem)
    try:
        text = card_path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConbotsError(f"learner snapshot {card_path}: not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConbotsError(f"learner snapshot {card_path}: unreadable ({exc})") from None
    try:
        card = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ConbotsError(f"learner snapshot {card_path}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(card, dict) or card.get("format") != SNAPSHOT_FORMAT:
        raise ConbotsError(f"learner snapshot {card_path}: field 'format' is not {SNAPSHOT_FORMAT!r}")
    version = card.get("format_version")
    if not isinstance(version, int) or not 1 <= version <= SNAPSHOT_FORMAT_VERSION:
        raise ConbotsError(
            f"learner snapshot {card_path}: format_version {version!r}: expected 1..{SNAPSHOT_FORMAT_VERSION}"
        )
    weights = card.get("weights")
    if not isinstance(weights, dict) or not isinstance(weights.get("sha256"), str):
        raise ConbotsError(f"learner snapshot {card_path}: field 'weights.sha256' is missing")
    if verify:
        if not weights_path.is_file():
            raise ConbotsError(f"learner snapshot {card_path}: weights file {weights_path} not found")
        actual = sha256_file(weights_path)
        if actual != weights["sha256"]:
            raise ConbotsError(
                f"learner snapshot {weights_path}: sha256 {actual[:12]}… does not match the card's {weights['sha256'][:12]}…"
            )
    return card


def is_complete(stem: str | Path, unit: int | None = None) -> bool:
    """Whether snapshot ``stem`` is complete and valid (and, if given, is of game unit ``unit``)."""
    try:
        card = read_card(stem)
    except ConbotsError:
        return False
    return unit is None or card.get("unit") == unit


def _load_tensors(stem: str | Path, card: Mapping[str, Any]) -> dict[str, Any]:
    """The torch tensors of snapshot ``stem`` (whose ``card`` was read and verified)."""
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    _, weights_path = snapshot_files(stem)
    try:
        tensors = load_file(str(weights_path))
    except (SafetensorError, OSError, ValueError) as exc:
        raise ConbotsError(f"learner snapshot {weights_path}: not a readable safetensors file ({exc})") from None
    missing = [name for name in card.get("tensors", []) if name not in tensors]
    if missing:
        raise ConbotsError(f"learner snapshot {weights_path}: missing tensors {', '.join(missing[:3])}")
    return tensors


def restore_model(model: Any, stem: str | Path) -> dict[str, Any]:
    """Load snapshot ``stem`` into the SB3 ``model`` (built from the same config); returns the card.

    Restores the policy's parameters, the optimizer's state and ``param_groups``, and the counters
    ``num_timesteps`` and ``_n_updates``: everything needed to go on training exactly as an
    uninterrupted run would (the next unit reseeds every generator itself).
    """
    card = read_card(stem)
    tensors = _load_tensors(stem, card)
    where = f"learner snapshot {snapshot_files(stem)[1]}"
    policy_state = {name[len(POLICY_PREFIX):]: value for name, value in tensors.items() if name.startswith(POLICY_PREFIX)}
    try:
        model.policy.load_state_dict(policy_state, strict=True)
    except RuntimeError as exc:
        first = str(exc).splitlines()[0]
        raise ConbotsError(f"{where}: does not fit the run's policy network ({first})") from None
    optimizer = model.policy.optimizer
    info = card.get("optimizer") or {}
    if info.get("class") != type(optimizer).__name__:
        raise ConbotsError(f"{where}: optimizer {info.get('class')!r}, but the run's config builds {type(optimizer).__name__}")
    state: dict[int, dict[str, Any]] = {}
    for name, value in tensors.items():
        if not name.startswith(OPTIMIZER_PREFIX):
            continue
        index, key = name[len(OPTIMIZER_PREFIX):].split(".", 1)
        state.setdefault(int(index), {})[key] = value
    try:
        optimizer.load_state_dict({"state": state, "param_groups": info.get("param_groups", [])})
    except (ValueError, KeyError, TypeError) as exc:
        raise ConbotsError(f"{where}: optimizer state does not fit the run's network ({exc})") from None
    model.num_timesteps = int(card.get("steps", 0))
    model._n_updates = int(card.get("updates", 0))
    return card


def read_policy_tensors(stem: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The policy tensors of snapshot ``stem`` as float32 numpy arrays (names without the
    ``policy.`` prefix), and its card. For evaluation without rebuilding an SB3 model."""
    card = read_card(stem)
    tensors = _load_tensors(stem, card)
    arrays = {
        name[len(POLICY_PREFIX):]: value.detach().cpu().numpy()
        for name, value in tensors.items()
        if name.startswith(POLICY_PREFIX)
    }
    return arrays, card


__all__ = [
    "SNAPSHOT_FORMAT",
    "SNAPSHOT_FORMAT_VERSION",
    "is_complete",
    "model_tensors",
    "read_card",
    "read_policy_tensors",
    "restore_model",
    "save_snapshot",
    "snapshot_files",
]
