"""numba compilation with the on-disk cache when there is somewhere to keep it.

``numba.njit(cache=True)`` raises ``RuntimeError`` at decoration time when it finds no writable
place for its cache (the package's ``__pycache__`` and the user's cache folder both read-only: an
installed package on a locked-down machine). Compiled functions of this project use
:func:`njit_cached`, which then compiles without the cache: the same machine code, only compiled
again in every process (a fraction of a second per function).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])


def njit_cached(**options: Any) -> Callable[[F], F]:
    """``numba.njit(cache=True, **options)``, falling back to ``cache=False`` (module docstring)."""

    def decorate(function: F) -> F:
        try:
            return numba.njit(cache=True, **options)(function)  # type: ignore[no-any-return]
        except RuntimeError as exc:
            if "cannot cache" not in str(exc):
                raise
            return numba.njit(cache=False, **options)(function)  # type: ignore[no-any-return]

    return decorate


__all__ = ["njit_cached"]
