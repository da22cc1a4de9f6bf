"""Holm and Benjamini–Hochberg adjustments on random p-value families (sizes 1–12, ties, nan
entries left out of the family), where the step-down / step-up monotonicity actually binds:
against plain definitions written here, and against statsmodels' ``multipletests`` on a few
families (it takes ≈ 0.2 s per call here, too slow for 200)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conbots_cli.analysis.valid_tests import benjamini_hochberg, holm


def holm_reference(p: list[float]) -> list[float]:
    """Holm (1979): p_(i) · (m − i + 1) over the sorted p, made monotone by a running maximum, capped at 1."""
    m = len(p)
    order = sorted(range(m), key=lambda i: p[i])
    out, running = [0.0] * m, 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


def bh_reference(p: list[float]) -> list[float]:
    """Benjamini–Hochberg: p_(i) · m / i over the sorted p, made monotone from the largest down."""
    m = len(p)
    order = sorted(range(m), key=lambda i: p[i])
    out, running = [0.0] * m, 1.0
    for rank in range(m - 1, -1, -1):
        i = order[rank]
        running = min(running, p[i] * m / (rank + 1))
        out[i] = running
    return out


def families():
    rng = np.random.default_rng(16)
    for _ in range(200):
        size = int(rng.integers(1, 13))
        p = rng.uniform(0.0, 1.0, size) ** rng.uniform(0.5, 4.0)  # skewed toward small p some of the time
        if size > 2 and rng.random() < 0.3:
            p[1] = p[0]  # a tie
        yield p


def test_holm_is_the_step_down_adjustment():
    binding = 0
    for p in families():
        expected = holm_reference(p.tolist())
        np.testing.assert_allclose(holm(p), expected, rtol=1e-12, atol=1e-15)
        order = np.argsort(p, kind="stable")
        raw = np.minimum(1.0, (len(p) - np.arange(len(p))) * p[order])
        binding += bool((raw < np.asarray(expected)[order] - 1e-12).any())
    assert binding > 20  # the monotone step-down mattered in many families: a real check


def test_bh_is_the_step_up_adjustment():
    for p in families():
        np.testing.assert_allclose(benjamini_hochberg(p), bh_reference(p.tolist()), rtol=1e-12, atol=1e-15)


def test_both_agree_with_statsmodels():
    multipletests = pytest.importorskip("statsmodels.stats.multitest").multipletests
    for p in ([0.01, 0.04, 0.03], [0.001, 0.2, 0.012, 0.011, 0.9, 0.03]):
        np.testing.assert_allclose(holm(p), multipletests(p, method="holm")[1], rtol=1e-12)
        np.testing.assert_allclose(benjamini_hochberg(p), multipletests(p, method="fdr_bh")[1], rtol=1e-12)


def test_nan_entries_stay_nan_and_leave_the_family():
    p = np.array([0.02, math.nan, 0.01, 0.04, math.nan])
    finite = p[np.isfinite(p)].tolist()
    for adjust, reference in ((holm, holm_reference), (benjamini_hochberg, bh_reference)):
        out = adjust(p)
        assert np.isnan(out[[1, 4]]).all()
        np.testing.assert_allclose(out[np.isfinite(p)], reference(finite), rtol=1e-12)
