"""Trained teacher policies: :class:`MlpTeacher`, the 6 → 64 → 64 → 2 tanh network of the paper's
GAIL teachers; its deterministic action is the network's mean, clipped to [−2, 2].

The teacher protocol (:class:`~conbots_cli.board.teacher_interface.BatchTeacher`) and the
:class:`~conbots_cli.board.teacher_interface.OracleTeacher` (pure geometry) are the board's; files
are :mod:`conbots_cli.teachers.files` (the project's format, specs) and
:mod:`conbots_cli.teachers.archive` (the published zips).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from conbots_cli.board import physics
from conbots_cli.board.observation import OBSERVATION_SIZE
from conbots_cli.board.teacher_interface import ACTION_SIZE, BatchTeacher, check_observations

FloatArray = NDArray[np.float64]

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
        batch = check_observations(observations)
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


__all__ = ["SAFETENSORS_NAMES", "MlpTeacher"]
