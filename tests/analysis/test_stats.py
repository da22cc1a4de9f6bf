"""Tests for conbots_cli.analysis.stats: numbers against scipy and by hand, and the degenerate cases."""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from typing import Any

import numpy as np
import pytest
from scipy import integrate
from scipy import stats as sps

from conbots_cli.analysis import stats as st
from conbots_cli.analysis.results import TestResult
from conbots_cli.analysis.ttest import compare, tukey_filter
from conbots_cli.analysis.hypotheses import hypotheses_report
from conbots_cli.errors import ConbotsError

# 4 connected and 3 not connected learners, 3 units.
CONN = np.array(
    [
        [0.50, 0.70, 0.80],
        [0.60, 0.80, 0.90],
        [0.40, 0.75, 0.95],
        [0.55, 0.65, 0.85],
    ]
)
ALONE = np.array(
    [
        [0.20, 0.30, 0.50],
        [0.30, 0.50, 0.40],
        [0.10, 0.40, 0.60],
    ]
)


def _assert_matches_scipy(res: TestResult, c: Any, a: Any, *, equal_var: bool) -> None:
    with warnings.catch_warnings():  # scipy warns on (nearly) constant groups
        warnings.simplefilter("ignore", RuntimeWarning)
        ref = sps.ttest_ind(c, a, equal_var=equal_var)
        ci = ref.confidence_interval(confidence_level=0.95)
        one = sps.ttest_ind(c, a, equal_var=equal_var, alternative=res.alternative)
    assert res.statistic == pytest.approx(float(ref.statistic), rel=1e-12)
    assert res.p_value == pytest.approx(float(ref.pvalue), rel=1e-12)
    assert res.df == pytest.approx(float(ref.df), rel=1e-12)
    assert res.p_one_sided == pytest.approx(float(one.pvalue), rel=1e-12)
    assert (res.ci_low, res.ci_high) == pytest.approx((float(ci.low), float(ci.high)), rel=1e-12)
    assert res.n_conn == len(c) and res.n_alone == len(a)


# ---------------------------------------------------------------------------------------------
# the plain two-sample comparison


def test_welch_by_hand_and_against_scipy() -> None:
    c, a = [1.0, 2.0, 3.0, 4.0], [0.0, 1.0, 2.0]
    res = compare(c, a, hypothesis="X")
    # mean 2.5 vs 1, var 5/3 vs 1; se² = (5/3)/4 + 1/3 = 3/4
    assert res.mean_diff == pytest.approx(1.5)
    assert res.statistic == pytest.approx(1.5 / math.sqrt(0.75))
    v1, v2 = (5 / 3) / 4, 1 / 3
    assert res.df == pytest.approx((v1 + v2) ** 2 / (v1**2 / 3 + v2**2 / 2))
    assert res.test == "Welch's t-test"
    _assert_matches_scipy(res, c, a, equal_var=False)
    # one-sided "greater" is half the two-sided p when t > 0
    assert res.p_one_sided == pytest.approx(res.p_value / 2)


def test_student_against_scipy_and_pooled_df() -> None:
    c, a = [1.0, 2.0, 3.0, 4.0], [0.0, 1.0, 2.0]
    res = compare(c, a, hypothesis="X", equal_var=True)
    assert res.test == "Student's t-test"
    assert res.df == 5.0
    _assert_matches_scipy(res, c, a, equal_var=True)
    # pooled var = (3·5/3 + 2·1)/5 = 1.4
    se = math.sqrt(1.4 * (1 / 4 + 1 / 3))
    half = sps.t.ppf(0.975, 5) * se
    assert (res.ci_low, res.ci_high) == pytest.approx((1.5 - half, 1.5 + half))


def test_cohens_d_by_hand_same_for_both_tests() -> None:
    c, a = [1.0, 2.0, 3.0, 4.0], [0.0, 1.0, 2.0]
    d = 1.5 / math.sqrt(1.4)
    assert compare(c, a, hypothesis="X").cohens_d == pytest.approx(d)
    assert compare(c, a, hypothesis="X", equal_var=True).cohens_d == pytest.approx(d)
    # sign: connected minus not connected
    assert compare(a, c, hypothesis="X").cohens_d == pytest.approx(-d)


