"""njit_cached: compiled functions work where numba finds no place for its cache."""

from __future__ import annotations

import numba.core.caching
import pytest

from conbots_cli.runtime.jit import njit_cached


def add_one(x):
    return x + 1


def test_compiles_with_the_cache_when_it_can():
    assert njit_cached()(add_one)(1) == 2


def test_compiles_without_the_cache_when_no_cache_folder_is_writable(monkeypatch):
    monkeypatch.setattr(numba.core.caching.CacheImpl, "_locator_classes", [])
    with pytest.raises(RuntimeError, match="cannot cache"):
        numba.njit(cache=True)(add_one)  # what a read-only install meets without the helper
    assert njit_cached()(add_one)(41) == 42
