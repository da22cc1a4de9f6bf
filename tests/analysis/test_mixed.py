"""The learner × unit mixed model (analysis/mixed.py) against statsmodels fits on fixed data."""

from __future__ import annotations

import numpy as np
import pytest
import statsmodels.formula.api as smf
from scipy import stats as sps

from conbots_cli.analysis import mixed

RNG = np.random.default_rng(6)
UNITS = np.arange(1, 7)
CONN = np.clip(0.2 + 0.08 * UNITS + RNG.normal(0, 0.08, (8, 1)) + RNG.normal(0, 0.03, (8, 6)), 0, 1)
ALONE = np.clip(0.2 + 0.02 * UNITS + RNG.normal(0, 0.08, (8, 1)) + RNG.normal(0, 0.03, (8, 6)), 0, 1)


def _llf(formula: str, data, **kwargs) -> float:  # type: ignore[no-untyped-def]
    return float(smf.mixedlm(formula, data, groups=data["learner"], **kwargs).fit(reml=False, method="powell").llf)


def test_interaction_lrt_matches_statsmodels_fits():
    result = mixed.mixed_model(CONN, ALONE)
    assert result.available and result.interaction is not None
    data = mixed.long_table(CONN, ALONE)
    assert len(data) == 2 * 8 * 6 and set(data["unit"]) == set(UNITS)
    full = _llf("score ~ C(condition) * C(unit)", data)
    additive = _llf("score ~ C(condition) + C(unit)", data)
    stat = 2 * (full - additive)
    assert result.interaction.statistic == pytest.approx(stat, rel=1e-3, abs=1e-3)
    assert result.interaction.df == 5
    assert result.interaction.p_value == pytest.approx(sps.chi2.sf(result.interaction.statistic, 5))
    assert result.interaction.p_value < 0.05  # the connected learners' slope is four times the others'
    assert result.variance is not None and 0 <= result.variance.p_value <= 1
    assert result.sd_conn is not None and result.sd_conn > 0


def test_degenerate_inputs_say_why():
    assert "2 learners" in mixed.mixed_model(CONN[:1], ALONE).reason
    assert "2 game units" in mixed.mixed_model(CONN[:, :1], ALONE[:, :1]).reason
    flat = np.full((3, 3), 0.4)
    assert "same" in mixed.mixed_model(flat, flat).reason


def test_without_statsmodels_the_result_says_so(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setattr(mixed, "smf", None)
    result = mixed.mixed_model(CONN, ALONE)
    assert not result.available and "conbots[stats]" in result.reason
    assert result.summary_lines() == [f"mixed model: not fitted ({mixed.INSTALL_HINT})"]
