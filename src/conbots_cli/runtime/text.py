"""Numbers as text, one way for every summary line, table and report.

``None`` (a value that does not exist) shows as ``—``; a non-finite float as ``nan``, ``inf`` or
``-inf`` unless the caller names another mark (tables that prefer a dash pass ``nonfinite="–"``).
"""

from __future__ import annotations

import math
from typing import Any

MISSING = "—"
"""What a value that does not exist shows as."""


def format_number(value: Any, spec: str = ".3f", *, nonfinite: str | None = None) -> str:
    """``value`` formatted with ``spec``; ``None`` as :data:`MISSING`, text that is not a number as
    it is, non-finite as ``nonfinite`` or, by default, ``nan`` / ``inf`` / ``-inf``."""
    if value is None:
        return MISSING
    try:
        number = float(value)
    except (TypeError, ValueError):
        return str(value)
    if not math.isfinite(number):
        if nonfinite is not None:
            return nonfinite
        return "nan" if math.isnan(number) else ("inf" if number > 0 else "-inf")
    return format(number, spec)


def format_p(value: Any) -> str:
    """A p-value: 3 decimals, or 3 significant digits in scientific notation below 0.001."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return str(value)
    if math.isnan(number):
        return "nan"
    if number == 0:
        return "0"
    return f"{number:.2e}" if number < 1e-3 else f"{number:.3f}"


__all__ = ["MISSING", "format_number", "format_p"]