def test_descriptives_and_confidence_level() -> None:
    c, a = [1.0, 2.0, 10.0], [0.0, 1.0, 2.0, 3.0]
    res = compare(c, a, hypothesis="X", confidence=0.9)
    assert (res.mean_conn, res.median_conn) == pytest.approx((13 / 3, 2.0))
    assert (res.mean_alone, res.median_alone) == pytest.approx((1.5, 1.5))
    assert res.sd_conn == pytest.approx(np.std(c, ddof=1))
    assert res.sd_alone == pytest.approx(np.std(a, ddof=1))
    ci = sps.ttest_ind(c, a, equal_var=False).confidence_interval(confidence_level=0.9)
    assert (res.ci_low, res.ci_high) == pytest.approx((float(ci.low), float(ci.high)))
    assert res.confidence == 0.9


def test_one_sided_less() -> None:
    c, a = [1.0, 2.0, 3.0], [3.0, 4.0, 6.0]
    res = compare(c, a, hypothesis="X", alternative="less")
    assert res.statistic < 0
    _assert_matches_scipy(res, c, a, equal_var=False)
    assert res.p_one_sided == pytest.approx(res.p_value / 2)
    # in the other direction the one-sided p is large
    assert compare(c, a, hypothesis="X").p_one_sided == pytest.approx(1 - res.p_value / 2)


# ---------------------------------------------------------------------------------------------
# Tukey's fences


