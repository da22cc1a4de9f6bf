"""The learner × unit mixed model (analysis/mixed.py): its closed-form F tests against statsmodels
(OLS ANOVA with learners as strata, AnovaRM for the paired design, MixedLM REML estimates)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import statsmodels.formula.api as smf
from scipy import stats as sps
from statsmodels.stats.anova import AnovaRM, anova_lm

from conbots_cli.analysis import mixed

RNG = np.random.default_rng(6)
UNITS = np.arange(1, 7)
CONN = np.clip(0.2 + 0.08 * UNITS + RNG.normal(0, 0.08, (8, 1)) + RNG.normal(0, 0.03, (8, 6)), 0, 1)
ALONE = np.clip(0.2 + 0.02 * UNITS + RNG.normal(0, 0.08, (8, 1)) + RNG.normal(0, 0.03, (8, 6)), 0, 1)


def _long(conn: np.ndarray, alone: np.ndarray, paired: bool) -> pd.DataFrame:
    rows = []
    for name, m in (("connected", conn), ("alone", alone)):
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                learner = f"p{i}" if paired else f"{name[0]}{i}"
                rows.append((float(m[i, j]), name, j + 1, learner))
    return pd.DataFrame(rows, columns=["score", "condition", "unit", "learner"])


@pytest.mark.filterwarnings("ignore::UserWarning")
def test_independent_groups_terms_are_the_split_plot_f_tests():
    result = mixed.mixed_model(CONN, ALONE, correlation="independent", convergence_unit=3)
    assert result.available and result.interaction is not None and result.condition is not None
    data = _long(CONN, ALONE, paired=False)
    # within-learner terms: learners as fixed strata, the residual is learner × unit (nested OLS fits)
    reduced = smf.ols("score ~ C(learner) + C(unit)", data).fit()
    full = smf.ols("score ~ C(learner) + C(unit) + C(condition):C(unit)", data).fit()
    ref = anova_lm(reduced, full).iloc[1]
    assert result.interaction.statistic == pytest.approx(ref["F"], rel=1e-9)
    assert (result.interaction.df1, result.interaction.df2) == (ref["df_diff"], full.df_resid) == (5, 14 * 5)
    assert result.interaction.p_value == pytest.approx(ref["Pr(>F)"], rel=1e-9)
    assert result.interaction.p_value < 0.05  # the connected learners' slope is four times the others'
    # between-learner term: Student's t on the learner means, squared
    t = sps.ttest_ind(CONN.mean(axis=1), ALONE.mean(axis=1))
    assert result.condition.statistic == pytest.approx(t.statistic ** 2) and result.condition.p_value == pytest.approx(t.pvalue)
    # the variance term: Brown–Forsythe (H4's primary) of the post-convergence learner means, on (1, N − 2) df
    bf = sps.levene(CONN[:, 3:].mean(axis=1), ALONE[:, 3:].mean(axis=1), center="median")
    assert result.variance.statistic == pytest.approx(bf.statistic) and result.variance.p_value == pytest.approx(bf.pvalue)
    assert (result.variance.df1, result.variance.df2) == (1, 14) and "Brown–Forsythe" in result.variance.words
    assert "units > 3" in result.variance.name and "any change in the gap" in result.interaction.words
    paired = mixed.mixed_model(CONN, ALONE, paired=True, correlation="independent", convergence_unit=3)
    assert paired.variance.p_value == pytest.approx(bf.pvalue) and "pairing ignored" in paired.variance.words


def test_learner_sd_is_the_reml_estimate():
    data = _long(CONN, ALONE, paired=False)
    fit = smf.mixedlm("score ~ C(condition) * C(unit)", data, groups=data["learner"]).fit(reml=True)
    result = mixed.mixed_model(CONN, ALONE, correlation="independent")
    assert result.learner_sd == pytest.approx(float(np.sqrt(fit.cov_re.iloc[0, 0])), rel=1e-3)
    assert not result.notes  # a learner variance well away from 0: no boundary note


def test_paired_terms_are_the_repeated_measures_anova():
    result = mixed.mixed_model(CONN, ALONE, paired=True, correlation="independent")
    data = _long(CONN, ALONE, paired=True)
    ref = AnovaRM(data, "score", "learner", within=["condition", "unit"]).fit().anova_table
    inter = ref.loc["condition:unit"]
    assert result.interaction.statistic == pytest.approx(inter["F Value"], rel=1e-9)
    assert (result.interaction.df1, result.interaction.df2) == (inter["Num DF"], inter["Den DF"])
    assert result.condition.statistic == pytest.approx(ref.loc["condition", "F Value"], rel=1e-9)
    assert result.condition.df2 == 7


def test_greenhouse_geisser_scales_the_df_and_keeps_f():
    plain = mixed.mixed_model(CONN, ALONE, correlation="independent")
    gg = mixed.mixed_model(CONN, ALONE)
    assert gg.interaction.statistic == pytest.approx(plain.interaction.statistic)
    eps = gg.interaction.df1 / 5
    assert 1 / 5 <= eps <= 1 and gg.interaction.df2 == pytest.approx(eps * 70)
    assert gg.interaction.p_value >= plain.interaction.p_value
    with pytest.raises(ValueError):
        mixed.mixed_model(CONN, ALONE, correlation="ar2")


def test_boundary_is_noted_only_when_the_estimate_is_zero():
    noise = RNG.normal(0.5, 0.05, (8, 6))
    result = mixed.mixed_model(noise, RNG.normal(0.5, 0.05, (8, 6)))
    learner = result.learner
    if learner.statistic <= 1:  # MS learner ≤ MS residual: the REML estimate is 0
        assert result.learner_sd == 0 and "boundary" in result.notes[0]
    else:
        assert result.learner_sd > 0 and not result.notes
    assert 0 <= learner.p_value <= 1


def test_degenerate_inputs_say_why():
    assert "2 learners" in mixed.mixed_model(CONN[:1], ALONE).reason
    assert "2 game units" in mixed.mixed_model(CONN[:, :1], ALONE[:, :1]).reason
    flat = np.full((3, 3), 0.4)
    assert "same" in mixed.mixed_model(flat, flat).reason
    assert mixed.mixed_model(CONN, ALONE).summary_lines()[0].startswith("mixed model condition × unit: F(")
