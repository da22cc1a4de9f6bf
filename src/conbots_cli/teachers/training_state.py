"""A teacher trainer's state as safetensors (tensors) plus JSON (counters, optimiser groups), so a
run resumes from a snapshot exactly as an uninterrupted run would continue."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Protocol

import torch as th
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file
from torch import nn

from conbots_cli.errors import ConbotsError
from conbots_cli.runtime.io import atomic_path, sha256_file, write_json_atomic

STATE_FILE = "training-state.safetensors"
STATE_CARD = "training-state.json"


class StatefulTrainer(Protocol):
    """Anything whose state is flat tensors plus JSON metadata."""

    def state(self) -> tuple[dict[str, th.Tensor], dict[str, Any]]: ...


def optimizer_to_flat(optimizer: th.optim.Optimizer, prefix: str) -> tuple[dict[str, th.Tensor], dict[str, Any]]:
    """An optimiser's state as flat tensors ``{prefix.state.<param>.<key>: tensor}`` and its
    param groups as JSON-ready metadata."""
    state = optimizer.state_dict()
    tensors: dict[str, th.Tensor] = {}
    for index, entry in state["state"].items():
        for key, value in entry.items():
            tensor = value if isinstance(value, th.Tensor) else th.tensor(value)
            tensors[f"{prefix}.state.{index}.{key}"] = tensor.detach().clone().contiguous()
    groups = [{key: (list(value) if isinstance(value, tuple) else value) for key, value in group.items()} for group in state["param_groups"]]
    return tensors, {"param_groups": groups}


def optimizer_from_flat(
    optimizer: th.optim.Optimizer, tensors: dict[str, th.Tensor], meta: dict[str, Any], prefix: str
) -> None:
    """Load what :func:`optimizer_to_flat` wrote into ``optimizer``."""
    state: dict[int, dict[str, th.Tensor]] = {}
    start = f"{prefix}.state."
    for name, tensor in tensors.items():
        if name.startswith(start):
            index, key = name[len(start):].split(".", 1)
            state.setdefault(int(index), {})[key] = tensor
    groups = []
    for group in meta["param_groups"]:
        group = dict(group)
        if "betas" in group:
            group["betas"] = tuple(group["betas"])
        groups.append(group)
    optimizer.load_state_dict({"state": state, "param_groups": groups})


def module_to_flat(module: nn.Module, prefix: str) -> dict[str, th.Tensor]:
    return {f"{prefix}.{name}": value.detach().clone().contiguous() for name, value in module.state_dict().items()}


def module_from_flat(module: nn.Module, tensors: dict[str, th.Tensor], prefix: str) -> None:
    start = f"{prefix}."
    module.load_state_dict({name[len(start):]: value for name, value in tensors.items() if name.startswith(start)})


def save_training_state(trainer: StatefulTrainer, directory: Path) -> None:
    """Write ``trainer.state()`` as ``training-state.safetensors`` then ``training-state.json``
    (with the tensors' SHA-256) into ``directory``, each atomically."""
    tensors, meta = trainer.state()
    weights = directory / STATE_FILE
    with atomic_path(weights, suffix=".safetensors") as temporary:
        save_file(tensors, str(temporary))
    meta["sha256"] = sha256_file(weights)
    write_json_atomic(directory / STATE_CARD, meta)


def load_training_state(directory: Path) -> tuple[dict[str, th.Tensor], dict[str, Any]]:
    """Read a training state; :class:`ConbotsError` when missing, corrupt or mismatched."""
    card, weights = directory / STATE_CARD, directory / STATE_FILE
    try:
        meta = json.loads(card.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise ConbotsError(f"training state {card}: unreadable ({exc})") from None
    if not weights.is_file() or sha256_file(weights) != meta.get("sha256"):
        raise ConbotsError(f"training state {weights}: missing or does not match {card.name}")
    try:
        return load_file(str(weights)), meta
    except (SafetensorError, OSError) as exc:
        raise ConbotsError(f"training state {weights}: unreadable ({exc})") from None


__all__ = [
    "STATE_CARD",
    "STATE_FILE",
    "StatefulTrainer",
    "load_training_state",
    "module_from_flat",
    "module_to_flat",
    "optimizer_from_flat",
    "optimizer_to_flat",
    "save_training_state",
]