def test_tukey_fences_by_hand() -> None:
    # Q1 = 2, Q3 = 4 (linear interpolation), IQR = 2, fences [-1, 7]
    kept, dropped = tukey_filter([1.0, 2.0, 3.0, 4.0, 100.0])
    assert dropped == 1 and kept.tolist() == [1.0, 2.0, 3.0, 4.0]
    kept, dropped = tukey_filter([1.0, 2.0, 3.0, 4.0, 7.0])  # 7 is on the fence: kept
    assert dropped == 0 and kept.tolist() == [1.0, 2.0, 3.0, 4.0, 7.0]
    kept, dropped = tukey_filter([-5.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    # Q1 = 1.75, Q3 = 5.25, IQR = 3.5, lower fence -3.5: -5 dropped
    assert dropped == 1 and kept.tolist() == [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]
    # constant group with one deviant: IQR 0, the deviant is dropped
    kept, dropped = tukey_filter([1.0, 1.0, 1.0, 1.0, 5.0])
    assert dropped == 1 and kept.tolist() == [1.0] * 4


def test_compare_with_tukey_tests_filtered_samples() -> None:
    c = [1.0, 2.0, 3.0, 4.0, 100.0]
    a = [0.0, 1.0, 2.0, 1.5]
    res = compare(c, a, hypothesis="X", outliers="tukey")
    assert res.outliers == "tukey"
    assert (res.n_dropped_conn, res.n_dropped_alone) == (1, 0)
    assert res.mean_conn == pytest.approx(2.5)
    _assert_matches_scipy(res, [1.0, 2.0, 3.0, 4.0], a, equal_var=False)
    plain = compare(c, a, hypothesis="X")
    assert plain.outliers == "none" and plain.n_dropped_conn == 0 and plain.n_conn == 5


def test_h1_tukey_per_unit_per_group() -> None:
    conn = np.array([[0.5, 0.5], [0.6, 0.6], [0.55, 0.7], [0.52, 0.65], [0.58, 5.0]])
    alone = np.array([[0.1, 0.2], [0.2, 0.3], [0.15, 0.25], [0.12, 0.22]])
    r1, r2 = st.h1_per_unit(conn, alone, outliers="tukey")
    assert r1.n_dropped_conn == 0 and r2.n_dropped_conn == 1
    assert r2.n_conn == 4
    _assert_matches_scipy(r2, conn[:4, 1], alone[:, 1], equal_var=False)


# ---------------------------------------------------------------------------------------------
# the four hypotheses


@pytest.mark.parametrize("equal_var", [False, True])
def test_h1_per_unit_matches_scipy(equal_var: bool) -> None:
    results = st.h1_per_unit(CONN, ALONE, equal_var=equal_var)
    assert [r.unit for r in results] == [1, 2, 3]
    for j, res in enumerate(results):
        assert res.hypothesis == "H1" and res.alternative == "greater"
        assert res.label == f"H1 unit {j + 1}"
        _assert_matches_scipy(res, CONN[:, j], ALONE[:, j], equal_var=equal_var)
        assert res.median_conn == pytest.approx(float(np.median(CONN[:, j])))
        assert res.median_alone == pytest.approx(float(np.median(ALONE[:, j])))


def test_learner_auc_trapezoid_unit_spacing() -> None:
    auc = st.learner_auc(CONN)
    # by hand: (0.5 + 0.7)/2 + (0.7 + 0.8)/2 = 1.35
    assert auc[0] == pytest.approx(1.35)
    np.testing.assert_allclose(auc, integrate.trapezoid(CONN, dx=1.0, axis=1))
    assert st.learner_auc(np.ones((2, 7))).tolist() == [6.0, 6.0]  # at most U − 1


def test_h2_auc_matches_scipy() -> None:
    res = st.h2_auc(CONN, ALONE)
    assert res.hypothesis == "H2" and res.alternative == "greater"
    _assert_matches_scipy(res, st.learner_auc(CONN), st.learner_auc(ALONE), equal_var=False)
    assert res.mean_conn == pytest.approx(float(np.mean(st.learner_auc(CONN))))


def test_h2_single_unit_is_noted() -> None:
    res = st.h2_auc(CONN[:, :1], ALONE[:, :1])
    assert math.isnan(res.statistic)
    assert any("AUC needs at least 2 units" in n for n in res.notes)


def test_first_crossing_is_strict_and_censored() -> None:
    scores = np.array([[0.5, 0.9, 0.95], [0.9, 0.9, 0.9], [0.91, 0.2, 0.3]])
    assert st.first_crossing(scores, 0.9).tolist() == [3, 4, 1]


def test_h3_first_crossing_against_scipy_and_censor_counts() -> None:
    conn = np.array([[0.5, 0.95, 0.9], [0.95, 0.9, 0.9], [0.5, 0.6, 0.95], [0.91, 0.92, 0.99]])
    alone = np.array([[0.5, 0.6, 0.7], [0.5, 0.6, 0.95], [0.9, 0.9, 0.9]])
    res = st.h3_first_crossing(conn, alone, 0.9)
    fc, fa = [2, 1, 3, 1], [4, 3, 4]
    assert res.hypothesis == "H3" and res.alternative == "less"
    assert res.threshold == 0.9 and res.censored_value == 4
    assert (res.n_censored_conn, res.n_censored_alone) == (0, 2)
    assert res.mean_conn == pytest.approx(1.75) and res.mean_alone == pytest.approx(11 / 3)
    _assert_matches_scipy(res, fc, fa, equal_var=False)
    assert res.statistic < 0 and res.p_one_sided < res.p_value
    assert any("censored" in n for n in res.notes)
    assert "censored+=0, censored−=2" in res.summary()


def test_h3_all_censored_is_no_difference() -> None:
    res = st.h3_first_crossing(CONN, ALONE, 0.99)
    assert (res.n_censored_conn, res.n_censored_alone) == (4, 3)
    assert res.mean_conn == res.mean_alone == 4.0
    assert math.isnan(res.statistic) and math.isnan(res.p_value)
    assert any("all censored" in n for n in res.notes)


def test_h4_sd_series_by_hand_and_trend() -> None:
    # unit 1 is before convergence; units 2..4: connected sd 3, 2, 1; not connected 4, 5, 7
    conn = np.array([[9.0, 1.0, 2.0, 4.0], [0.0, 4.0, 4.0, 5.0], [5.0, 7.0, 6.0, 6.0]])
    alone = np.array([[0.0, 0.0, 0.0, 0.0], [1.0, 4.0, 5.0, 7.0], [2.0, 8.0, 10.0, 14.0]])
    res = st.h4_variability(conn, alone, convergence_unit=1)
    assert res.units == (2, 3, 4) and res.ddof == 1
    assert res.sd_conn == pytest.approx((3.0, 2.0, 1.0))
    assert res.sd_alone == pytest.approx((4.0, 5.0, 7.0))
    np.testing.assert_allclose(res.sd_conn, np.std(conn[:, 1:], axis=0, ddof=1))
    t = res.test
    assert t.hypothesis == "H4" and t.alternative == "less"
    assert (t.mean_conn, t.mean_alone) == pytest.approx((2.0, 16 / 3))
    _assert_matches_scipy(t, [3.0, 2.0, 1.0], [4.0, 5.0, 7.0], equal_var=False)
    # connected: exact line, slope -1 through (2, 3)
    assert res.trend_conn.slope == pytest.approx(-1.0)
    assert res.trend_conn.intercept == pytest.approx(5.0)
    ref = sps.linregress([2.0, 3.0, 4.0], [4.0, 5.0, 7.0])
    assert res.trend_alone.slope == pytest.approx(1.5)
    assert res.trend_alone.p_value == pytest.approx(float(ref.pvalue))
    less = sps.linregress([2.0, 3.0, 4.0], [4.0, 5.0, 7.0], alternative="less")
    assert res.trend_alone.p_decreasing == pytest.approx(float(less.pvalue))
    assert res.summary().startswith("H4 (units 2–4): t=")


def test_h4_convergence_zero_uses_all_units_and_constant_unit_is_exact_zero() -> None:
    conn = np.array([[0.1, 0.3, 0.5], [0.1, 0.4, 0.7], [0.1, 0.5, 0.6]])
    res = st.h4_variability(conn, ALONE, convergence_unit=0)
    assert res.units == (1, 2, 3)
    assert res.sd_conn[0] == 0.0  # identical floats: exactly 0, not round-off
    np.testing.assert_allclose(res.sd_alone, np.std(ALONE, axis=0, ddof=1))


@pytest.mark.parametrize("cu", [2, 3, 10])
def test_h4_fewer_than_two_units_is_nan_with_note(cu: int) -> None:
    res = st.h4_variability(CONN, ALONE, convergence_unit=cu)
    assert len(res.units) == max(0, 3 - cu)
    assert math.isnan(res.test.statistic) and math.isnan(res.test.p_value)
    assert math.isnan(res.trend_conn.slope) and math.isnan(res.trend_alone.p_value)
    assert any("H4 needs at least 2" in n for n in res.notes)
    json.dumps(res.to_dict(), allow_nan=False)


def test_h4_two_units_test_but_no_trend_p() -> None:
    res = st.h4_variability(CONN, ALONE, convergence_unit=1)
    assert res.units == (2, 3)
    sd_c = list(np.std(CONN[:, 1:], axis=0, ddof=1))
    sd_a = list(np.std(ALONE[:, 1:], axis=0, ddof=1))
    _assert_matches_scipy(res.test, sd_c, sd_a, equal_var=False)
    assert math.isfinite(res.trend_conn.slope)
    assert math.isnan(res.trend_conn.p_value) and math.isnan(res.trend_conn.p_decreasing)


def test_h4_one_learner_per_group() -> None:
    res = st.h4_variability(CONN[:1], ALONE[:1], convergence_unit=0)
    assert all(math.isnan(v) for v in res.sd_conn + res.sd_alone)
    assert math.isnan(res.test.statistic) and res.test.n_conn == 0
    assert any("at least 2 learners" in n for n in res.notes)


def test_h4_bad_convergence_unit() -> None:
    with pytest.raises(ValueError, match="convergence_unit"):
        st.h4_variability(CONN, ALONE, convergence_unit=-1)
    with pytest.raises(ValueError, match="convergence_unit"):
        st.h4_variability(CONN, ALONE, convergence_unit=1.5)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------------------------
# degenerate inputs


def test_both_constant_equal_is_nan_whatever_scipy_does() -> None:
    c, a = [0.1] * 10, [0.1] * 7
    # scipy's answer here depends on its version and on round-off in the mean of identical
    # floats (nan in some versions, a spurious finite t in others); ours must not. (The check of
    # scipy's answer that stood here could not fail: nan or finite.)
    for equal_var in (False, True):
        res = compare(c, a, hypothesis="X", equal_var=equal_var)
        assert math.isnan(res.statistic) and math.isnan(res.p_value)
        assert math.isnan(res.p_one_sided) and math.isnan(res.cohens_d)
        assert math.isnan(res.ci_low) and math.isnan(res.ci_high)
        assert res.mean_conn == res.mean_alone == 0.1 and res.mean_diff == 0.0
        assert any("constant and equal" in n for n in res.notes)


def test_both_constant_different_is_complete_separation() -> None:
    res = compare([0.2] * 4, [0.5] * 3, hypothesis="X")
    assert res.statistic == -math.inf and res.p_value == 0.0
    assert res.p_one_sided == 1.0  # direction "greater": connected is not better
    assert res.cohens_d == -math.inf
    assert (res.ci_low, res.ci_high) == pytest.approx((-0.3, -0.3))
    assert math.isnan(res.df)
    assert compare([0.2] * 4, [0.5] * 3, hypothesis="X", equal_var=True).df == 5.0
    res = compare([0.2] * 4, [0.5] * 3, hypothesis="X", alternative="less")
    assert res.p_one_sided == 0.0
    assert res.to_dict()["statistic"] == "-inf"


def test_one_constant_group_matches_scipy_with_note() -> None:
    c, a = [0.5, 0.5, 0.5], [0.1, 0.2, 0.4]
    res = compare(c, a, hypothesis="X")
    _assert_matches_scipy(res, c, a, equal_var=False)
    assert res.sd_conn == 0.0
    assert any("connected group is constant" in n for n in res.notes)


@pytest.mark.parametrize("equal_var", [False, True])
def test_one_learner_per_group_is_nan_with_note(equal_var: bool) -> None:
    results = st.h1_per_unit(CONN[:1], ALONE[:1], equal_var=equal_var)
    for res in results:
        assert math.isnan(res.statistic) and math.isnan(res.p_value) and math.isnan(res.df)
        assert math.isnan(res.sd_conn) and math.isnan(res.cohens_d)
        assert res.mean_conn == res.median_conn
        assert any("at least 2 values per group" in n for n in res.notes)
    report = hypotheses_report(CONN[:1], ALONE[:1], threshold=0.7, convergence_unit=1)
    json.dumps(report, allow_nan=False)


def test_shape_errors_name_the_shapes() -> None:
    with pytest.raises(ValueError, match=r"\(4, 3\).*\(3, 2\)"):
        st.h1_per_unit(CONN, ALONE[:, :2])
    with pytest.raises(ValueError, match=r"2-D.*\(3,\)"):
        st.h2_auc(CONN[0], ALONE)
    with pytest.raises(ValueError, match=r"\(1, 4, 3\)"):
        st.h3_first_crossing(CONN[None], ALONE, 0.5)
    with pytest.raises(ValueError, match=r"\(0, 3\)"):
        st.h4_variability(CONN[:0], ALONE, 1)
    bad = CONN.copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="learner 2, unit 2"):
        hypotheses_report(bad, ALONE, threshold=0.5, convergence_unit=1)
    with pytest.raises(ConbotsError):  # also a user-facing error for the CLI
        st.h1_per_unit(CONN, ALONE[:, :2])


def test_bad_options() -> None:
    with pytest.raises(ValueError, match="outliers"):
        st.h1_per_unit(CONN, ALONE, outliers="iqr")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="threshold"):
        st.h3_first_crossing(CONN, ALONE, float("nan"))
    with pytest.raises(ValueError, match="confidence"):
        st.h2_auc(CONN, ALONE, confidence=95)


