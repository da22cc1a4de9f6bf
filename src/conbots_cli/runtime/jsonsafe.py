"""Plain, strict JSON values from what the stages compute (one sanitiser for every file written).

Manifests, cards, tables and reports hold numpy and torch scalars, numpy arrays, tuples, paths and
sometimes non-finite floats (a test that cannot be run gives ``nan``). :func:`json_ready` turns
all of them into plain JSON types; non-finite floats become the strings ``"nan"``, ``"inf"`` and
``"-inf"``, so every file conbots writes is strict JSON that any reader accepts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import PurePath
from typing import Any

import numpy as np


def json_float(value: float) -> float | str:
    """A float for JSON: finite values as they are, non-finite as ``"nan"``, ``"inf"`` or ``"-inf"``."""
    value = float(value)
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    return value


def json_ready(value: Any) -> Any:
    """``value`` as plain JSON: mappings with string keys, tuples and arrays as lists, numpy and
    0-d torch scalars as Python numbers, paths as strings, non-finite floats as strings
    (:func:`json_float`). Anything else is returned as it is."""
    if isinstance(value, Mapping):
        return {str(key): json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(item) for item in value]
    if isinstance(value, np.ndarray):
        return json_ready(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (float, np.floating)):
        return json_float(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, PurePath):
        return str(value)
    if hasattr(value, "item") and hasattr(value, "dim") and value.dim() == 0:  # a 0-d torch tensor
        return json_ready(value.item())
    return value


__all__ = ["json_float", "json_ready"]
