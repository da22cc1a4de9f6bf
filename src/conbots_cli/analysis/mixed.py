"""The learner × unit mixed model, with F tests that keep their level (issue 27; docs/statistics.md).

Independent groups: ``score ~ condition * C(unit) + (1 | learner)`` (a learner is one seed in
one condition). Paired design: ``score ~ condition * C(unit) + (1 | pair) + (1 | pair:condition)``
(learner ``i`` of both conditions shares its seeds). Every learner has every unit (the report
keeps only such learners), so the design is balanced within learners: the REML estimates are the
ANOVA (moment) estimates, truncated at 0, and the Kenward–Roger F of each fixed-effect term is
the exact split-plot F below (Kenward & Roger 1997 built their method to reproduce these exact
tests; Birkes et al. show it does for balanced mixed ANOVA models). They are computed here in
closed form: exact under the model, fast enough for the calibration's 1 000s of fits, and free of
the likelihood-ratio χ² on ML fits that rejected 8–10 % of true nulls (issue 27). statsmodels
has neither Kenward–Roger nor Satterthwaite F, nor AR(1) residuals for ``MixedLM``.

Terms (each worded for what it tests):

* **condition** (df 1, N − 2; paired: 1, n − 1): do the conditions differ on average over the
  units (the learner means; paired: their pair differences);
* **condition × unit** (df U − 1, (N − 2)(U − 1); paired: U − 1, (n − 1)(U − 1)): a two-sided
  test of *any* change in the gap between the conditions over the units (not "learns faster":
  any pattern of the gap counts);
* **learner variance** (F = MS learner / MS residual): is there a learner effect at all; its
  boundary (variance 0) is the null of this exact F, so no "on its boundary" warning is needed;
  the estimate is reported as 0 when MS learner ≤ MS residual;
* **per-condition learner variance, units after convergence** (H4 in the model): do the
  learner means over the units > the convergence unit differ in spread between the conditions;
  Brown–Forsythe on (1, N − 2) df in both designs (paired: the pairing ignored), H4's primary test.
  The normal-theory tests (the F test of two variances; paired: Pitman–Morgan) need normality and
  rejected 10.7 % of true nulls with heavy tails (issue 27).

Residual correlation (``correlation=``): ``"greenhouse-geisser"`` (default) scales the within-
learner terms' df by Greenhouse–Geisser's ε estimated from the within-learner covariance of the
unit contrasts; it keeps the interaction's level when the residuals are autocorrelated (AR(1))
or learners learn at different rates (random slopes), where the F that assumes independent
residuals rejected 19 % and 15 % of true nulls (issue 27). ``"independent"``: no correction (the
model's compound symmetry).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray
from scipy import stats as sps

from conbots_cli.analysis.valid_results import FTest, MixedModelResult

CORRECTIONS: tuple[str, ...] = ("greenhouse-geisser", "independent")


def available() -> bool:
    """The closed-form model needs only numpy and scipy: always ``True`` (kept for callers)."""
    return True


@functools.lru_cache(maxsize=32)
def _contrasts(n_units: int) -> NDArray[np.float64]:
    """Orthonormal contrasts of the units, shape ``(U, U − 1)`` (columns orthogonal to the mean)."""
    helmert = np.eye(n_units) - 1.0 / n_units
    q, _ = np.linalg.qr(helmert)
    return q[:, : n_units - 1]


def _gg_epsilon(s: NDArray[np.float64]) -> float:
    """Greenhouse–Geisser ε of the ``(U − 1) × (U − 1)`` covariance of orthonormal contrasts."""
    k = s.shape[0]
    trace, trace_sq = float(np.trace(s)), float(np.trace(s @ s))
    if trace_sq <= 0:
        return 1.0
    return float(min(1.0, max(1.0 / k, trace * trace / (k * trace_sq))))


def _f(name: str, words: str, num: float, df1: float, den: float, df2: float) -> FTest:
    with np.errstate(divide="ignore", invalid="ignore"):
        stat = (num / df1) / (den / df2) if den > 0 else math.inf if num > 0 else math.nan
    p = float(sps.f.sf(stat, df1, df2)) if math.isfinite(stat) else (0.0 if stat == math.inf else math.nan)
    return FTest(name, words, float(stat), float(df1), float(df2), p)


def _two_sided_f_ratio(x: NDArray[np.float64], y: NDArray[np.float64]) -> tuple[float, float, float, float]:
    """(F, df1, df2, two-sided p) of var(x) / var(y)."""
    vx, vy = float(np.var(x, ddof=1)), float(np.var(y, ddof=1))
    df1, df2 = x.size - 1, y.size - 1
    if vy == 0:
        return (math.inf if vx > 0 else math.nan), df1, df2, (0.0 if vx > 0 else math.nan)
    stat = vx / vy
    return stat, df1, df2, float(min(1.0, 2 * min(sps.f.cdf(stat, df1, df2), sps.f.sf(stat, df1, df2))))


def _variance_term(mc: NDArray[np.float64], ma: NDArray[np.float64], paired: bool, convergence_unit: int) -> FTest:
    """Brown–Forsythe (median-centred Levene, ``scipy.stats.levene(center="median")``) of the
    learner means ``mc`` (connected) and ``ma`` (alone) over the units after convergence, on
    (1, N − 2) df, in both designs (paired: the pairing ignored, which makes it conservative under
    positive pairing): H4's primary test. The normal-theory tests it replaces (the F test of two
    variances; paired: Pitman–Morgan) rejected 10.7 % of true nulls with heavy tails (issue 27)."""
    name = f"per-condition learner variance, units > {convergence_unit}"
    words = ("do the conditions' learner means after convergence differ in spread (Brown–Forsythe, H4's primary test"
             + ("; the pairing ignored" if paired else "") + ")")
    df2 = mc.size + ma.size - 2
    if mc.size < 2 or ma.size < 2 or (np.ptp(mc) == 0 and np.ptp(ma) == 0):
        return FTest(name, words, math.nan, 1, df2, math.nan)
    statistic, p_value = sps.levene(mc, ma, center="median")
    return FTest(name, words, float(statistic), 1, df2, float(p_value))


def mixed_model(conn: NDArray[np.float64], alone: NDArray[np.float64], *, paired: bool = False,
                convergence_unit: int = 0, correlation: str = "greenhouse-geisser") -> MixedModelResult:
    """The terms of the module docstring on ``conn`` / ``alone`` (``(n_learners, U)`` each,
    similarity in ``[0, 1]``; paired: the same ``n``, row ``i`` one pair)."""
    if correlation not in CORRECTIONS:
        raise ValueError(f"correlation: expected one of {', '.join(CORRECTIONS)}, got {correlation!r}")
    c, a = np.asarray(conn, dtype=np.float64), np.asarray(alone, dtype=np.float64)
    formula = ("score ~ condition * C(unit) + (1 | pair) + (1 | pair:condition)" if paired
               else "score ~ condition * C(unit) + (1 | learner)")
    n_units = c.shape[1]
    if c.shape[0] < 2 or a.shape[0] < 2 or (paired and c.shape[0] < 3):
        return MixedModelResult(False, "needs at least 2 learners per condition" + (" (3 pairs)" if paired else ""),
                                formula)
    if n_units < 2:
        return MixedModelResult(False, "needs at least 2 game units", formula)
    if float(np.ptp(np.concatenate([c.ravel(), a.ravel()]))) == 0.0:
        return MixedModelResult(False, "every score is the same: nothing to model", formula)
    q = _contrasts(n_units)
    notes: list[str] = []
    if paired:
        n = c.shape[0]
        d = c - a
        md = d.mean(axis=1)
        t = sps.ttest_1samp(md, 0.0) if np.ptp(md) > 0 else None
        f_cond = float(t.statistic) ** 2 if t is not None else math.nan
        condition = FTest("condition", "do the conditions differ on average over the units (pair differences)",
                          f_cond, 1, n - 1, float(t.pvalue) if t is not None else math.nan)
        z = d @ q
        zbar = z.mean(axis=0)
        resid = z - zbar
        ss_int, ss_res = float(n * np.sum(zbar ** 2)), float(np.sum(resid ** 2))
        df1, df2 = n_units - 1, (n - 1) * (n_units - 1)
        cov = resid.T @ resid / (n - 1)
    else:
        nc, na = c.shape[0], a.shape[0]
        mc, ma = c.mean(axis=1), a.mean(axis=1)
        t = sps.ttest_ind(mc, ma, equal_var=True) if np.ptp(np.concatenate([mc, ma])) > 0 else None
        condition = FTest("condition", "do the conditions differ on average over the units (learner means)",
                          float(t.statistic) ** 2 if t is not None else math.nan, 1, nc + na - 2,
                          float(t.pvalue) if t is not None else math.nan)
        zc, za = c @ q, a @ q
        diff = zc.mean(axis=0) - za.mean(axis=0)
        rc, ra = zc - zc.mean(axis=0), za - za.mean(axis=0)
        ss_int = float(np.sum(diff ** 2) * nc * na / (nc + na))
        ss_res = float(np.sum(rc ** 2) + np.sum(ra ** 2))
        df1, df2 = n_units - 1, (nc + na - 2) * (n_units - 1)
        cov = (rc.T @ rc + ra.T @ ra) / (nc + na - 2)
    eps = _gg_epsilon(cov) if correlation == "greenhouse-geisser" else 1.0
    words = "a two-sided test of any change in the gap between the conditions over the units"
    interaction = _f("condition × unit", words + (f" (Greenhouse–Geisser ε = {eps:.3g})"
                                                   if correlation == "greenhouse-geisser" else ""),
                     ss_int, df1 * eps, ss_res, df2 * eps)
    # the learner variance within each condition (both designs): learner means against the unit noise
    nc, na = c.shape[0], a.shape[0]
    df_learner, df_within = nc + na - 2, (nc + na - 2) * (n_units - 1)
    pooled = ((nc - 1) * np.var(c.mean(axis=1), ddof=1) + (na - 1) * np.var(a.mean(axis=1), ddof=1)) / df_learner
    ms_learner = float(pooled) * n_units
    wc, wa = c @ q, a @ q
    ms_res = float(np.sum((wc - wc.mean(axis=0)) ** 2) + np.sum((wa - wa.mean(axis=0)) ** 2)) / df_within
    learner = _f("learner variance", "is there a persistent learner effect (F = MS learner / MS residual; "
                 "variance 0 is its null)", ms_learner * df_learner, df_learner, ms_res * df_within, df_within)
    var_learner = max(0.0, (ms_learner - ms_res) / n_units)
    if ms_learner <= ms_res:
        notes.append("the learner variance is estimated at 0 (its boundary): learner means vary no more than the "
                     "unit-to-unit noise implies")
    variance = None
    sd: dict[str, float] = {}
    if convergence_unit < n_units:
        mc_post, ma_post = c[:, convergence_unit:].mean(axis=1), a[:, convergence_unit:].mean(axis=1)
        variance = _variance_term(mc_post, ma_post, paired, convergence_unit)
        sd = {"conn": float(np.std(mc_post, ddof=1)), "alone": float(np.std(ma_post, ddof=1))}
    else:
        notes.append(f"no unit after the convergence unit {convergence_unit}: no per-condition variance term")
    return MixedModelResult(True, "", formula, interaction=interaction, condition=condition, variance=variance,
                            learner=learner, learner_sd=math.sqrt(var_learner), sd_conn=sd.get("conn"),
                            sd_alone=sd.get("alone"), correlation=correlation, notes=tuple(notes))


__all__ = ["CORRECTIONS", "available", "mixed_model"]