# ---------------------------------------------------------------------------------------------
# results, summaries, report


def _walk_types(obj: Any) -> None:
    if isinstance(obj, dict):
        for k, v in obj.items():
            assert type(k) is str
            _walk_types(v)
    elif isinstance(obj, list):
        for v in obj:
            _walk_types(v)
    else:
        assert obj is None or type(obj) in (str, int, float, bool), (obj, type(obj))
        if type(obj) is float:
            assert math.isfinite(obj)


def test_report_is_plain_json_and_complete() -> None:
    report = hypotheses_report(
        CONN, ALONE, threshold=0.75, convergence_unit=1, outliers="tukey", task="fc"
    )
    _walk_types(report)
    text = json.dumps(report, allow_nan=False)
    back = json.loads(text)
    assert back["format"] == st.REPORT_FORMAT and back["task"] == "fc"
    assert back["n_units"] == 3 and back["n_learners"] == {"conn": 4, "alone": 3}
    assert back["options"]["test"] == "Welch's t-test" and back["options"]["outliers"] == "tukey"
    assert [r["unit"] for r in back["H1"]] == [1, 2, 3]
    assert back["H2"]["statistic"] == pytest.approx(st.h2_auc(CONN, ALONE).statistic)
    assert back["H3"]["threshold"] == 0.75 and back["H3"]["censored_value"] == 4
    assert back["H4"]["units"] == [2, 3]
    assert back["H4"]["trend_conn"]["p_value"] == "nan"  # 2 units: no residual df
    assert float(back["H4"]["trend_conn"]["p_value"]) != float(back["H4"]["trend_conn"]["p_value"])
    paper_lines = [line for line in back["summary"] if line.endswith("(paper-compatible)")]
    assert len(paper_lines) == 3 + 3  # H1 per unit, H2, H3, H4; the primary lines come first
    student = hypotheses_report(CONN, ALONE, threshold=0.75, convergence_unit=1, equal_var=True)
    assert student["options"]["test"] == "Student's t-test"
    assert all(r["test"] == "Student's t-test" for r in student["H1"])


def test_report_nan_fields_are_strings() -> None:
    report = hypotheses_report(
        np.ones((3, 3)), np.ones((3, 3)), threshold=0.9, convergence_unit=1
    )
    assert report["H2"]["statistic"] == "nan" and report["H2"]["p_value"] == "nan"
    assert report["H1"][0]["unit"] == 1 and report["H2"]["unit"] is None
    json.dumps(report, allow_nan=False)


def test_summary_in_paper_style() -> None:
    res = compare([1.0, 2.0, 3.0, 4.0], [0.0, 1.0, 2.0], hypothesis="H2")
    line = res.summary()
    assert line.startswith(f"H2: t=1.73, μ+=2.500, μ−=1.000, p={res.p_value:.3g} (Welch's t-test")
    assert "\n" not in line
    assert "[" not in line  # no notes
    nan_line = compare([1.0], [2.0], hypothesis="H1", unit=4).summary()
    assert nan_line.startswith("H1 unit 4: t=nan, μ+=1.000, μ−=2.000, p=nan")
    assert "at least 2 values" in nan_line


def test_results_are_frozen_and_deterministic() -> None:
    res = st.h2_auc(CONN, ALONE)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.statistic = 0.0  # type: ignore[misc]
    assert st.h2_auc(CONN, ALONE) == res
    a = hypotheses_report(CONN, ALONE, threshold=0.75, convergence_unit=1)
    b = hypotheses_report(CONN, ALONE, threshold=0.75, convergence_unit=1)
    assert json.dumps(a) == json.dumps(b)


def test_inputs_not_modified_and_lists_accepted() -> None:
    conn, alone = CONN.copy(), ALONE.copy()
    hypotheses_report(conn, alone, threshold=0.75, convergence_unit=1, outliers="tukey")
    np.testing.assert_array_equal(conn, CONN)
    np.testing.assert_array_equal(alone, ALONE)
    res = st.h2_auc(CONN.tolist(), ALONE.tolist())
    assert res == st.h2_auc(CONN, ALONE)
